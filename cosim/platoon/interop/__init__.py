"""Other tools: the SSP export, other engines run on it and compared, the conformance table of
other people's FMUs."""
