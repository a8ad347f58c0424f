"""The platoon application: its components, scenarios and checks, system building, monitor and
metrics, MCAP topics and Foxglove layout, the run and the ``cosim`` command line."""
