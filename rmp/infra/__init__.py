"""The machinery under every study: executors (local processes, Dask), runs (one
configuration built, flown and handed to output), sweep (grids, chunks, checkpoints, the
success test), traces (one flight on the control grid), paired (measures, bands, judging)
and verdicts (the paired ablation's tables), and study (the interface a study implements)."""
