"""The paper's F/T calibration (Sec. III, eqs. 7-12) done in co-simulation, and its files.

:func:`calibrate` (``cosim calibrate``): the arm (plant FMU) is held by the position controller
FMU at a set of static poses, one after the other (events change the joint reference q_c); the
flow FMU sets the current (0 m/s as in the paper). For each pose, the raw wrench ft_raw_S and the
joint angles are averaged over the last part of the hold, when the arm is at rest; the
least-squares fit of :mod:`controllers.calibration` gives gamma, written as a parameter file
(``gamma: [...]``) that scenarios load with ``parameters_file:`` on their ft_estimator
component, with a JSON sidecar (``<name>.meta.json``) saying how it was made. The generated
scenario is kept next to the parameter file so that the calibration can be re-run and inspected.

:func:`make_flow_calibration`: the under-flow calibrations that ``force_estimation.yaml`` uses
(Fig. 9), i.e. :func:`calibrate` repeated in the current of the experiment (mean speed V along
-y of {B}, 5 % Gauss-Markov turbulence, 0.5 s correlation time), with 8 poses that turn the
sensor about the flow axis y_B only (pitch joints j2, j3, j5 with j1 = 0), around the
experiment's posture but held out from it (no pose within 0.4 rad of it per joint; seeds of the
flow and of the sensor noise other than the evaluation's). The flow then has the same direction in {S} at every pose, so its mean load
on the tool is a constant of {S} that the fit takes into f_off and mu_off. With the default
poses (which also turn the sensor about other axes) it is not a constant of {S}: the fit leaves
a 2.9 N residual and the bias (docs/paper/free_and_gauge.md). Run them with
``python scenarios/paper/calibration/flow_calibrations.py [still | POSTURE SPEED]``;
:func:`make_still_water_calibration` makes the 0 m/s file of every scenario the same way.

:func:`read_calibration`, :func:`calibration_files`: what the report shows of the committed
files, read from their sidecars.
"""

from __future__ import annotations

import datetime as _dt
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

from cosim.errors import CosimError


@dataclass
class CalibrationRun:
    gamma: np.ndarray
    residual_force_N: float
    residual_torque_Nm: float
    condition: float
    parameter_file: Path
    scenario_file: Path
    poses_measured: np.ndarray


# ----------------------------------------------------------------- the procedure (cosim calibrate)


def calibration_scenario(poses: np.ndarray, hold: float, flow_speed: float,
                         plant_parameters: dict | None = None) -> dict:
    """The co-simulation that visits every pose; a plain scenario document."""
    events = [{"at": round(i * hold, 6), "set": {"hold.q_c": [float(x) for x in pose]}}
              for i, pose in enumerate(poses) if i > 0]
    return {
        "name": "ft_calibration",
        "description": "static poses for the F/T tool-parameter calibration (paper Sec. III)",
        "stop_time": round(len(poses) * hold, 6),
        "step": 0.001,
        "components": {
            # the hold law moves the arm from pose to pose; its drives (realistic preset) damp the
            # rotors without a reference of their own (velocity mode, qd_ref 0, no integral)
            "plant": {"fmu": "plant",
                      "parameters": {"brake": False, "q0": [float(x) for x in poses[0]],
                                     "qd_ref": 0.0, "q_ref": 0.0,
                                     "drive_velocity_integral_time": 0.0,
                                     **(plant_parameters or {})}},
            "flow": {"fmu": "flow", "step": 0.01, "parameters": {"mean_speed": flow_speed}},
            "hold": {"fmu": "position_controller",
                     "parameters": {"control_law": "ctc_usde", "q_c": [float(x) for x in poses[0]],
                                    "qd_c": 0.0, "qdd_c": 0.0, "F_ext_B": 0.0}},
        },
        "connections": ["plant.q -> hold.q", "plant.qd -> hold.qd", "hold.tau -> plant.tau",
                        "flow.v_current_B -> plant.v_current_B",
                        "flow.v_turbulence_B -> plant.v_turbulence_B",
                        "flow.turbulence_std -> plant.turbulence_std",
                        "flow.turbulence_correlation_time -> plant.turbulence_correlation_time",
                        "flow.turbulence_length_scale -> plant.turbulence_length_scale"],
        "events": events,
        "record": {"interval": 0.01, "variables": ["plant.q", "plant.ft_raw_S", "plant.qd"]},
    }


