"""The ``cosim`` command (``cosim COMMAND --help`` for the options of each)::

    cosim build [NAME ...]             build the project's FMUs into build/fmus (cached)
    cosim run SCENARIO                 run a scenario: all its variants, or one
    cosim validate SCENARIO            check a scenario against its FMUs without running it
    cosim info FMU                     variables, causality, units and dependencies of an FMU
    cosim sweep SCENARIO --grid ...    run a grid of parameter values on worker processes
    cosim calibrate                    identify the F/T tool parameters gamma in co-simulation
    cosim report paper                 run the paper's experiments and write the report
    cosim hil run SCENARIO             run a HIL scenario against the emulator or a DCP slave

Errors are one line each on stderr with a non-zero exit code and no traceback
(``COSIM_DEBUG=1`` shows tracebacks for developers).
"""

from __future__ import annotations

import argparse
import logging
import os
import sys
from pathlib import Path

from .errors import CosimError, ScenarioError


def _cmd_build(args) -> int:
    from . import registry

    names = args.names or registry.available()
    if names == ["hil"] and args.dcpx:  # a HIL FMU for any DCP slave
        from hardware import dcpx
        from hardware.hil.build import build_for
        from hardware.hil.interface import HilInterfaceError

        try:
            path, rebuilt = build_for(Path(args.dcpx), args.name, force=args.force)
        except (dcpx.DcpxError, HilInterfaceError) as e:
            raise CosimError(str(e)) from None
        print(f"{'built ' if rebuilt else 'cached'} {path}")
        return 0
    if args.dcpx or args.name:
        raise CosimError("--dcpx and --name build a HIL FMU: cosim build hil --dcpx FILE "
                         "[--name NAME] (the plant's is cosim build hil_plant)")
    if names == ["hil"]:
        names = ["hil_plant"]
    for n in names:
        if n not in registry.PROJECT_FMUS:
            from .scenario import suggest

            raise CosimError(f"unknown FMU {n!r}{suggest(n, registry.PROJECT_FMUS)}; project "
                             f"FMUs: {', '.join(registry.names())}")
    for n in names:
        path, rebuilt = registry.build(n, force=args.force)
        print(f"{'built ' if rebuilt else 'cached'} {path}")
    return 0


def _fmt(x) -> str:
    if x is None:
        return "null"
    if isinstance(x, list):
        return "[" + ", ".join(_fmt(v) for v in x) + "]"
    if isinstance(x, float):
        return f"{x:.6g}"
    return str(x)


def _print_summary(outcomes) -> None:
    rows = []
    for o in outcomes:
        label = o.variant or "-"
        rt = o.stats.as_dict()["real_time_factor"]
        rows.append((label, o.metrics, rt, o.stats.error))
    names = sorted({k for _, m, _, _ in rows for k in m})
    header = ["variant", *names, "x real time"]
    table = [header] + [[label, *[_fmt(m.get(k)) for k in names], _fmt(rt)]
                        for label, m, rt, _ in rows]
    widths = [max(len(r[i]) for r in table) for i in range(len(header))]
    for j, r in enumerate(table):
        print("  ".join(c.ljust(w) for c, w in zip(r, widths)))
        if j == 0:
            print("  ".join("-" * w for w in widths))


def _cmd_run(args) -> int:
    from .runner import run_file

    outcomes = run_file(args.scenario, variant=args.variant, sets=args.set,
                        out_dir=Path(args.out) if args.out else None,
                        progress=not args.no_progress)
    _print_summary(outcomes)
    out = outcomes[0].out_dir if len(outcomes) == 1 and not outcomes[0].variant \
        else outcomes[0].out_dir.parent
    print(f"results: {out}")
    failed = [o for o in outcomes if o.stats.error]
    for o in failed:
        print(f"error: {o.stats.error} (results up to t = {o.stats.sim_time_s:g} s written to "
              f"{o.out_dir})", file=sys.stderr)
    return 1 if failed else 0


def _cmd_validate(args) -> int:
    from .master import feedthrough_order
    from .scenario import load_scenario, resolve

    scenario = load_scenario(args.scenario, sets=args.set)
    variants = [args.variant] if args.variant else (list(scenario.variants) or [None])
    for v in variants:
        sc = load_scenario(args.scenario, variant=v, sets=args.set)
        resolved = resolve(sc)
        order = feedthrough_order(resolved) if sc.algorithm == "gauss-seidel" else list(resolved.models)
        label = f" variant {v}" if v else ""
        print(f"{args.scenario}{label}: OK ({len(resolved.models)} components, "
              f"{len(resolved.connections)} scalar connections, order {' -> '.join(order)})")
    return 0


