"""Monte-Carlo sweeps (the layer above experiments): many runs of experiment
files, on a laptop's cores or a Dask cluster, and their report.

Owns: the sweep file model, its expansion into runs and seeds, validation
against the experiments, the journal, the summary and manifest, the
executors (in-process, local worker pool, Dask) and the report.
May import: ``netsim.experiments`` and every layer below it.
"""
