"""Runs on Dask distributed: an embedded ``LocalCluster`` (one single-threaded worker process
per core, nothing to start) or an external cluster (``--scheduler tcp://HOST:8786``, started
with ``dask scheduler`` / ``dask worker``). Both go through the same code below.

- Every FMU a batch needs is sent once to the cluster (scattered, keyed by its SHA-256); the
  workers write it into their own cache (:mod:`.fmu_shipping`), so no shared file system is
  needed.
- A run's own failure (an FMU error, a bad value) is a result, not an exception: it is
  recorded with its error (final). A worker that dies mid-run is handled by Dask, which reruns
  the task elsewhere up to ``allowed-failures`` times; a task that raised is retried
  ``retries`` times. What the machinery could not finish (its workers died each time, the
  scheduler was lost, the task was cancelled) comes back with status ``not_run``: not a result
  of the model, never stored, run again when the study resumes.
- Ctrl-C cancels every queued run and raises KeyboardInterrupt after the finished ones were
  handed to ``on_result`` (the caller stores them as they come).
"""

from __future__ import annotations

import contextlib
import logging
import os
import signal
import sys
import threading
import uuid
from pathlib import Path
from typing import Callable, Iterable

from .errors import InputError
from .fmu_shipping import sha256_of
from .worker_run import RunSpec, execute

ALLOWED_FAILURES = 2  # a run whose worker died this many times is recorded as failed
RETRIES = 1  # reruns of a task that raised (the run function itself never raises)


def _quiet_dask() -> None:
    # a worker killed or a cluster closed on Ctrl-C is handled here; Dask's own warnings
    # about it (and its tracebacks) would bury the one line the user needs
    for name in ("distributed", "distributed.nanny", "distributed.scheduler",
                 "distributed.worker", "distributed.core", "distributed.client",
                 "distributed.batched", "tornado", "asyncio"):
        logging.getLogger(name).setLevel(logging.CRITICAL)


@contextlib.contextmanager
def _sigint_ignored():
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, old)


