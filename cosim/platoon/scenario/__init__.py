"""Scenario files: the scenario model and its loading, the load-time checks, the backends."""
