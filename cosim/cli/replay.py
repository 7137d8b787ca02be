"""``cosim replay RUN_DIR``: the arm of a recorded run, or its signals as MCAP."""

from __future__ import annotations

from pathlib import Path

from ..errors import UsageError


def run(args) -> int:
    from ..apps.replay.render import animation, load_run, still

    if args.mcap:
        from ..apps.replay.mcap_export import write_mcap

        if not (Path(args.run) / "recording.npz").is_file():
            raise UsageError(f"{args.run}: no recording.npz (expected a run's folder)")
        counts = write_mcap(Path(args.run), Path(args.mcap))
        print(f"written: {args.mcap} ({len(counts)} topics, "
              f"{sum(counts.values())} messages; open it in Foxglove)")
        return 0
    run = load_run(Path(args.run))
    at = None
    if args.at:
        try:
            at = [float(x) for x in args.at.split(",") if x.strip()]
        except ValueError:
            raise UsageError(f"--at {args.at}: expected times in s, e.g. 2.4,2.6,3.0") from None
    if args.fps <= 0 or args.speed <= 0:
        raise UsageError("--fps and --speed must be > 0")
    out = Path(args.out) if args.out else run.folder / ("replay.gif" if args.gif else "replay.png")
    if args.gif or out.suffix.lower() == ".gif":
        animation(run, out, fps=args.fps, speed=args.speed, start=args.start, stop=args.stop)
    else:
        still(run, out, at)
    print(f"written: {out}")
    return 0


def register(sub) -> None:
    p = sub.add_parser("replay", help="the arm of a recorded run drawn by MuJoCo: the moments "
                        "that matter above the contact force (PNG), or the run as a GIF")
    p.add_argument("run", help="a run's folder (with recording.npz), e.g. "
                    "results/<name>-<time>/<variant>")
    p.add_argument("--out", help="file to write (.png or .gif; default: replay.png or "
                    "replay.gif in the run's folder)")
    p.add_argument("--at", help="times of the still's frames, s, comma-separated (default: "
                    "start, just before the touch, peak force, end)")
    p.add_argument("--gif", action="store_true", help="an animated GIF of the run")
    p.add_argument("--mcap", metavar="FILE", help="instead: every recorded signal as an MCAP "
                    "file for Foxglove (one topic per component)")
    p.add_argument("--fps", type=float, default=15.0, help="GIF frames per second")
    p.add_argument("--speed", type=float, default=1.0, help="GIF: seconds of the run per second")
    p.add_argument("--start", type=float, help="GIF: from this time, s")
    p.add_argument("--stop", type=float, help="GIF: until this time, s")
    p.set_defaults(func=run)