def _cmd_info(args) -> int:
    from cosim import registry

    from .fmu_instance import ModelInfo

    target = args.fmu
    path = Path(target)
    if not path.exists() and target in registry.PROJECT_FMUS:
        path, _ = registry.build(target)
    info = ModelInfo(path)
    md = info.md
    print(f"{md.modelName}  (FMI {md.fmiVersion} Co-Simulation, {path})")
    if md.description:
        print(f"  {md.description}")
    can = "yes" if info.can_get_set_state else "no"
    print(f"  GUID {md.guid}; get/set FMU state: {can}")
    rows = [("name", "causality", "type", "unit", "start", "depends on", "description")]
    for n, v in info.variables.items():
        deps = ""
        if v.causality == "output":
            d = info.dependencies.get(n, [])
            deps = ", ".join(d) if d else "-"
        rows.append((n, v.causality, v.type, v.unit or "", "" if v.start is None else str(v.start),
                     deps, v.description))
    widths = [min(40, max(len(r[i]) for r in rows)) for i in range(len(rows[0]) - 1)]
    for r in rows:
        print("  " + "  ".join(c.ljust(w) for c, w in zip(r[:-1], widths)) + "  " + r[-1])
    return 0


def _cmd_sweep(args) -> int:
    from .runner import default_out_dir
    from .scenario import load_scenario
    from .sweep import parse_grid, sweep

    grid = parse_grid(args.grid)
    if not grid:
        raise CosimError("sweep: give at least one --grid component.variable=v1,v2,...")
    name = load_scenario(args.scenario, variant=args.variant).name
    out = Path(args.out) if args.out else default_out_dir(f"{name}-sweep")
    results = sweep(args.scenario, grid, out, variant=args.variant, sets=args.set,
                    workers=args.workers, progress=not args.no_progress)
    keys = [k for k, _ in grid]
    names = sorted({m for r in results for m in r["metrics"]})
    table = [[*keys, *names, "error"]]
    for r in results:
        table.append([*[_fmt(r["point"][k]) for k in keys],
                      *[_fmt(r["metrics"].get(m)) for m in names], r["error"] or ""])
    widths = [max(len(row[i]) for row in table) for i in range(len(table[0]))]
    for j, row in enumerate(table):
        print("  ".join(c.ljust(w) for c, w in zip(row, widths)))
        if j == 0:
            print("  ".join("-" * w for w in widths))
    print(f"results: {out} (sweep.csv)")
    return 1 if any(r["error"] for r in results) else 0


def _cmd_calibrate(args) -> int:
    from .apps.paper.calibration import calibrate

    poses = None
    if args.poses:
        from .scenario import yamlpos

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


def _cmd_report(args) -> int:
    from .apps.paper.report import report_paper

    rep = report_paper(Path(args.out), workers=args.workers, progress=not args.no_progress)
    for c in rep.checks + ([rep.speed] if rep.speed else []):
        print(f"{c.verdict:8s} {c.requirement}: {c.detail}")
    for e in rep.errors:
        print(f"error: {e}", file=sys.stderr)
    print(f"report: {rep.paper_md} ({rep.wall_time_s:.1f} s)")
    return rep.exit_code


def _cmd_hil_run(args) -> int:
    from .apps.hil.bench import (DEFAULT_MASTER_RT_PRIORITY, DEFAULT_RT_PRIORITY, BenchOptions,
                                 run_bench)

    if args.faults and (args.faults_up or args.faults_down):
        raise CosimError("--faults is both ways; with --faults-up/--faults-down give each way")
    opts = BenchOptions(
        Path(args.scenario), variant=args.variant, sets=args.set,
        out=Path(args.out) if args.out else None,
        faults_up=args.faults or args.faults_up, faults_down=args.faults or args.faults_down,
        seed=args.seed, endpoint=args.endpoint, serve=args.serve, port=args.port,
        mode=args.mode, hold=args.hold,
        rt_priority=DEFAULT_RT_PRIORITY if args.rt_priority is None else args.rt_priority,
        master_rt_priority=DEFAULT_MASTER_RT_PRIORITY if args.master_rt_priority is None
        else args.master_rt_priority, spin_us=args.spin_us,
        mlock=not args.no_mlock, cpu=args.cpu, progress=not args.no_progress)
    outcomes = run_bench(opts)
    rows = [("variant", "RTT p99", "jitter p99", "lateness p99", "misses", "lost up/down",
             "metrics")]
    us = (lambda s: "-" if not s else f"{s['p99'] * 1e6:.0f} us")
    for o in outcomes:
        r = o.report
        lost = "/".join(str(r["losses"].get(d, {}).get("lost", "-")) for d in ("up", "down"))
        mets = o.run.metrics if o.run is not None else {}
        rows.append((o.variant or "-", us(r["rtt_s"]), us(r["jitter_s"]), us(r["lateness_s"]),
                     str(r["deadline_misses"]["steps"]), lost,
                     ", ".join(f"{k} {_fmt(v)}" for k, v in sorted(mets.items()))))
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    for j, r in enumerate(rows):
        print("  ".join(c.ljust(w) for c, w in zip(r, widths)))
        if j == 0:
            print("  ".join("-" * w for w in widths))
    out = outcomes[0].out_dir if len(outcomes) == 1 and not outcomes[0].variant \
        else outcomes[0].out_dir.parent
    print(f"results: {out} (hil.json, hil.png)")
    failed = [o for o in outcomes if o.error]
    for o in failed:
        print(f"error: {o.error} (results so far in {o.out_dir})", file=sys.stderr)
    return 1 if failed else 0


