"""Kept so that ``from cosim.batch import Job, run_jobs`` goes on working: batches of runs
now live in :mod:`cosim.studies.batch` (on the Dask executor of :mod:`cosim.studies`)."""

from .studies.batch import Job, run_jobs

__all__ = ["Job", "run_jobs"]
