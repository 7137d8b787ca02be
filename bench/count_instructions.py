"""Instructions per 1 ms step of the point inspection's parts, counted by valgrind's callgrind.

Wall times on this shared 2-core machine move by 10-50 % from one minute to the next; the number
of instructions a step executes does not, so a change of a few per cent in one block shows here
when it cannot show on the clock. (Instructions are not time: a block whose code does not fit the
instruction cache runs slower than its count says.)

Runs ``cosim run SCENARIO --variant V`` under callgrind in a subprocess, for each ``--root``
(a checkout of this project: its code, its built FMUs), and prints the inclusive instruction
count per communication step of each controller block's CasADi function and of the plant's
stepping and outputs. About a minute per root.

    python bench/count_instructions.py [--root . /tmp/before] [--variant proposed_flow0.5]
                                       [--set plant.preset=realistic]
"""

from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

#: what is counted: label -> (shared object, function) whose inclusive count it is; a block's
#: function is BLOCK_block, or BLOCK_block_K for item K of a specialised enumeration
PARTS = {
    "plant": ("plant.so", "fmi2DoStep"),
    "  of which outputs": ("plant.so", "compute_outputs"),
    "flow": ("flow.so", "fmi2DoStep"),
    "gauge": ("gauge.so", "fmi2DoStep"),
    "position_controller": ("position_controller.so", r"position_controller_block(_\d+)?"),
    "admittance": ("admittance.so", r"admittance_block(_\d+)?"),
    "ik": ("ik.so", r"ik_block(_\d+)?"),
    "task": ("task.so", r"task_block(_\d+)?"),
    "ft_estimator": ("ft_estimator.so", r"ft_estimator_block(_\d+)?"),
}


def count(root: Path, scenario: str, variant: str, sets: list[str]) -> dict[str, float]:
    python = os.path.realpath(sys.executable)  # valgrind must see the interpreter, not a shim
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "callgrind.out"
        cmd = ["valgrind", "--tool=callgrind", f"--callgrind-out-file={out}", python, "-m",
               "cosim.cli", "run", scenario, "--variant", variant, "--out", str(Path(tmp) / "r"),
               "--no-progress"]
        for s in sets:
            cmd += ["--set", s]
        env = {**os.environ, "PYTHONPATH": str(root)}
        subprocess.run(cmd, check=True, capture_output=True, cwd=root, env=env)
        steps = _steps(Path(tmp) / "r")
        found = inclusive_counts(out, list(PARTS.values()))
    return {label: found.get(part, 0) / steps for label, part in PARTS.items()}


def inclusive_counts(path: Path, wanted: list) -> dict:
    """Inclusive instruction counts of (shared object name, function name pattern), read from the raw
    callgrind file (callgrind_annotate merges functions of the same name in different objects,
    and every FMU exports fmi2DoStep): a function's own cost lines plus the cost of its calls."""
    names: dict[str, dict[str, str]] = {"ob": {}, "fn": {}}

    def name(kind: str, text: str) -> str:  # "(id) name" defines an id, "(id)" reuses it
        m = re.match(r"\((\d+)\)\s*(.*)", text)
        if not m:
            return text
        if m.group(2):
            names[kind][m.group(1)] = m.group(2)
        return names[kind].get(m.group(1), "")

    totals: dict = {}
    ob = fn = ""
    part = None  # the wanted pair that (ob, fn) matches
    with open(path) as f:
        for line in f:
            if line.startswith(("ob=", "fn=")):
                if line.startswith("ob="):
                    ob = Path(name("ob", line[3:].strip())).name
                else:
                    fn = name("fn", line[3:].strip())
                part = next((w for w in wanted if w[0] == ob and re.fullmatch(w[1], fn)), None)
            elif line.startswith(("cob=", "cfn=")):
                name("ob" if line[1] == "o" else "fn", line[4:].strip())
            elif line[:1].isdigit() or line[:1] in "+-*":
                parts = line.split()
                if len(parts) >= 2 and part is not None:
                    totals[part] = totals.get(part, 0) + int(parts[1])
    return totals


def _steps(out_dir: Path) -> int:
    import json

    run = next(out_dir.rglob("run.json"))
    return int(json.loads(run.read_text())["steps"])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--root", nargs="+", type=Path, default=[ROOT],
                    help="checkouts to count (their code and their build/)")
    ap.add_argument("--scenario", default="scenarios/paper/point_inspection.yaml",
                    help="scenario file, relative to each root")
    ap.add_argument("--variant", default="proposed_flow0.5")
    ap.add_argument("--set", dest="sets", action="append", default=[])
    args = ap.parse_args()
    results = {str(r): count(r.resolve(), args.scenario, args.variant, args.sets)
               for r in args.root}
    print(f"{args.scenario} --variant {args.variant} {' '.join(args.sets)}: "
          "instructions per 1 ms step (callgrind, inclusive)")
    print(f"  {'part':24s}" + "".join(f"{Path(r).name or r:>14s}" for r in results))
    for label in PARTS:
        print(f"  {label:24s}" + "".join(f"{res[label]:14,.0f}" for res in results.values()))
    total = [sum(v for k, v in res.items() if not k.startswith(" ")) for res in results.values()]
    print(f"  {'sum of these parts':24s}" + "".join(f"{t:14,.0f}" for t in total))
    print("  (not counted: the blocks' FMI wrappers and the master's loop, a few thousand more)")


if __name__ == "__main__":
    main()
