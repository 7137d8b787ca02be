"""Pictures of the arm from a recorded run, drawn by MuJoCo's own renderer (offscreen, EGL):
a still sheet of the moments that matter (approach, first touch, peak force, end) above the
contact force, or an animated GIF of the whole run.

    cosim replay results/point_inspection-.../proposed_flow0.0            # replay.png beside it
    cosim replay RUN_DIR --gif --speed 2 --fps 15                          # view.gif
    cosim replay RUN_DIR --at 2.4,2.6,3.0 --out touch.png

The arm is posed from the recorded joint angles ``plant.q[1..6]`` (rad, the output-side
encoders the controllers read: the link angles within one count) and the pipe from the
run's ``plant.pipe_pos_B`` / ``plant.pipe_rpy_B`` (m, rad, {B}), so any recorded run of the
plant can be viewed, a HIL run's ``hil_plant.q`` too. The contact force is
``plant.contact_normal_force`` (N, the pipe on the probe along the surface normal) when
recorded, and ``plant.F_contact_B[1..3]`` (N, {B}) is drawn as a red arrow from the probe tip
(1 cm per newton). Nothing is simulated here: the pictures show what the run recorded.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ...errors import UsageError

N_JOINTS = 6
WIDTH, HEIGHT = 480, 360  # px of one frame
ARROW_M_PER_N = 0.01  # the contact force's arrow: 1 cm per newton, drawn from the probe tip
ARROW_RGBA = (0.95, 0.15, 0.1, 1.0)
ARROW_OFFSET_M = 0.08  # beside the tip, towards the camera's right
#: a camera beside the arm, looking at the probe and the top of the pipe ({B}: z up, the
#: pipe ahead along +x): distance m, azimuth and elevation deg, look-at point m
CAMERA = {"distance": 0.95, "azimuth": 120.0, "elevation": -10.0, "lookat": (0.45, 0.0, 0.12)}


@dataclass
class RecordedRun:
    folder: Path
    time: np.ndarray  # s
    q: np.ndarray  # rad, (samples, 6)
    force: np.ndarray | None  # N, the contact normal force, if recorded
    force_vector: np.ndarray | None  # N, (samples, 3): the pipe's force on the probe in {B}
    plant: str  # the component name whose q was recorded
    pipe_pos: list[float] | None  # m, {B}
    pipe_rpy: list[float] | None  # rad
    title: str


def load_run(folder: Path) -> RecordedRun:
    """A run folder of ``cosim run`` / ``cosim hil run`` (recording.npz and run.json)."""
    folder = Path(folder)
    rec_file = folder / "recording.npz"
    if not rec_file.is_file():
        variants = sorted(p.name for p in folder.iterdir() if (p / "recording.npz").is_file()) \
            if folder.is_dir() else []
        hint = f"; its variants: {', '.join(variants)} (give one of those folders)" \
            if variants else ""
        raise UsageError(f"{folder}: no recording.npz (expected a run's folder){hint}")
    with np.load(rec_file) as z:
        names = set(z.files)
        plant = next((c for c in ("plant", "hil_plant") if f"{c}.q[1]" in names), None)
        if plant is None:
            raise UsageError(f"{rec_file}: the joint angles plant.q[1..6] were not recorded; add "
                             "plant.q to the scenario's record.variables")
        time = np.array(z["time"])
        q = np.stack([z[f"{plant}.q[{j}]"] for j in range(1, N_JOINTS + 1)], axis=1)
        force_name = f"{plant}.contact_normal_force"
        force = np.array(z[force_name]) if force_name in names else None
        vec = [f"{plant}.F_contact_B[{i}]" for i in (1, 2, 3)]
        force_vector = np.stack([z[n] for n in vec], axis=1) if all(n in names for n in vec) \
            else None
    info = {}
    if (folder / "run.json").is_file():
        info = json.loads((folder / "run.json").read_text())
    pipe_pos, pipe_rpy = _pipe_pose(info, plant)
    title = " ".join(str(x) for x in (info.get("scenario"), info.get("variant")) if x) \
        or folder.name
    return RecordedRun(folder, time, q, force, force_vector, plant, pipe_pos, pipe_rpy, title)


def _pipe_pose(info: dict, plant: str) -> tuple[list | None, list | None]:
    """The pipe's pose the run used: the scenario's plant values with the run's --set values."""
    if not info.get("file"):
        return None, None
    try:
        from ...scenario import load_scenario

        sc = load_scenario(info["file"], variant=info.get("variant"), sets=info.get("sets") or [])
    except Exception:  # the scenario moved or changed: the MJCF's pipe
        return None, None
    comp = sc.components.get(plant)
    values = {v.variable: v.value for v in (comp.values if comp else [])}
    return values.get("pipe_pos_B"), values.get("pipe_rpy_B")