def _seeds(doc: dict) -> dict:
    """``{component.seed: value}`` of the components whose seed the scenario sets (the others
    run with their FMU's default seed)."""
    return {f"{c}.seed": body["parameters"]["seed"] for c, body in doc["components"].items()
            if "seed" in body.get("parameters", {})}


def calibrate(out: Path, poses=None, hold: float = 3.0, settle: float = 2.0,
              flow_speed: float = 0.0, sets: list[str] | None = None,
              about: dict | None = None) -> CalibrationRun:
    """Hold every pose ``hold`` s, average the last ``hold - settle`` s, fit gamma; write
    ``out``, its sidecar and ``<out>_scenario.yaml``. ``about`` adds keys to the sidecar (e.g.
    the posture and purpose of a flow calibration)."""
    from controllers import calibration
    from controllers.robot_model import RobotModel
    from cosim.master import Master
    from cosim.scenario import load_scenario, resolve

    poses = np.asarray(calibration.default_poses() if poses is None else poses, dtype=float)
    if poses.ndim != 2 or poses.shape[1] != 6 or len(poses) < 4:
        raise CosimError("calibrate: poses must be a list of at least 4 joint vectors of 6 "
                         "angles (rad)")
    if not 0 < settle < hold:
        raise CosimError(f"calibrate: need 0 < settle ({settle}) < hold ({hold}) seconds")
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    scenario_file = out.with_name(out.stem + "_scenario.yaml")
    doc = calibration_scenario(poses, hold, flow_speed)
    for item in sets or []:  # written into the scenario so that it re-runs as it ran
        key, _, text = item.partition("=")
        comp, _, var = key.strip().partition(".")
        if comp not in doc["components"] or not var:
            raise CosimError(f"calibrate: --set {item}: expected plant|flow|hold.variable=value")
        doc["components"][comp].setdefault("parameters", {})[var] = yaml.safe_load(text)
    scenario_file.write_text(yaml.safe_dump(doc, sort_keys=False))
    rec, stats = Master(resolve(load_scenario(scenario_file))).run()
    if stats.error:
        raise CosimError(f"calibrate: the co-simulation failed: {stats.error}")
    t = rec.time
    q_cols = [f"plant.q[{i}]" for i in range(1, 7)]
    w_cols = [f"plant.ft_raw_S[{i}]" for i in range(1, 7)]
    qd_cols = [f"plant.qd[{i}]" for i in range(1, 7)]
    q_mean, w_mean = [], []
    for i in range(len(poses)):
        win = (t >= i * hold + settle - 1e-9) & (t < (i + 1) * hold - 1e-9)
        # the arm's mean rate over 0.1 s: a sensed qd (differentiated encoder counts) steps by
        # a count per sample, which is noise, not motion
        qd_w = np.column_stack([rec[c][win] for c in qd_cols])
        n_avg = max(1, int(round(0.1 / max(float(np.median(np.diff(t))), 1e-9))))
        kernel = np.ones(n_avg) / n_avg
        smooth = np.column_stack([np.convolve(col, kernel, "valid") for col in qd_w.T]) \
            if len(qd_w) >= n_avg else qd_w
        speed = float(np.max(np.abs(smooth)))
        # 0.03 rad/s: on the realistic plant the hold servo hunts a little at some poses
        # (stick-slip against the drives' springs); the tool's inertial force of such a motion
        # is ~0.1 N, below the sensor's noise
        if speed > 0.03:
            raise CosimError(f"calibrate: the arm is still moving at pose {i + 1} "
                             f"(|qd| up to {speed:.3g} rad/s); use a longer --hold/--settle")
        q_mean.append([float(np.mean(rec[c][win])) for c in q_cols])
        w_mean.append([float(np.mean(rec[c][win])) for c in w_cols])
    model = RobotModel.from_mjcf()
    try:
        result = calibration.calibrate_joint_poses(np.array(q_mean), np.array(w_mean), model)
    except calibration.IllConditionedPoses as e:
        raise CosimError(f"calibrate: {e}") from None
    metadata = {
        "made_by": "cosim calibrate",
        "date": _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ"),
        "hold_s": hold, "settle_s": settle, "flow_speed_m_s": flow_speed,
        "overrides": list(sets or []), "seeds": _seeds(doc),
        "scenario_file": scenario_file.name,
        "poses_rad": poses.tolist(), "poses_measured_rad": q_mean,
        **(about or {}),
    }
    calibration.write_parameter_file(result, out, metadata)
    res_f, res_t = result.residual
    return CalibrationRun(np.asarray(result.gamma), res_f, res_t, result.condition, out,
                          scenario_file, np.array(q_mean))


