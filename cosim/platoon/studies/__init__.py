"""Studies of many runs: sweeps (Dask) and the benchmark."""
