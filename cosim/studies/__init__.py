"""Parameter studies of any system on the master: the points (points.py), where they run
(distribute.py: this process, worker processes, a dask.distributed cluster), what each run
reports (metrics.py), the study itself (study.py), its table (table.py) and a sweep's array
(sweep.py).  It knows only the
master: the paper's metrics are the paper's (cosim.paper.sweeps)."""
