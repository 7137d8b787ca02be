"""A real Dask cluster on localhost: a `dask scheduler` and two `dask worker` processes on
random free ports, each in its own process group and always torn down. A sweep on it gives
the same results as on the embedded cluster, bit for bit, and survives a worker killed
mid-sweep. The workers get the FMUs as bytes (their cache folder starts empty)."""

from __future__ import annotations

import os
import signal
import socket
import sqlite3
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from cosim.studies.sweep import sweep

from test_studies_store import ROOT, rows_in, slow_msd

EXAMPLE = ROOT / "scenarios/examples/msd_pid.yaml"
GRID = [{"ctrl.kp": kp, "ctrl.kd": kd} for kp in (100.0, 400.0) for kd in (10.0, 40.0)]


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class LocalDaskCluster:
    def __init__(self, tmp: Path, n_workers: int = 2):
        self.procs: list[subprocess.Popen] = []
        self.workers: list[subprocess.Popen] = []
        self.logs_: list[Path] = []
        tmp.mkdir(parents=True, exist_ok=True)
        port = free_port()
        self.address = f"tcp://127.0.0.1:{port}"
        self.cache = tmp / "worker-fmu-cache"
        env = {**os.environ, "PYTHONPATH": str(ROOT), "COSIM_FMU_CACHE": str(self.cache)}
        dask = [sys.executable, "-m", "distributed.cli.dask_scheduler"]
        self._start(dask + ["--host", "127.0.0.1", "--port", str(port), "--no-dashboard"],
                    env, tmp / "scheduler.log")
        for i in range(n_workers):
            p = self._start([sys.executable, "-m", "distributed.cli.dask_worker", self.address,
                             "--nthreads", "1", "--no-nanny", "--no-dashboard", "--name",
                             f"w{i}", "--local-directory", str(tmp / f"w{i}")], env,
                            tmp / f"worker{i}.log")
            self.workers.append(p)
        from distributed import Client

        with Client(self.address, timeout="30s") as c:
            c.wait_for_workers(n_workers, timeout=60)

    def _start(self, cmd, env, log: Path) -> subprocess.Popen:
        p = subprocess.Popen(cmd, cwd=ROOT, env=env, stdout=open(log, "w"),
                             stderr=subprocess.STDOUT, start_new_session=True)
        self.procs.append(p)
        self.logs_.append(log)
        return p

    def logs(self) -> str:
        """The tail of each process's log, for an assertion's message."""
        return "".join(f"\n--- {log.name}:\n" + log.read_text()[-1500:] for log in self.logs_)

    def kill_worker(self, i: int) -> None:
        os.killpg(self.workers[i].pid, signal.SIGKILL)

    def kill_scheduler(self) -> None:
        os.killpg(self.procs[0].pid, signal.SIGKILL)

    def close(self) -> None:
        for p in reversed(self.procs):
            try:
                os.killpg(p.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            p.wait(timeout=30)


@pytest.fixture
def dask_cluster(tmp_path):
    cluster = LocalDaskCluster(tmp_path)
    yield cluster
    cluster.close()
    assert all(p.poll() is not None for p in cluster.procs)


def _recordings(folder: Path) -> dict:
    out = {}
    for d in sorted(folder.glob("point*")):
        with np.load(d / "recording.npz") as z:
            out[d.name] = {k: z[k].tobytes() for k in z.files}
    return out


def test_external_cluster_gives_the_embedded_results_bit_for_bit(built_fmus, tmp_path,
                                                                 dask_cluster):
    built_fmus["msd_plant"], built_fmus["pid"]
    ext = sweep(EXAMPLE, GRID, tmp_path / "ext", scheduler=dask_cluster.address,
                progress=False, plot=False)
    emb = sweep(EXAMPLE, GRID, tmp_path / "emb", workers=2, progress=False, plot=False)
    assert [r.status for _, _, r in ext.rows] == ["ok"] * 4
    assert [r.metrics for _, _, r in ext.rows] == [r.metrics for _, _, r in emb.rows]
    rec_ext, rec_emb = _recordings(tmp_path / "ext"), _recordings(tmp_path / "emb")
    assert len(rec_ext) == 4 and rec_ext == rec_emb
    # the remote workers ran from their own cache, filled with the bytes they were sent
    assert len(list(dask_cluster.cache.glob("*.fmu"))) == 2
    workers = {r.worker for _, _, r in ext.rows}
    assert all(w and w.split(":")[0] == socket.gethostname() for w in workers)


def _workers_in(db: Path) -> list[str]:
    """The worker of each stored run, in the order they were stored."""
    if rows_in(db) == 0:
        return []
    with sqlite3.connect(db, timeout=5) as c:
        return [w for (w,) in c.execute("SELECT worker FROM runs ORDER BY rowid")]


def test_a_worker_killed_mid_sweep_loses_no_run(built_fmus, tmp_path, dask_cluster):
    built_fmus["msd_plant"], built_fmus["pid"]
    scenario = slow_msd(tmp_path, 200.0)
    points = [{"ctrl.kp": 100.0 + 20 * i} for i in range(10)]
    db = tmp_path / "study" / "runs.sqlite"
    victim = dask_cluster.workers[0].pid  # --no-nanny: the runs execute in this process
    at_kill: list[list[str]] = []

    def killer():
        # kill worker 0 once it has finished a run (so it held work when it died)
        deadline = time.monotonic() + 300  # a wait, not a bound: a loaded host is slow
        while time.monotonic() < deadline:
            done = _workers_in(db)
            if any(w.endswith(f":{victim}") for w in done) or len(done) >= 8:
                break
            time.sleep(0.02)
        dask_cluster.kill_worker(0)
        at_kill.append(done)

    t = threading.Thread(target=killer, daemon=True)
    t.start()
    res = sweep(scenario, points, db.parent, scheduler=dask_cluster.address, progress=False,
                keep_recordings=False, plot=False)
    t.join(timeout=5)
    assert at_kill and dask_cluster.workers[0].poll() is not None
    assert len(at_kill[0]) < 10, "the sweep ended before the kill: nothing was tested"
    assert [r.status if r else None for _, _, r in res.rows] == ["ok"] * 10
    after = _workers_in(db)[len(at_kill[0]):]
    # the survivor ran what was left, the run in flight on the dead worker included (a result
    # the victim sent in the instant before it died may still be stored after the poll)
    by_victim = [w.endswith(f":{victim}") for w in after]
    assert sum(by_victim) <= 1 and not all(by_victim)


@pytest.mark.slow
def test_workers_reusing_loaded_fmus_give_the_fresh_run_bit_for_bit(built_fmus, tmp_path):
    """A worker keeps extracted, loaded FMUs between runs (a fresh instance each run): the
    same run after another one equals a one-off `cosim run` in a new process, bit for bit."""
    for n in ("task", "admittance", "ik", "position_controller", "ft_estimator", "plant",
              "flow", "gauge"):
        built_fmus[n]
    scenario = ROOT / "scenarios/paper/point_inspection.yaml"
    base = ["scenario.stop_time=6.0"]
    points = [{"adm.Kv": 10.0}, {"adm.Kv": 20.0}, {"adm.Kv": 10}]  # 10 and 10.0: two runs
    sweep(scenario, points, tmp_path / "sw", "proposed_flow0.5", base, workers=1,
          progress=False, plot=False)
    ref = tmp_path / "ref"
    subprocess.run([sys.executable, "-m", "cosim", "run", str(scenario), "--variant",
                    "proposed_flow0.5", "--set", base[0], "--set", "adm.Kv=10.0", "--out",
                    str(ref), "--no-progress"], cwd=ROOT, check=True,
                   env={**os.environ, "PYTHONPATH": str(ROOT)}, capture_output=True)
    with np.load(ref / "proposed_flow0.5" / "recording.npz") as z:
        fresh = {k: z[k].tobytes() for k in z.files}
    recs = _recordings(tmp_path / "sw")
    assert recs["point0000"] == fresh and recs["point0002"] == fresh
    assert recs["point0001"] != fresh


def tune_study(folder: Path, scenario: Path, trials: int, seed: int) -> Path:
    """A tuning of the PID example's kp (one case, no validation seeds)."""
    path = folder / "t.tune.yaml"
    path.write_text(f"""\
scenario: {scenario}
parameters:
  ctrl.kp: {{low: 50, high: 2000, log: true}}
cases:
  base: []
objective: tracking_rms_error_m * 100 + settle_time_2mm_s
missing: {{settle_time_2mm_s: 60.0}}
trials: {trials}
seed: {seed}
""")
    return path


def _kill_when(db: Path, n: int, kill) -> threading.Thread:
    """Call ``kill`` once ``n`` runs are stored in ``db`` (or after 120 s)."""
    def watch():
        deadline = time.monotonic() + 300  # a wait, not a bound: a loaded host is slow
        while time.monotonic() < deadline and rows_in(db) < n:
            time.sleep(0.02)
        kill()

    t = threading.Thread(target=watch, daemon=True)
    t.start()
    return t


def _statuses(db: Path) -> list[str]:
    with sqlite3.connect(db, timeout=5) as c:
        return [s for (s,) in c.execute("SELECT status FROM runs")]


@pytest.mark.slow
def test_a_lost_scheduler_stores_no_result_and_the_resume_runs_the_rest(built_fmus, tmp_path):
    """Runs the cluster did not finish are not results: nothing 'failed' is stored for them,
    the sweep ends with exit-code-4's error, and the resume runs each of them once."""
    from cosim.errors import InfrastructureError

    built_fmus["msd_plant"], built_fmus["pid"]
    scenario = slow_msd(tmp_path, 200.0)
    points = [{"ctrl.kp": 100.0 + 20 * i} for i in range(10)]
    study = tmp_path / "study"
    first = LocalDaskCluster(tmp_path / "c1")
    try:
        t = _kill_when(study / "runs.sqlite", 2, first.kill_scheduler)
        with pytest.raises(InfrastructureError, match="not finished by the cluster"):
            sweep(scenario, points, study, scheduler=first.address, progress=False,
                  keep_recordings=False, plot=False)
        t.join(timeout=5)
    finally:
        first.close()
    stored = _statuses(study / "runs.sqlite")
    assert 2 <= len(stored) < 10 and set(stored) == {"ok"}
    second = LocalDaskCluster(tmp_path / "c2")
    try:
        res = sweep(scenario, points, study, scheduler=second.address, progress=False,
                    keep_recordings=False, plot=False)
    finally:
        second.close()
    assert res.skipped == len(stored)
    assert [r.status for _, _, r in res.rows] == ["ok"] * 10
    with sqlite3.connect(study / "runs.sqlite") as c:
        assert c.execute("SELECT COUNT(*), COUNT(DISTINCT label) FROM runs").fetchone() == (10, 10)


@pytest.mark.slow
def test_a_tuning_cut_off_by_a_lost_scheduler_resumes_without_charging_or_repeating(
        built_fmus, tmp_path):
    import optuna

    from cosim.errors import InfrastructureError
    from cosim.studies import spec as study_spec
    from cosim.studies.tune import tune

    built_fmus["msd_plant"], built_fmus["pid"]
    scenario = slow_msd(tmp_path, 60.0)
    study_file = tune_study(tmp_path, scenario, trials=8, seed=5)
    spec = study_spec.load_tune(study_file)
    out = tmp_path / "out"
    first = LocalDaskCluster(tmp_path / "c1")
    try:
        t = _kill_when(out / "runs.sqlite", 3, first.kill_scheduler)
        with pytest.raises(InfrastructureError, match="run the same command to go on"):
            tune(spec, out, scheduler=first.address, progress=False, validate=False)
        t.join(timeout=5)
    finally:
        first.close()
    second = LocalDaskCluster(tmp_path / "c2")
    try:
        res = tune(spec, out, scheduler=second.address, progress=False, validate=False)
    finally:
        second.close()
    study = optuna.load_study(study_name="tune", storage=f"sqlite:///{out / 'optuna.sqlite'}")
    interrupted = set(study.user_attrs["interrupted_trials"])
    counted = [t for t in study.get_trials() if t.number not in interrupted]
    assert interrupted and res.n_interrupted == len(interrupted)
    assert len(counted) == 8 and all(t.state.name == "COMPLETE" for t in counted)
    # every cut-off trial asked again, and no candidate drawn twice by the resumed sampler
    kps = [t.params["ctrl.kp"] for t in counted]
    requeued = {t.user_attrs.get("requeued_from") for t in counted} - {None}
    assert requeued == interrupted
    assert len(set(kps)) == len(kps)
    with sqlite3.connect(out / "runs.sqlite") as c:
        assert {s for (s,) in c.execute("SELECT status FROM runs")} == {"ok"}


@pytest.mark.slow
def test_a_tuning_survives_a_killed_worker_and_a_killed_client(built_fmus, tmp_path):
    """On a real `dask scheduler` + `dask worker` deployment: one worker killed mid-tune (Dask
    reruns its task), then the client killed with kill -9; the resume ends with every trial of
    the budget final exactly once and no run stored as failed."""
    import optuna

    built_fmus["msd_plant"], built_fmus["pid"]
    scenario = slow_msd(tmp_path, 60.0)
    study_file = tune_study(tmp_path, scenario, trials=10, seed=9)
    out = tmp_path / "out"
    db = out / "runs.sqlite"
    cluster = LocalDaskCluster(tmp_path / "c", n_workers=3)
    try:
        cmd = [sys.executable, "-m", "cosim.cli", "tune", str(study_file), "--out", str(out),
               "--scheduler", cluster.address, "--no-progress", "--no-validation"]
        client_log = tmp_path / "client.log"
        client = subprocess.Popen(cmd, cwd=ROOT, start_new_session=True,
                                  stdout=open(client_log, "w"), stderr=subprocess.STDOUT)
        deadline = time.monotonic() + 300  # a wait, not a bound: a loaded host is slow
        while time.monotonic() < deadline and rows_in(db) < 2:
            time.sleep(0.02)
        cluster.kill_worker(0)
        while time.monotonic() < deadline and rows_in(db) < 4:
            time.sleep(0.02)
        os.killpg(client.pid, signal.SIGKILL)
        client.wait(timeout=30)
        stored_at_kill = rows_in(db)
        assert 4 <= stored_at_kill < 10, (
            f"{stored_at_kill} runs stored at the client's kill; its output:\n"
            + client_log.read_text()[-3000:] + cluster.logs())
        resumed = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=300)
        assert resumed.returncode == 0, resumed.stderr
    finally:
        cluster.close()
    study = optuna.load_study(study_name="tune", storage=f"sqlite:///{out / 'optuna.sqlite'}")
    interrupted = set(study.user_attrs.get("interrupted_trials", []))
    counted = [t for t in study.get_trials() if t.number not in interrupted]
    assert len(counted) == 10 and all(t.state.name == "COMPLETE" for t in counted)
    assert {t.user_attrs.get("requeued_from") for t in counted} - {None} == interrupted
    with sqlite3.connect(db) as c:
        labels = [lbl for (lbl,) in c.execute("SELECT label FROM runs")]
        assert {s for (s,) in c.execute("SELECT status FROM runs")} == {"ok"}
    assert len(labels) == len(set(labels))  # no run stored twice


