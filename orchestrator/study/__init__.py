"""Studies: a base scenario run over axes and repetitions, each run an ordinary run directory, with
tables, statistics, figures and a report; in this process, on a Dask LocalCluster or on a Dask
cluster. `hetcov study` (commands/study.py) runs `runner.run_study`."""
