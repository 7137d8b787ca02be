"""cosim replay: the arm drawn by MuJoCo's renderer from a recorded run, at the moments that
matter (the touch and the peak read off the recorded force), and as a GIF."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from cosim.cli import main

ROOT = Path(__file__).resolve().parents[1]
POINT = ROOT / "scenarios/paper/point_inspection.yaml"


@pytest.fixture(scope="module")
def touch_run(built_fmus, tmp_path_factory):
    """The point inspection until 1 s after the touch (about 5.2 s)."""
    for name in ("task", "admittance", "ik", "position_controller", "ft_estimator", "plant",
                 "flow", "gauge"):
        built_fmus[name]
    out = tmp_path_factory.mktemp("replay")
    assert main(["run", str(POINT), "--variant", "proposed_flow0.0", "--set",
                 "scenario.stop_time=6.2", "--out", str(out), "--no-progress"]) == 0
    return out / "proposed_flow0.0"


def test_the_still_shows_the_touch_and_the_peak_of_the_recorded_force(touch_run):
    from cosim.apps.replay.render import ArmRenderer, load_run, moments

    run = load_run(touch_run)
    shots = moments(run)
    labels = [what for _, what in shots]
    assert labels[0] == "start" and labels[1] == "just before the touch" and labels[-1] == "end"
    touch = run.time[np.argmax(run.force > 0)]
    assert shots[1][0] < touch and touch - shots[1][0] <= 0.0011
    peak = shots[2][0]
    assert run.force[np.searchsorted(run.time, peak)] == pytest.approx(run.force.max())
    r = ArmRenderer(run)
    try:
        start, pressing = r.frame(run.q[0]), r.frame(run.q[np.searchsorted(run.time, peak)])
    finally:
        r.close()
    assert start.shape == (360, 480, 3) and start.dtype == np.uint8
    assert start.std() > 5  # an arm and a pipe, not a blank frame
    assert np.mean(np.any(start != pressing, axis=2)) > 0.01  # the arm moved between them


def test_the_probe_is_drawn_where_the_recording_says_and_the_force_as_an_arrow(touch_run):
    """The recorded tip position (plant.p_ee_B, m in {B}), projected through the renderer's
    camera, falls on pixels of the probe's tip geom; at the touch the pipe's force is drawn."""
    from cosim.apps.replay.render import ARROW_RGBA, ArmRenderer, load_run

    run = load_run(touch_run)
    with np.load(touch_run / "recording.npz") as z:
        tip = np.stack([z[f"plant.p_ee_B[{i}]"] for i in (1, 2, 3)], axis=1)
    touch = int(np.argmax(run.force > 1.0))
    r = ArmRenderer(run)
    try:
        probe = r.geom_id("probe_tip")
        for i in (0, touch):
            ids = r.segmentation(run.q[i])
            u, v = r.project(tip[i])
            rows, cols = np.nonzero(ids == probe)
            assert rows.size > 0, "the probe's tip is not in the picture"
            # the tip point lies on the tip sphere's pixels (r = 15 mm: a few pixels here)
            nearest = np.min(np.hypot(cols - u, rows - v))
            assert nearest <= 2.0, (i, u, v, nearest)
        with_force = r.frame(run.q[touch], run.force_vector[touch])
        without = r.frame(run.q[touch])
    finally:
        r.close()
    px = with_force.astype(int)
    reddish = (px[:, :, 0] > px[:, :, 1] + 40) & (px[:, :, 0] > px[:, :, 2] + 40)  # ARROW_RGBA, shaded
    arrow = reddish & np.any(with_force != without, axis=2)
    assert ARROW_RGBA[0] > 0.9 and arrow.sum() > 20  # the arrow's pixels, only with the force


def test_cosim_replay_writes_the_still_and_the_gif(touch_run):
    from PIL import Image

    assert main(["replay", str(touch_run)]) == 0
    assert Image.open(touch_run / "replay.png").size[0] > 1000  # four frames side by side
    gif = touch_run / "clip.gif"
    assert main(["replay", str(touch_run), "--out", str(gif), "--start", "4.8", "--stop", "5.8",
                 "--fps", "10"]) == 0
    assert Image.open(gif).n_frames == 11  # 1 s at 10 frames a second, both ends


def test_a_run_without_joint_angles_is_one_line(built_fmus, tmp_path, capsys):
    built_fmus["msd_plant"], built_fmus["pid"]
    assert main(["run", str(ROOT / "scenarios/examples/msd_pid.yaml"), "--variant", "soft",
                 "--out", str(tmp_path), "--no-progress"]) == 0
    capsys.readouterr()
    assert main(["replay", str(tmp_path / "soft")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "plant.q[1..6] were not recorded" in err[0]
    assert main(["replay", str(tmp_path)]) == 2
    assert "its variants: soft" in capsys.readouterr().err


def test_the_mcap_export_holds_every_recorded_sample(touch_run, tmp_path):
    import json

    from mcap.reader import make_reader

    out = tmp_path / "run.mcap"
    assert main(["replay", str(touch_run), "--mcap", str(out)]) == 0
    with np.load(touch_run / "recording.npz") as z:
        rec = {k: z[k] for k in z.files}
    seen: dict[str, list] = {}
    with open(out, "rb") as f:
        for schema, channel, message in make_reader(f).iter_messages():
            seen.setdefault(channel.topic, []).append((message.log_time, json.loads(message.data)))
    assert set(seen) == {"/" + k.split(".")[0] for k in rec if k != "time"}
    plant = seen["/plant"]
    assert len(plant) == rec["time"].size
    i = int(np.argmax(rec["plant.contact_normal_force"]))
    t, msg = plant[i]
    assert t == round(rec["time"][i] * 1e9)
    assert msg["contact_normal_force"] == rec["plant.contact_normal_force"][i]
    assert msg["q[2]"] == rec["plant.q[2]"][i]
