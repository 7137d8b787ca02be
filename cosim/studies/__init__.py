"""Studies: many runs of one scenario, on a cluster, stored as they finish.

- :mod:`.executor`: Dask distributed (an embedded LocalCluster or ``--scheduler``).
- :mod:`.worker_run`: one run as shipped to a worker (:class:`RunSpec`) and executed there.
- :mod:`.fmu_shipping`: FMUs addressed by their SHA-256, shipped once per worker.
- :mod:`.prepare`: the client side: parse, hash, check every value before any run.
- :mod:`.store`: the SQLite results store (one row per finished run; resumes).
- :mod:`.samplers`: grid, random, Latin hypercube, Monte-Carlo distributions.
- :mod:`.sweep`: ``cosim sweep``; :mod:`.batch`: lists of file jobs (the paper report).
- :mod:`.expressions`, :mod:`.objective`: objectives, constraints, stop conditions.
- :mod:`.tune`: ``cosim tune`` (Optuna); :mod:`.plots`, :mod:`.tune_report`: figures, tune.md.
"""