# ----------------------------------------------------------------- the paper's flow calibrations

#: Joint postures of the force-estimation experiment (Fig. 7), rad.
HOME = np.array([0.0, 0.7678, 1.4274, 0.0, 0.9463, 0.0])
MINUS_Z = np.array([0.0, 0.7678, 1.4274, np.pi / 2, np.pi / 2, 0.0])  # z_S = +y_B
PLUS_X = HOME + np.array([0, 0, 0, 0, 0, -np.pi / 2])          # x_S = -y_B
POSTURES = {"minus_z": MINUS_Z, "plus_x": PLUS_X}
#: Held out: no calibration pose lies closer than this to the posture it is evaluated at (rad,
#: the largest joint difference).
HELD_OUT_MIN_RAD = 0.4
#: Poses of each posture: rotations about y_B by d, split over two pitch joints, rad. The
#: posture itself (d = 0) and its neighbourhood (|d| < 0.8 rad, 0.4 rad per joint) are held out.
FAMILIES = {
    "minus_z": [MINUS_Z + np.array([0, d / 2, d / 2, 0, 0, 0])
                for d in (-2.0, -1.6, -1.2, -0.8, 0.8, 1.2, 1.6, 2.0)],
    "plus_x": [PLUS_X + np.array([0, 0, d / 2, 0, d / 2, 0])
               for d in (-2.0, -1.6, -1.2, -0.8, 0.8, 1.2, 1.6, 2.0)],
}
FLOW_SPEEDS = (0.5, 1.0)  # m/s; 0 m/s uses the default poses (gamma_flow0.0.yaml)
TURBULENCE = 0.05  # sigma / mean speed
#: the calibrations are made on the plant the paper scenarios run on (every realism term on)
REALISTIC_PLANT = ("plant.preset=realistic",)
#: The seeds force_estimation.yaml evaluates with (flow and sensor noise) ...
EVALUATION_SEEDS = {"flow.seed": 11, "plant.seed": 1}
#: ... and those of the calibrations, all different from them (held out).
CALIBRATION_SEEDS = {("still", 0.0): {"flow.seed": 30, "plant.seed": 31},
                     ("minus_z", 0.5): {"flow.seed": 32, "plant.seed": 33},
                     ("minus_z", 1.0): {"flow.seed": 34, "plant.seed": 35},
                     ("plus_x", 0.5): {"flow.seed": 36, "plant.seed": 37},
                     ("plus_x", 1.0): {"flow.seed": 38, "plant.seed": 39}}


