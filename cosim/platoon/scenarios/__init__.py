"""Scenario files shipped with the package (the paper scenario is the default)."""