@pytest.mark.slow
def test_a_sweep_survives_a_killed_client_on_a_real_deployment(built_fmus, tmp_path):
    """kill -9 of `cosim sweep --scheduler` mid-sweep on a `dask scheduler` + workers
    deployment; the same command again runs only what is missing: every point stored once,
    all ok."""
    built_fmus["msd_plant"], built_fmus["pid"]
    scenario = slow_msd(tmp_path, 600.0)  # ~0.5 s a run: a margin for a slow poll
    out = tmp_path / "out"
    db = out / "runs.sqlite"
    cluster = LocalDaskCluster(tmp_path / "c")
    try:
        cmd = [sys.executable, "-m", "cosim.cli", "sweep", str(scenario), "--grid",
               "ctrl.kp=" + ",".join(str(100 + 20 * i) for i in range(10)), "--scheduler",
               cluster.address, "--out", str(out), "--no-progress", "--no-recordings"]
        client = subprocess.Popen(cmd, cwd=ROOT, start_new_session=True,
                                  stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        deadline = time.monotonic() + 300  # a wait, not a bound: a loaded host is slow
        while time.monotonic() < deadline and rows_in(db) < 3:
            time.sleep(0.02)
        os.killpg(client.pid, signal.SIGKILL)
        client.wait(timeout=30)
        at_kill = rows_in(db)
        assert 3 <= at_kill < 10, "the sweep ended before the kill: nothing was tested"
        again = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=300)
        assert again.returncode == 0, again.stderr
        assert f"({at_kill} found in the store, not run again)" in again.stdout
    finally:
        cluster.close()
    with sqlite3.connect(db) as c:
        assert c.execute("SELECT COUNT(*), COUNT(DISTINCT label) FROM runs").fetchone() == (10, 10)
        assert {s for (s,) in c.execute("SELECT status FROM runs")} == {"ok"}


