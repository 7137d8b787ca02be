"""``cosim calibrate``: the F/T tool parameters gamma in co-simulation (the paper's application)."""

from __future__ import annotations

from pathlib import Path

from ..errors import CosimError
from .common import add_set


def run(args) -> int:
    from ..apps.paper.calibration import calibrate
    from ..outputs import check_out_file

    check_out_file(args.out)
    poses = None
    if args.poses:
        from ..scenario import yamlpos

        try:
            poses = [list(map(float, p)) for p in yamlpos.load(args.poses)]
        except (yamlpos.YamlError, OSError, TypeError, ValueError) as e:
            raise CosimError(f"--poses {args.poses}: expected a YAML list of 6-angle lists "
                             f"(rad): {e}") from None
    run = calibrate(Path(args.out), poses=poses, hold=args.hold, settle=args.settle,
                    flow_speed=args.flow, sets=args.set)
    print(f"gamma = [{', '.join(f'{g:.6g}' for g in run.gamma)}]")
    print(f"fit residual RMS: {run.residual_force_N:.3g} N, {run.residual_torque_Nm:.3g} N.m; "
          f"regressor condition {run.condition:.3g}")
    print(f"written: {run.parameter_file} (co-simulation: {run.scenario_file})")
    return 0


def register(sub) -> None:
    p = sub.add_parser("calibrate", help="identify the F/T tool parameters gamma (eqs. 7-12) "
                       "by holding the arm at static poses in co-simulation")
    p.add_argument("--out", default="build/calibration/gamma.yaml",
                   help="parameter file to write (default: %(default)s)")
    p.add_argument("--flow", type=float, default=0.0, help="current speed, m/s (default 0)")
    p.add_argument("--hold", type=float, default=3.0, help="seconds at each pose")
    p.add_argument("--settle", type=float, default=2.0,
                   help="seconds to wait at each pose before averaging")
    add_set(p, "override in the calibration co-simulation (components plant, flow, hold)")
    p.add_argument("--poses", help="YAML file: list of joint vectors (6 angles, rad); "
                   "default: controllers.calibration.DEFAULT_POSES")
    p.set_defaults(func=run)