class ArmRenderer:
    """The plant's MJCF, posed and drawn offscreen."""

    def __init__(self, run: RecordedRun, width: int = WIDTH, height: int = HEIGHT):
        os.environ.setdefault("MUJOCO_GL", "egl")
        import mujoco

        from fmus.plant.model import MJCF_PATH

        self.mj = mujoco
        self.model = mujoco.MjModel.from_xml_path(str(MJCF_PATH))
        self.data = mujoco.MjData(self.model)
        body = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_BODY, "pipe")
        if run.pipe_pos is not None:
            self.model.body_pos[body] = run.pipe_pos
        if run.pipe_rpy is not None:
            quat = np.zeros(4)
            mujoco.mju_euler2Quat(quat, np.asarray(run.pipe_rpy, float), "xyz")
            self.model.body_quat[body] = quat
        try:
            self.renderer = mujoco.Renderer(self.model, height, width)
        except Exception as e:  # no EGL (or no display for another MUJOCO_GL)
            raise UsageError(f"cannot render offscreen with MUJOCO_GL={os.environ['MUJOCO_GL']}: "
                             f"{str(e).splitlines()[0]} (install EGL, e.g. Debian's libegl1 "
                             "libegl-mesa0 libgl1-mesa-dri; in Python, set MUJOCO_GL=egl "
                             "before mujoco is first imported)") from None
        self.camera = mujoco.MjvCamera()
        self.camera.distance = CAMERA["distance"]
        self.camera.azimuth = CAMERA["azimuth"]
        self.camera.elevation = CAMERA["elevation"]
        self.camera.lookat[:] = CAMERA["lookat"]

    def pose(self, q: np.ndarray) -> None:
        """The arm at joint angles q (rad)."""
        self.data.qpos[:N_JOINTS] = q
        self.mj.mj_kinematics(self.model, self.data)

    def tip(self) -> np.ndarray:
        """The probe tip (site tool_tip) of the current pose, m in {B}."""
        site = self.mj.mj_name2id(self.model, self.mj.mjtObj.mjOBJ_SITE, "tool_tip")
        return self.data.site_xpos[site].copy()

    def frame(self, q: np.ndarray, force: np.ndarray | None = None) -> np.ndarray:
        """The arm at joint angles q (rad), with the pipe's force on the probe (N, {B}) as an
        arrow from the tip if given: an RGB image (height, width, 3), uint8."""
        self.pose(q)
        self.renderer.update_scene(self.data, self.camera)
        if force is not None and np.linalg.norm(force) > 1e-3:
            # beside the tip (the probe would hide an arrow along its own axis), pointing the
            # way the pipe pushes, its length the force
            cam = self.renderer.scene.camera[0]
            side = np.cross(np.asarray(cam.forward), np.asarray(cam.up))
            start = self.tip() + ARROW_OFFSET_M * side / np.linalg.norm(side)
            self._arrow(start, start + ARROW_M_PER_N * np.asarray(force, float))
        return self.renderer.render().copy()

    def segmentation(self, q: np.ndarray) -> np.ndarray:
        """The geom id drawn at each pixel (-1: background) of the arm at q."""
        self.pose(q)
        self.renderer.update_scene(self.data, self.camera)
        self.renderer.enable_segmentation_rendering()
        try:
            ids = self.renderer.render()[:, :, 0].copy()
        finally:
            self.renderer.disable_segmentation_rendering()
        return ids

    def geom_id(self, name: str) -> int:
        return self.mj.mj_name2id(self.model, self.mj.mjtObj.mjOBJ_GEOM, name)

    def project(self, point) -> tuple[float, float]:
        """The pixel (column, row from the top) where the scene's camera sees ``point`` (m,
        {B}); call after a frame or segmentation of the pose."""
        # the scene holds a stereo pair (eyes apart by the model's ipd); a mono picture is
        # drawn from their mean
        cam, other = self.renderer.scene.camera[0], self.renderer.scene.camera[1]
        fwd, up = np.asarray(cam.forward), np.asarray(cam.up)
        right = np.cross(fwd, up)
        d = np.asarray(point, float) - (np.asarray(cam.pos) + np.asarray(other.pos)) / 2.0
        z = d @ fwd
        x = (d @ right) * cam.frustum_near / z  # on the near plane
        y = (d @ up) * cam.frustum_near / z
        half_w = cam.frustum_width / 2.0 if cam.frustum_width else \
            (cam.frustum_top - cam.frustum_bottom) / 2.0 * self.renderer.width / self.renderer.height
        u = (x - cam.frustum_center + half_w) / (2 * half_w) * self.renderer.width
        v = (cam.frustum_top - y) / (cam.frustum_top - cam.frustum_bottom) * self.renderer.height
        return float(u), float(v)

    def _arrow(self, start, end) -> None:
        scene = self.renderer.scene
        if scene.ngeom >= scene.maxgeom:
            return
        g = scene.geoms[scene.ngeom]
        self.mj.mjv_initGeom(g, self.mj.mjtGeom.mjGEOM_ARROW, np.zeros(3), np.zeros(3),
                             np.zeros(9), np.asarray(ARROW_RGBA, np.float32))
        self.mj.mjv_connector(g, self.mj.mjtGeom.mjGEOM_ARROW, 0.008, np.asarray(start, float),
                              np.asarray(end, float))
        scene.ngeom += 1

    def close(self) -> None:
        self.renderer.close()


