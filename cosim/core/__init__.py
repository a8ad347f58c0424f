"""The generic co-simulation core: component protocol, system description, fixed-step masters,
FMU loading (FMPy), SSP read/write, a generic output log. Nothing UAV-specific lives here."""