@pytest.mark.slow
def test_runs_go_on_when_the_worker_holding_the_shipped_fmus_dies(built_fmus, tmp_path):
    """The scheduler trims a broadcast FMU back to one copy (its active memory manager), so a
    worker killed can take the only copy with it; the runs that needed it come back cancelled
    ("already forgotten"), and the executor ships the FMUs again and runs them: every result
    ok, none not_run."""
    from cosim.studies.executor import Executor
    from cosim.studies.prepare import prepare

    built_fmus["msd_plant"], built_fmus["pid"]
    prep = prepare(slow_msd(tmp_path, 60.0))
    specs = [prep.spec(f"p{i}", {"ctrl.kp": 100.0 + 10 * i}) for i in range(6)]
    cluster = LocalDaskCluster(tmp_path / "c", n_workers=3)
    results: list = []  # the run results, or the exception that ended the thread
    # in a thread: a cluster that never answers fails the test instead of hanging the suite
    worker = threading.Thread(target=_ship_kill_and_run, daemon=True,
                              args=(Executor, cluster, prep, specs, results))
    try:
        worker.start()
        wait = 300.0  # a wait, not a bound: a loaded host is slow
        worker.join(timeout=wait)
        if worker.is_alive():
            import traceback
            stack = "".join(traceback.format_stack(sys._current_frames()[worker.ident]))
            raise AssertionError(f"the runs did not come back within {wait:g} s; where:\n{stack}")
    finally:
        cluster.close()
    if results and isinstance(results[-1], BaseException):
        raise results[-1]
    assert sorted(r["label"] for r in results) == [s.label for s in specs]
    assert [r["status"] for r in results] == ["ok"] * len(specs), \
        [r.get("error") for r in results]


def _ship_kill_and_run(Executor, cluster, prep, specs, results: list) -> None:
    """Ship the FMUs, wait until the scheduler has trimmed each to one copy, kill the worker
    holding the first (every run needs it), then run ``specs``; their results (or the
    exception) go into ``results``."""
    try:
        with Executor(cluster.address) as ex:
            ex.ship(prep.fmu_files)
            blobs = list(ex._blobs.values())
            deadline = time.monotonic() + 60  # a wait, not a bound: the trim is periodic
            while time.monotonic() < deadline:
                holders = list(ex.client.who_has(blobs).values())
                if all(len(ws) == 1 for ws in holders):
                    break
                time.sleep(0.2)
            assert all(len(ws) == 1 for ws in holders), f"the broadcast stayed on {holders}"
            by_address = {w: info["name"] for w, info in
                          ex.client.scheduler_info(n_workers=-1)["workers"].items()}
            cluster.kill_worker(int(by_address[holders[0][0]].lstrip("w")))
            for s in specs:
                ex.submit(s)
            results += [ex.next_result() for _ in specs]
    except BaseException as e:  # noqa: BLE001  (handed to the test's thread)
        results.append(e)
