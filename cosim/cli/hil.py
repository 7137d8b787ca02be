"""``cosim hil run|serve|netem``: the HIL bench (cosim/apps/hil/), the DCP slave emulator and the
fault relay."""

from __future__ import annotations

import sys
from pathlib import Path

from ..errors import CosimError
from ..apps.hil.tools import TOOLS, run_tool
from .common import add_set, fmt, print_table


def run(args) -> int:
    from ..apps.hil.session import (DEFAULT_MASTER_RT_PRIORITY, DEFAULT_RT_PRIORITY,
                                 BenchInterrupted, BenchOptions, run_bench)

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
        mlock=not args.no_mlock, cpu=args.cpu, progress=not args.no_progress,
        key_file=Path(args.key_file) if args.key_file else None)
    signum = None
    try:
        outcomes = run_bench(opts)
    except BenchInterrupted as e:  # its results, and those before it, are written
        outcomes, signum = e.outcomes, e.signum
    rows = [("variant", "RTT p99", "jitter p99", "lateness p99", "misses", "lost up/down",
             "metrics")]
    us = (lambda s: "-" if not s else f"{s['p99'] * 1e6:.0f} us")
    for o in outcomes:
        r = o.report
        lost = "/".join(str(r["losses"].get(d, {}).get("lost", "-")) for d in ("up", "down"))
        mets = o.run.metrics if o.run is not None else {}
        rows.append((o.variant or "-", us(r["rtt_s"]), us(r["jitter_s"]), us(r["lateness_s"]),
                     str(r["deadline_misses"]["steps"]), lost,
                     ", ".join(f"{k} {fmt(v)}" for k, v in sorted(mets.items()))))
    print_table(rows)
    out = outcomes[0].out_dir if len(outcomes) == 1 and not outcomes[0].variant \
        else outcomes[0].out_dir.parent
    print(f"results: {out} (hil.json, hil.png)")
    for o in outcomes:
        if o.report.get("host_warning"):
            print(f"warning: {o.variant + ': ' if o.variant else ''}{o.report['host_warning']}",
                  file=sys.stderr)
    if signum is not None:
        o = outcomes[-1]
        print(f"interrupted at t = {o.report.get('sim_time_s') or 0:g} s; what was recorded is "
              f"written to {o.out_dir}", file=sys.stderr)
        return 128 + int(signum)
    failed = [o for o in outcomes if o.error]
    for o in failed:
        print(f"error: {o.error} (results so far in {o.out_dir})", file=sys.stderr)
    return 1 if failed else 0


def register(sub) -> None:
    # hil: the bench (cosim/apps/hil) and the hardware-in-the-loop tools of hardware/
    hil = sub.add_parser("hil", help="hardware in the loop: bench run, DCP slave emulator, "
                         "fault relay")
    hil_sub = hil.add_subparsers(dest="hil_command", required=True)
    hr = hil_sub.add_parser("run", help="run a scenario with a HIL FMU against the emulator or "
                            "a real DCP slave, with a timing report (hil.json, hil.png)")
    hr.add_argument("scenario", help="scenario YAML file with one HIL component (e.g. "
                    "scenarios/hil/point_inspection.yaml)")
    hr.add_argument("--variant", help="run only this variant")
    add_set(hr)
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
    hr.add_argument("--key-file", metavar="FILE", help="the authenticated mode (a MAC on every "
                    "PDU, hardware/README.md): the key file, given to the emulator and the HIL "
                    "FMU (dcp_key_file); a real slave needs the same key")
    hr.add_argument("--no-progress", action="store_true", help="no progress bar")
    hr.set_defaults(func=run)
    for name, (_, text) in TOOLS.items():
        # no option prefix here: every word, options included, goes to the tool's parser
        h = hil_sub.add_parser(name, help=text, add_help=False, prefix_chars="\0")
        h.add_argument("args", nargs="*")
        h.set_defaults(func=lambda a, n=name: run_tool(n, a.args))