def flow_overrides(posture: str, speed: float) -> dict:
    """The calibration co-simulation in the experiment's current, with its own seeds. The hold
    servo is stiffer (Kp_joint 256, Kv_joint 32) than the controller's default because
    :func:`calibrate` refuses poses where the arm still moves (|qd| > 0.02 rad/s), which the
    turbulence at 1 m/s causes with the default gains."""
    return {"plant.pipe_enabled": 0, "flow.direction_B": [0.0, -1.0, 0.0],
            "flow.turbulence_intensity": TURBULENCE * speed,
            "flow.turbulence_time_constant": 0.5, "flow.ramp_time": 1.0,
            **CALIBRATION_SEEDS[(posture, speed)],
            "hold.Kp_joint": 256.0, "hold.Kv_joint": 32.0,
            # the paper scenarios' plant and flow: L = U tau (fmus/plant/README.md, "Flow")
            "flow.integral_length_scale": 0.5 * speed,
            **{k: v for k, v in (item.split("=") for item in REALISTIC_PLANT)}}


def held_out(poses, posture: str) -> dict:
    """How far the calibration poses are from the evaluated posture, and the seeds, for the
    sidecar. Raises when a pose or a seed is not held out."""
    gap = float(np.min(np.max(np.abs(np.asarray(poses) - POSTURES[posture]), axis=1)))
    if gap < HELD_OUT_MIN_RAD - 1e-9:
        raise CosimError(f"calibration of {posture}: a pose is {gap:.3g} rad from the evaluated "
                         f"posture; held-out poses keep at least {HELD_OUT_MIN_RAD} rad")
    return {"evaluated_posture_rad": POSTURES[posture].tolist(),
            "nearest_pose_rad": gap, "evaluation_seeds": EVALUATION_SEEDS}


def _calibration_dir(out_dir: Path | None) -> Path:
    if out_dir is not None:
        return Path(out_dir)
    from fmus.paths import project_root

    return project_root() / "scenarios" / "paper" / "calibration"


def _seed_sets(key) -> list[str]:
    seeds = CALIBRATION_SEEDS[key]
    same = [k for k, v in seeds.items() if EVALUATION_SEEDS.get(k) == v]
    if same:
        raise CosimError(f"calibration {key}: {', '.join(same)} equal the evaluation's")
    return [f"{k}={v}" for k, v in seeds.items()]


def make_still_water_calibration(out_dir: Path | None = None,
                                 prog: str = "flow_calibrations.py") -> CalibrationRun:
    """``gamma_flow0.0.yaml``: the paper's still-water calibration with the 12 default poses
    (none near the evaluated postures) and seeds of its own."""
    from controllers import calibration as cal

    poses = cal.default_poses()
    about = {"purpose": "still-water calibration (0 m/s) of every paper scenario",
             "made_by": f"{prog} still",
             "held_out": {p: held_out(poses, p) for p in POSTURES}}
    return calibrate(_calibration_dir(out_dir) / "gamma_flow0.0.yaml", poses=poses, hold=5.0,
                     settle=3.0, flow_speed=0.0,
                     sets=_seed_sets(("still", 0.0)) + list(REALISTIC_PLANT)
                     + ["hold.Kp_joint=256.0", "hold.Kv_joint=32.0"], about=about)


def make_flow_calibration(posture: str, speed: float, out_dir: Path | None = None,
                          prog: str = "flow_calibrations.py") -> CalibrationRun:
    """``gamma_<posture>_flow<speed>.yaml`` (and sidecar, scenario) in ``out_dir`` (default:
    the project's ``scenarios/paper/calibration/``)."""
    if posture not in FAMILIES:
        raise CosimError(f"flow calibration: unknown posture {posture!r}; expected one of "
                         f"{', '.join(FAMILIES)}")
    if (posture, speed) not in CALIBRATION_SEEDS:
        raise CosimError(f"flow calibration: no seeds for {posture} at {speed} m/s; expected "
                         f"a speed of {', '.join(map(str, FLOW_SPEEDS))}")
    out = _calibration_dir(out_dir) / f"gamma_{posture}_flow{speed:.1f}.yaml"
    sets = [f"{k}={v}" for k, v in flow_overrides(posture, speed).items()]
    _seed_sets((posture, speed))
    about = {"posture": posture,
             "purpose": f"under-flow calibration for force_estimation.yaml ({posture}): poses "
                        "turn the sensor about the flow axis y_B, the evaluated posture held out",
             "made_by": f"{prog} {posture} {speed}",
             "held_out": held_out(FAMILIES[posture], posture)}
    return calibrate(out, poses=FAMILIES[posture], hold=4.0, settle=2.0, flow_speed=speed,
                     sets=sets, about=about)


