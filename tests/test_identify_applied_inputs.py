"""cosim identify on a HIL log replays the inputs the emulator applied, tick by tick: a real
`cosim hil run` of the excitation through the fault relay (inputs and outputs lost, so that
ticks hold an input and steps hold their outputs) is reproduced bit for bit by a replay of the
same plant with the emulator's record, and not without it; a log without the record falls back
to the rows as sent and says so. Counts and data only, never latencies."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from cosim.identify.applied import read_schedule
from cosim.identify.logs import read_log
from cosim.identify.replay import FmuModel, Replay

ROOT = Path(__file__).resolve().parents[1]
EXCITATION = ROOT / "scenarios" / "identification" / "excitation.yaml"
HIL_EXCITATION = ROOT / "scenarios" / "identification" / "hil_excitation.yaml"
#: the FMU inputs <- log columns of scenarios/identification/plant.identify.yaml
INPUTS = {"q_ref": "exc.q_ref", "qd_ref": "exc.qd_ref", "v_current_B": "flow.v_current_B",
          "v_turbulence_B": "flow.v_turbulence_B", "turbulence_std": "flow.turbulence_std",
          "turbulence_correlation_time": "flow.turbulence_correlation_time",
          "turbulence_length_scale": "flow.turbulence_length_scale"}


@pytest.fixture(scope="module")
def hil_log(built_fmus, tmp_path_factory) -> Path:
    """2 s of the excitation on the bench (the emulator serving plant.fmu), 5 % of the data
    PDUs lost each way (seeded): lost inputs make ticks apply an older input, lost outputs make
    steps hold the last ones."""
    built_fmus["plant"], built_fmus["hil_plant"]
    out = tmp_path_factory.mktemp("hil_identify")
    proc = subprocess.run(
        [sys.executable, "-m", "cosim.cli", "hil", "run", str(HIL_EXCITATION), "--variant", "fit",
         "--set", "scenario.stop_time=2", "--set", "exc.t_start=0.1", "--set", "exc.T_ramp=0.3",
         "--set", "exc.f_base=1.0", "--set", "exc.duration=1.8",
         "--faults-up", "loss=0.05", "--faults-down", "loss=0.05", "--seed", "3",
         "--out", str(out)], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    return out / "fit" / "recording.npz"


def _replay(log_path: Path) -> tuple[Replay, dict, np.ndarray, FmuModel]:
    from cosim.scenario import load_scenario, resolve

    sc = load_scenario(EXCITATION, variant="fit")
    values = dict(resolve(sc).values["plant"])
    model = FmuModel.open(str(sc.components["plant"].fmu_path))
    log = read_log(log_path)
    outputs = model.scalars("q") + model.scalars("q_motor") + model.scalars("tau_motor")
    rp = Replay(model, log, INPUTS, outputs, 0.001, {})
    measured = np.hstack([log.column(c, 6, "") for c in
                          ("plant.q", "plant.q_motor", "plant.tau_motor")])
    return rp, values, measured, model


def test_the_bench_log_is_replayed_bit_for_bit_with_the_applied_inputs(hil_log):
    rp, values, measured, model = _replay(hil_log)
    try:
        sched = rp.schedule
        assert sched is not None and rp.note.startswith("replayed the inputs the emulator")
        # the faults did what they are for: ticks held an input, steps held their outputs
        assert sched.held_inputs > 0
        held_rows = int(np.sum(sched.ticks[2:] == sched.ticks[1:-1]))
        assert held_rows > 0
        assert np.ptp(measured[:, 1]) > 0.05  # the arm moved
        applied = rp.run(values)
        assert np.array_equal(applied, measured)
        rp.schedule = None  # the rows as the master sent them
        sent = rp.run(values)
        differ = np.any(sent != measured, axis=1)
        assert differ.sum() > 100
    finally:
        model.close()


def test_a_log_without_the_record_is_replayed_as_sent_and_says_so(hil_log, tmp_path):
    folder = tmp_path / "old"
    shutil.copytree(hil_log.parent, folder)
    # an older bench's timing CSV: the first five columns only
    timing = folder / "emulator_timing.csv"
    timing.write_text("".join(",".join(ln.split(",")[:5]) + "\n"
                              for ln in timing.read_text().splitlines()))
    rp, values, measured, model = _replay(folder / "recording.npz")
    try:
        assert rp.schedule is None
        assert "no record of the applied inputs" in rp.note and "input_seq" in rp.note
        y = rp.run(values)
        assert y.shape == measured.shape and not np.array_equal(y, measured)
    finally:
        model.close()


def test_steps_that_do_not_match_the_recording_are_one_line(hil_log, tmp_path):
    from cosim.studies.errors import InputError

    folder = tmp_path / "bad"
    shutil.copytree(hil_log.parent, folder)
    log = read_log(folder / "recording.npz")
    with pytest.raises(InputError, match="do not match the recording's rows"):
        read_schedule(folder, log.time, 0.002)


def test_the_noise_of_a_lossy_log_comes_from_the_rows_the_link_left_alone(hil_log, tmp_path):
    """The held and shifted rows' third differences are the link's: from the others the joint
    encoders' noise is their quantisation's, quantum / sqrt(12) (2^19 counts per revolution)."""
    from cosim.identify.problem import Problem, noise_estimate
    from cosim.identify.spec import load_spec

    spec = tmp_path / "hil.identify.yaml"
    text = (ROOT / "scenarios" / "identification" / "plant.identify.yaml").read_text()
    lines = []
    for ln in text.splitlines():
        if ln.startswith("scenario:"):
            ln = f"scenario: {EXCITATION}"
        elif ln.startswith("logs:"):
            ln = f"logs: [{hil_log}]"
        elif ln.startswith("validate:"):
            ln = "validate: []"
        lines.append(ln)
    spec.write_text("\n".join(lines) + "\n")
    problem = Problem(load_spec(spec))
    try:
        q = next(s for s in problem.signals if s.output == "q")
        assert q.estimated
        quantisation = 2 * np.pi / 2 ** 19 / np.sqrt(12.0)
        # joints 1-5 (joint 6's fast motion has a third difference of its own above it)
        assert np.all(np.abs(q.noise[:5] / quantisation - 1.0) < 0.2), q.noise
        every_row = noise_estimate(problem.measured[0][:, :6])
        assert np.all(every_row[:5] > 10 * q.noise[:5])
    finally:
        problem.close()