def moments(run: RecordedRun) -> list[tuple[float, str]]:
    """(time s, what) of the moments a still sheet shows: the start, the first touch, the
    largest contact force, the end (without a force: start, thirds, end)."""
    t = run.time
    if run.force is None or not np.any(run.force > 0.0):
        return [(float(x), "") for x in np.linspace(t[0], t[-1], 4)]
    touch = int(np.argmax(run.force > 0.0))
    peak = int(np.argmax(run.force))
    out = [(float(t[0]), "start"), (float(t[max(touch - 1, 0)]), "just before the touch"),
           (float(t[peak]), f"peak {run.force[peak]:.1f} N"), (float(t[-1]), "end")]
    return sorted(dict((round(a, 6), (a, b)) for a, b in out).values())


def _force(run: RecordedRun, i: int) -> np.ndarray | None:
    return None if run.force_vector is None else run.force_vector[i]


def _index(run: RecordedRun, at: float) -> int:
    return int(np.clip(np.searchsorted(run.time, at), 0, run.time.size - 1))


def still(run: RecordedRun, out: Path, at: list[float] | None = None) -> Path:
    """A sheet of frames at ``at`` (default :func:`moments`) above the contact force."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    shots = [(a, "") for a in at] if at else moments(run)
    r = ArmRenderer(run)
    try:
        frames = [r.frame(run.q[_index(run, a)], _force(run, _index(run, a))) for a, _ in shots]
    finally:
        r.close()
    n = len(frames)
    fig = plt.figure(figsize=(3.2 * n, 4.6 if run.force is not None else 3.0))
    grid = fig.add_gridspec(2 if run.force is not None else 1, n,
                            height_ratios=[2.4, 1] if run.force is not None else [1])
    for k, (img, (a, what)) in enumerate(zip(frames, shots)):
        ax = fig.add_subplot(grid[0, k])
        ax.imshow(img)
        ax.set_axis_off()
        i = _index(run, a)
        force = f", {run.force[i]:.1f} N" if run.force is not None else ""
        ax.set_title(f"t = {run.time[i]:.2f} s{force}" + (f"\n{what}" if what else ""),
                     fontsize=9)
    if run.force is not None:
        ax = fig.add_subplot(grid[1, :])
        ax.plot(run.time, run.force, lw=0.8)
        for a, _ in shots:
            ax.axvline(run.time[_index(run, a)], color="0.6", lw=0.6, ls="--")
        ax.set_xlabel("time (s)")
        ax.set_ylabel("contact force (N)")
        ax.grid(alpha=0.3)
    fig.suptitle(run.title, fontsize=10)
    fig.tight_layout()
    fig.savefig(out, dpi=100)
    plt.close(fig)
    return out


def animation(run: RecordedRun, out: Path, fps: float = 15.0, speed: float = 1.0,
              start: float | None = None, stop: float | None = None) -> Path:
    """An animated GIF: ``speed`` s of the run per second of the GIF, ``fps`` frames a second,
    the time and contact force written on each frame."""
    from PIL import Image, ImageDraw

    t0 = run.time[0] if start is None else start
    t1 = run.time[-1] if stop is None else stop
    if not (t1 > t0):
        raise UsageError(f"--start {t0:g} s must be before --stop {t1:g} s")
    times = np.arange(t0, t1 + 1e-9, speed / fps)
    r = ArmRenderer(run, width=WIDTH, height=HEIGHT)
    images = []
    try:
        for a in times:
            i = _index(run, a)
            img = Image.fromarray(r.frame(run.q[i], _force(run, i)))
            text = f"t = {run.time[i]:5.2f} s" + (f"   F = {run.force[i]:5.1f} N"
                                                 if run.force is not None else "")
            ImageDraw.Draw(img).text((8, 8), text, fill=(255, 255, 255))
            images.append(img.convert("P", palette=Image.ADAPTIVE))
    finally:
        r.close()
    images[0].save(out, save_all=True, append_images=images[1:], duration=int(1000 / fps),
                   loop=0, optimize=False)
    return out