def main(argv: list[str] | None = None, prog: str = "flow_calibrations.py") -> int:
    """``PROG`` makes the still-water and all four flow calibrations; ``PROG still`` or
    ``PROG POSTURE SPEED`` one of them."""
    argv = sys.argv[1:] if argv is None else argv
    usage = (f"usage: {prog} [still | POSTURE SPEED] (POSTURE: {' or '.join(FAMILIES)}; "
             "SPEED in m/s)")
    try:
        if not argv:
            jobs = [("still", 0.0)] + [(p, v) for p in FAMILIES for v in FLOW_SPEEDS]
        elif argv == ["still"]:
            jobs = [("still", 0.0)]
        elif len(argv) == 2:
            try:
                jobs = [(argv[0], float(argv[1]))]
            except ValueError:
                raise CosimError(f"{prog}: SPEED must be a number (m/s), got {argv[1]!r}; "
                                 f"{usage}") from None
        else:
            raise CosimError(usage)
        for posture, speed in jobs:
            run = (make_still_water_calibration(prog=prog) if posture == "still"
                   else make_flow_calibration(posture, speed, prog=prog))
            print(f"{run.parameter_file.name}: gamma {np.round(run.gamma, 4).tolist()}, "
                  f"residual {run.residual_force_N:.3g} N / {run.residual_torque_Nm:.3g} N.m, "
                  f"condition {run.condition:.3g}")
    except CosimError as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    return 0


# ----------------------------------------------------------------- the committed files


def calibration_files(paper_dir: Path) -> list[Path]:
    """The parameter files (those with a ``gamma:`` line) under PAPER_DIR/calibration/."""
    out = []
    for p in sorted((paper_dir / "calibration").glob("*.yaml")):
        try:
            if any(line.startswith("gamma:") for line in p.read_text().splitlines()):
                out.append(p)
        except OSError:
            pass
    return out


def how_made(meta: dict) -> list[str]:
    """A calibration's sidecar in words: the procedure's settings, then its purpose."""
    notes = []
    if "hold_s" in meta and "settle_s" in meta:
        hold, settle = meta["hold_s"], meta["settle_s"]
        notes.append(f"cosim calibrate: {meta.get('n_poses')} poses, hold {hold} s (mean over "
                     f"the last {hold - settle} s), current {meta.get('flow_speed_m_s')} m/s; "
                     f"scenario {meta.get('scenario_file')}")
    if meta.get("purpose"):
        notes.append(meta["purpose"] + (f"; made by {meta['made_by']}"
                                        if meta.get("made_by") else ""))
    return notes


def read_calibration(path: Path) -> dict:
    """gamma and the sidecar's fit numbers and settings of a parameter file."""
    from controllers.calibration import read_metadata, read_parameter_file

    try:
        meta, gamma = read_metadata(path), list(read_parameter_file(path))
    except ValueError as e:  # a hand-edited file: one line saying which and what
        raise CosimError(f"calibration file: {e}") from None
    return {"file": path, "gamma": gamma,
            "residual_force_N": meta.get("residual_rms_force_N"),
            "residual_torque_Nm": meta.get("residual_rms_torque_Nm"),
            "poses": meta.get("n_poses"), "condition": meta.get("condition"),
            "notes": how_made(meta), "metadata": meta}