class Executor:
    """``with Executor(workers=2) as ex: ex.run(specs, fmu_files, on_result)``."""

    def __init__(self, scheduler: str | None = None, workers: int | None = None,
                 retries: int = RETRIES, announce: bool = False):
        if workers is not None and workers < 1:
            raise InputError(f"--workers {workers}: expected a whole number >= 1")
        if scheduler is not None and not scheduler.startswith(("tcp://", "tls://", "inproc://",
                                                              "ucx://", "ws://", "wss://")):
            raise InputError(f"--scheduler {scheduler}: expected an address such as "
                             "tcp://HOST:8786")
        self.scheduler = scheduler
        self.workers = workers
        self.retries = retries
        self.announce = announce  # say where the cluster and its dashboard are, on stderr
        self.cluster = None
        # what is out on the cluster: shipped FMUs (sha -> future), runs (future -> spec)
        self._blobs: dict = {}
        self._files: dict[str, Path] = {}  # sha -> local FMU file, to ship again
        self._specs: dict = {}
        self._sent: dict = {}  # future -> (times its run was submitted again, its shipment)
        self._shipment = 0
        self._done = None  # as_completed over every future submitted
        self.client = None

    def __enter__(self) -> "Executor":
        import dask
        from distributed import Client, LocalCluster

        _quiet_dask()
        dask.config.set({"distributed.scheduler.allowed-failures": ALLOWED_FAILURES,
                         "distributed.worker.daemon": False})
        if self.scheduler:
            try:
                self.client = Client(self.scheduler, timeout="10s")
            except (OSError, TimeoutError) as e:
                raise InputError(f"--scheduler {self.scheduler}: cannot connect ({e})") from None
        else:
            n = self.workers or os.cpu_count() or 1
            # the worker processes inherit an ignored SIGINT (Python keeps it ignored), so a
            # terminal's Ctrl-C reaches only this process, which cancels and closes them
            with _sigint_ignored():
                self.cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                                            dashboard_address="127.0.0.1:0", host="127.0.0.1",
                                            silence_logs=logging.CRITICAL)
            self.client = Client(self.cluster)
        if self.announce:
            link = getattr(self.client, "dashboard_link", None)
            where = self.scheduler or f"{self.n_workers()} local worker processes"
            print(f"cluster: {where}" + (f"; dashboard: {link}" if link else ""),
                  file=sys.stderr, flush=True)
        return self

    def __exit__(self, *exc) -> None:
        for closer in (self.client, self.cluster):
            if closer is not None:
                try:
                    closer.close()
                except Exception:  # closing after Ctrl-C or a dead worker: nothing to save
                    pass

    def n_workers(self) -> int:
        return len(self.client.scheduler_info(n_workers=-1).get("workers", {})) \
            if self.client else 0

    # -- incremental use (the tuner): ship FMUs, submit runs, take results as they finish

    def ship(self, fmu_files: dict[str, Path]) -> None:
        """Send every FMU not yet sent to the cluster, once, keyed by its SHA-256."""
        self._files.update(fmu_files)
        shas = [sha for sha in fmu_files if sha not in self._blobs]
        if not shas:
            return
        # keys of its own per shipment: a broadcast under the keys of a shipment lost with a
        # worker hung in scatter (2 of 18 runs of the lost-FMU test, 0 of 50 with fresh keys);
        # our reading, not proven: the workers that were fetching the lost copy still hold
        # those keys in their fetch state, and the scheduler's replicate loop waits on them
        keys = {f"fmu-{sha[:12]}-{uuid.uuid4().hex[:8]}": sha for sha in shas}
        sent = self.client.scatter({k: Path(fmu_files[sha]).read_bytes()
                                    for k, sha in keys.items()}, broadcast=True, hash=False)
        self._blobs.update({keys[k]: f for k, f in sent.items()})

    def _ship_again(self) -> None:
        """Scatter every FMU anew: the scheduler trims a broadcast back to one copy (its
        active memory manager drops replicas no task waits for), so a worker killed can take
        the only copy with it, and every run that needs it is then cancelled."""
        self._blobs = {}
        self._shipment += 1
        self.ship(dict(self._files))

    def _add(self, f, spec, resent: int = 0):
        from distributed import as_completed

        self._specs[f] = spec
        self._sent[f] = (resent, self._shipment)
        if self._done is None:
            self._done = as_completed([f])
        else:
            self._done.add(f)
        return f

    def submit(self, spec: RunSpec, resent: int = 0):
        f = self.client.submit(execute, spec, {sha: self._blobs[sha]
                                               for sha in set(spec.fmus.values())},
                               pure=False, retries=self.retries)
        return self._add(f, spec, resent)

    def _finished(self):
        """The next future that finished, and what it ran; a run cancelled because the cluster
        lost the FMUs it needed is submitted again (the FMUs shipped anew) up to
        ALLOWED_FAILURES times, invisibly to the caller."""
        while True:
            f = next(self._done)
            if f not in self._specs:  # superseded: submitted again below
                continue
            spec = self._specs.pop(f)
            resent, shipped = self._sent.pop(f)
            if not _lost_data(f) or resent >= ALLOWED_FAILURES \
                    or self.client.status != "running" or not self.n_workers():
                return f, spec
            if shipped == self._shipment:  # the first of its shipment to come back lost
                self._ship_again()
                # every run still out needs the lost FMUs too (some would wait for them for
                # ever): cancelled and submitted again with the new shipment
                for g in [g for g, (_, sh) in self._sent.items() if sh < self._shipment]:
                    self._resubmit(self._specs.pop(g), self._sent.pop(g)[0] + 1)
                    self.client.cancel([g])
            self._resubmit(spec, resent + 1)

    def _resubmit(self, spec, resent: int) -> None:
        if isinstance(spec, list):
            self.submit_chunk(spec, resent)
        else:
            self.submit(spec, resent)

    def warm(self, spec: RunSpec, fmu_files: dict[str, Path]) -> None:
        """Run ``spec`` once on every worker (imports, the C loop, extracted FMUs), so that
        a measurement that follows sees warm workers only."""
        self.ship({sha: fmu_files[sha] for sha in set(spec.fmus.values())})
        blobs = {sha: self._blobs[sha] for sha in set(spec.fmus.values())}
        fs = [self.client.submit(execute, spec, blobs, pure=False, workers=[w],
                                 allow_other_workers=False)
              for w in self.client.scheduler_info(n_workers=-1)["workers"]]
        self.client.gather(fs)

    def in_flight(self) -> int:
        return len(self._specs)

    def next_result(self) -> dict:
        """The next finished run (blocks); a run that could not finish comes back not_run."""
        f, spec = self._finished()
        return _result_of(f, spec)

    def cancel_all(self) -> None:
        if self._specs:
            self.client.cancel(list(self._specs), force=True)
            self._specs.clear()
            self._sent.clear()

    # -- batch use (sweeps, the paper report)

    def run(self, specs: list[RunSpec], fmu_files: dict[str, Path],
            on_result: Callable[[dict], None], progress: bool = False) -> None:
        """Run every spec; ``on_result(result)`` in the order they finish. ``fmu_files``:
        sha256 -> local file of every FMU the specs name.

        Short runs go to the workers in chunks (several runs per task), so that Dask's cost per
        task (a few ms to submit, schedule and return) does not dominate them: the first runs
        go one per task and their time on the worker sets the chunk size (about
        ``CHUNK_TARGET_S`` of work per task, at most ``CHUNK_MAX`` runs, and enough chunks that
        every worker gets several). A chunk's results arrive together; a kill -9 of the client
        loses at most the chunks in flight."""
        if not specs:
            return
        needed = {sha for s in specs for sha in s.fmus.values()}
        self.ship({sha: fmu_files[sha] for sha in needed})
        n_workers = max(1, self.n_workers())
        probe, rest = specs[:2 * n_workers], specs[2 * n_workers:]
        for s in probe:
            self.submit(s)
        bar = _bar(len(specs), progress)
        times: list[float] = []
        try:
            counts: dict[str, int] = {}
            while self.in_flight():
                for r in self.next_results():
                    if r.get("wall_time_s") is not None:
                        times.append(r["wall_time_s"])
                    on_result(r)
                    counts[r["status"]] = counts.get(r["status"], 0) + 1
                    if bar is not None:
                        bar.set_postfix_str(status_counts(counts), refresh=False)
                        bar.update(1)
                # each worker's first run is cold (imports, FMU extraction): size the chunks
                # once a warm run has come back
                if rest and (len(times) > min(n_workers, len(probe) - 1)
                             or not self.in_flight()):
                    for chunk in _chunks(rest, chunk_size(times, len(rest), n_workers)):
                        self.submit_chunk(chunk)
                    rest = []
        except KeyboardInterrupt:
            self.cancel_all()
            raise
        finally:
            if bar is not None:
                bar.close()

    def submit_chunk(self, specs: list[RunSpec], resent: int = 0):
        """One task that runs ``specs`` one after the other on one worker."""
        shas = {sha for s in specs for sha in s.fmus.values()}
        f = self.client.submit(execute_many, specs, {sha: self._blobs[sha] for sha in shas},
                               pure=False, retries=self.retries)
        return self._add(f, specs, resent)

    def next_results(self) -> list[dict]:
        """The results of the next finished task: one run, or a chunk's runs."""
        f, spec = self._finished()
        if isinstance(spec, list):
            got = _result_of(f, spec[0])
            return got if isinstance(got, list) else [_not_run(s, got["error"]) for s in spec]
        return [_result_of(f, spec)]


