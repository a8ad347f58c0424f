"""FMU sources (thin pythonfmu wrappers) and the build that turns them into .fmu files."""
