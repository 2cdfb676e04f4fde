"""A sweep of runs: the one loop (resume, status, control, failures, summary) and its executors
(local worker processes, a dask cluster)."""