def make_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="cosim", description="FMI 2.0 co-simulation of an "
                                "underwater manipulator under robust admittance control")
    p.add_argument("-v", "--verbose", action="store_true", help="log FMU messages (INFO)")
    sub = p.add_subparsers(dest="command", required=True)

    b = sub.add_parser("build", help="build the project's FMUs into build/fmus (cached)")
    b.add_argument("names", nargs="*", help="FMUs to build (default: all)")
    b.add_argument("--force", action="store_true", help="rebuild even if unchanged")
    b.add_argument("--dcpx", help="with the name hil: build a HIL FMU for the DCP slave this "
                   ".dcpx describes")
    b.add_argument("--name", help="with --dcpx: the HIL FMU's name (default hil_<slave name>)")
    b.set_defaults(func=_cmd_build)

    r = sub.add_parser("run", help="run a scenario (all variants, or one)")
    r.add_argument("scenario", help="scenario YAML file")
    r.add_argument("--variant", help="run only this variant")
    r.add_argument("--set", action="append", default=[], metavar="COMP.VAR=VALUE",
                   help="override a parameter or input value (repeatable)")
    r.add_argument("--out", help="output folder (default: results/<name>-<time>)")
    r.add_argument("--no-progress", action="store_true", help="no progress bar")
    r.set_defaults(func=_cmd_run)

    v = sub.add_parser("validate", help="check a scenario against its FMUs without running it")
    v.add_argument("scenario", help="scenario YAML file")
    v.add_argument("--variant", help="check only this variant (default: every variant)")
    v.add_argument("--set", action="append", default=[], metavar="COMP.VAR=VALUE",
                   help="override a parameter or input value (repeatable)")
    v.set_defaults(func=_cmd_validate)

    w = sub.add_parser("sweep", help="run a grid of parameter values on worker processes")
    w.add_argument("scenario", help="scenario YAML file")
    w.add_argument("--grid", action="append", default=[], metavar="COMP.VAR=V1,V2,...",
                   help="values of one parameter (repeatable: the grid is their product)")
    w.add_argument("--variant", help="sweep this variant of the scenario")
    w.add_argument("--set", action="append", default=[], metavar="COMP.VAR=VALUE",
                   help="override a value in every point (repeatable)")
    w.add_argument("--workers", type=int, default=None, help="processes (default: all cores)")
    w.add_argument("--out", help="output folder (default: results/<name>-sweep-<time>)")
    w.add_argument("--no-progress", action="store_true", help="no progress bar")
    w.set_defaults(func=_cmd_sweep)

    c = sub.add_parser("calibrate", help="identify the F/T tool parameters gamma (eqs. 7-12) "
                       "by holding the arm at static poses in co-simulation")
    c.add_argument("--out", default="build/calibration/gamma.yaml",
                   help="parameter file to write (default: %(default)s)")
    c.add_argument("--flow", type=float, default=0.0, help="current speed, m/s (default 0)")
    c.add_argument("--hold", type=float, default=3.0, help="seconds at each pose")
    c.add_argument("--settle", type=float, default=2.0,
                   help="seconds to wait at each pose before averaging")
    c.add_argument("--set", action="append", default=[], metavar="COMP.VAR=VALUE",
                   help="override in the calibration co-simulation (components plant, flow, hold)")
    c.add_argument("--poses", help="YAML file: list of joint vectors (6 angles, rad); "
                   "default: controllers.calibration.DEFAULT_POSES")
    c.set_defaults(func=_cmd_calibrate)

    rp = sub.add_parser("report", help="run the paper's experiments and write a report with "
                        "tables, shape checks and figures")
    rp.add_argument("which", choices=["paper"], help="which report (only: paper)")
    rp.add_argument("--out", default="reports/paper", help="output folder (default: %(default)s)")
    rp.add_argument("--workers", type=int, default=2, help="processes (default: %(default)s)")
    rp.add_argument("--no-progress", action="store_true", help="no progress bar")
    rp.set_defaults(func=_cmd_report)

    i = sub.add_parser("info", help="variables, causality, units and dependencies of an FMU")
    i.add_argument("fmu", help="path to a .fmu file or a project FMU name")
    i.set_defaults(func=_cmd_info)

    # hil: the bench (cosim/apps/hil) and the hardware-in-the-loop tools of hardware/
    hil = sub.add_parser("hil", help="hardware in the loop: bench run, DCP slave emulator, "
                         "fault relay")
    hil_sub = hil.add_subparsers(dest="hil_command", required=True)
    hr = hil_sub.add_parser("run", help="run a scenario with a HIL FMU against the emulator or "
                            "a real DCP slave, with a timing report (hil.json, hil.png)")
    hr.add_argument("scenario", help="scenario YAML file with one HIL component (e.g. "
                    "scenarios/hil/point_inspection.yaml)")
    hr.add_argument("--variant", help="run only this variant")
    hr.add_argument("--set", action="append", default=[], metavar="COMP.VAR=VALUE",
                    help="override a parameter or input value (repeatable)")
    hr.add_argument("--out", help="output folder (default: results/<name>-<time>)")
    hr.add_argument("--faults", help="faults of the relay both ways, e.g. loss=0.1,spike=5ms@0.01"
                    " (python3 -m hardware.netem --help lists them)")
    hr.add_argument("--faults-up", help="faults master -> slave only (instead of --faults)")
    hr.add_argument("--faults-down", help="faults slave -> master only (instead of --faults)")
    hr.add_argument("--seed", type=int, default=0, help="the relay's random seed")
    hr.add_argument("--endpoint", metavar="HOST:PORT", help="a real DCP slave (no emulator)")
    hr.add_argument("--serve", metavar="FMU", help="the FMU the emulator serves (default: the "
                    "one the HIL FMU's slave is named after, plant for hil_plant)")
    hr.add_argument("--port", type=int, default=0, help="the emulator's UDP port (0: a free one)")
    hr.add_argument("--mode", choices=["SRT", "NRT"], help="DCP operating mode (default: the "
                    "scenario's dcp_mode, SRT)")
    hr.add_argument("--hold", action="append", default=[], metavar="NAME=VALUE",
                    help="emulator safe-hold input (default: brake=1 if the FMU has brake)")
    hr.add_argument("--rt-priority", type=int, default=None, metavar="N",
                    help="the emulator's SCHED_FIFO priority when permitted (0: normal)")
    hr.add_argument("--master-rt-priority", type=int, default=None, metavar="N",
                    help="SCHED_FIFO priority of this process during an SRT run, when permitted "
                    "(0: normal)")
    hr.add_argument("--spin-us", type=int, default=80, help="the emulator's busy wait before "
                    "each tick, us")
    hr.add_argument("--cpu", type=int, help="pin the emulator to this CPU")
    hr.add_argument("--no-mlock", action="store_true", help="the emulator does not lock its memory")
    hr.add_argument("--no-progress", action="store_true", help="no progress bar")
    hr.set_defaults(func=_cmd_hil_run)
    for name, module, text in (
            ("serve", "hardware.serve", "serve an FMI 2.0 CS FMU as a DCP 1.0 slave over UDP"),
            ("netem", "hardware.netem", "UDP fault relay between a DCP master and its slave")):
        # no option prefix here: every word, options included, goes to the module's parser
        h = hil_sub.add_parser(name, help=text, add_help=False, prefix_chars="\0")
        h.add_argument("args", nargs="*")
        h.set_defaults(func=lambda a, m=module: __import__(m, fromlist=["main"]).main(a.args))
    return p


def main(argv: list[str] | None = None) -> int:
    args = make_parser().parse_args(argv)
    logging.basicConfig(level=logging.INFO if args.verbose else logging.WARNING,
                        format="%(levelname)s %(name)s: %(message)s")
    try:
        return args.func(args)
    except ScenarioError as e:
        for line in e.problems:
            print(f"error: {line}", file=sys.stderr)
        return 2
    except CosimError as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # output piped into e.g. head, which has closed it
        sys.stderr.close()
        return 0
    except Exception as e:  # a bug of ours: still one line, unless debugging
        if os.environ.get("COSIM_DEBUG"):
            raise
        print(f"error: internal error: {type(e).__name__}: {e} (set COSIM_DEBUG=1 for the "
              "traceback)", file=sys.stderr)
        return 3


if __name__ == "__main__":
    sys.exit(main())
