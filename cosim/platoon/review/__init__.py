"""Reviewing logs: the MCAP log written and read back, the report and comparison, the Foxglove
layout, plots, figures and tables."""