#: the work one chunk of runs is sized to (s): long against Dask's few ms per task, short
#: against a kill (a chunk in flight is run again) and against an uneven end of the batch
CHUNK_TARGET_S = 0.25
CHUNK_MAX = 64


def chunk_size(run_times: list[float], n_left: int, n_workers: int) -> int:
    """Runs per task from the measured run times (s; the fastest, i.e. a warm run): about
    CHUNK_TARGET_S of work each, at most CHUNK_MAX, and at least 4 tasks per worker for what
    is left."""
    if not run_times:
        return 1
    t = min(run_times)  # a warm run: the cold first runs of each worker say nothing
    by_time = int(CHUNK_TARGET_S / max(t, 1e-6))
    by_balance = n_left // (4 * n_workers)
    return max(1, min(CHUNK_MAX, by_time, by_balance))


def _chunks(specs: list, n: int) -> list[list]:
    return [specs[i:i + n] for i in range(0, len(specs), n)]


def execute_many(specs: list[RunSpec], blobs: dict[str, bytes]) -> list[dict]:
    """The worker side of a chunk: each run as :func:`.worker_run.execute` runs it."""
    return [execute(s, blobs) for s in specs]


NOT_RUN = "not_run"


def _result_of(f, spec: RunSpec):
    """The run's result dict (a chunk's: the list); a task the machinery did not finish is
    ``not_run`` with why."""
    try:
        return f.result()
    except KeyboardInterrupt:
        raise
    except BaseException as e:  # KilledWorker, CancelledError, a worker-side exception
        name = type(e).__name__
        why = (f"its worker died {ALLOWED_FAILURES} times (a lost worker, or the run itself "
               "crashing its process)") if name == "KilledWorker" else f"{name}: {e}"
        return _not_run(spec, f"not run: {why}")


def _lost_data(f) -> bool:
    """The task was cancelled or failed because a dependency (a shipped FMU) was lost with its
    worker: Dask says "already forgotten" or "lost dependencies"."""
    if f.status not in ("error", "cancelled"):
        return False
    try:
        f.result()
    except KeyboardInterrupt:
        raise
    except BaseException as e:  # the task's exception, or the cancellation with its reason
        text = f"{type(e).__name__}: {e}".lower()
        return "forgotten" in text or "lost" in text
    return False


def _not_run(spec: RunSpec, error: str) -> dict:
    return {"key": spec.key, "label": spec.label, "metrics": None, "status": NOT_RUN,
            "error": error, "ended_by": None, "real_time_factor": None, "loop_time_s": None,
            "wall_time_s": None, "worker": None, "files": {}}


def status_counts(counts: dict[str, int]) -> str:
    """'ok 12, failed 1, stopped 2' (the statuses seen so far, in this order)."""
    order = ["ok", "failed", "stopped", NOT_RUN]
    return ", ".join(f"{k.replace('_', ' ')} {counts[k]}" for k in order if counts.get(k))


def _bar(n: int, progress: bool):
    if not progress:
        return None
    from tqdm import tqdm

    return tqdm(total=n, unit="run", desc="runs")


def fmu_files_of(paths: Iterable[Path]) -> dict[str, Path]:
    return {sha256_of(p): Path(p) for p in paths}
