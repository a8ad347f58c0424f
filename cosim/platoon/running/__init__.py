"""Running a platoon: its system description and assembly, the run, the monitor and the views it
reads, the platoon's FMUs and the scenario's ``[[fmu]]`` sections, a run's provenance."""
