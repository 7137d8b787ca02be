"""What the commands share: the options written alike (``--set``, ``--out``, where a study
runs), values as the tables show them, the one table printer and a run's summary."""

from __future__ import annotations

import argparse
import re

SET_HELP = "override a parameter or input value (repeatable)"


def add_set(p: argparse.ArgumentParser, help: str = SET_HELP) -> None:
    """``--set COMP.VAR=VALUE``, repeatable."""
    p.add_argument("--set", action="append", default=[], metavar="COMP.VAR=VALUE", help=help)


def add_out(p: argparse.ArgumentParser, help: str, default: str | None = None) -> None:
    """``--out``: the file or folder a command writes."""
    p.add_argument("--out", default=default, help=help)


def add_study_folder(p: argparse.ArgumentParser, default: str) -> None:
    """``--out`` (a study's folder: the same folder resumes) and ``--force`` (a folder of another
    study is moved aside), the same for sweep and tune; ``default`` says where it goes."""
    p.add_argument("--out", help=f"study folder (default: {default})")
    p.add_argument("--force", action="store_true",
                   help="an --out holding a study of another problem: move it aside "
                   "(superseded-<time>/) and start afresh")


def add_cluster_arguments(p: argparse.ArgumentParser) -> None:
    """Where a study's runs execute (cosim/studies/executor.py): the same for sweep and tune."""
    p.add_argument("--workers", type=int, default=None,
                   help="worker processes of the embedded cluster (default: all cores)")
    p.add_argument("--scheduler", metavar="tcp://HOST:8786",
                   help="run on this Dask cluster instead of an embedded one")


def fmt(x) -> str:
    """A value as a table shows it: ``null`` for none, six significant digits."""
    if x is None:
        return "null"
    if isinstance(x, list):
        return "[" + ", ".join(fmt(v) for v in x) + "]"
    if isinstance(x, float):
        return f"{x:.6g}"
    return str(x)


def print_table(rows, *, indent: str = "", rule: bool = True, null_note: bool = True,
                cap: int | None = None) -> None:
    """Columns padded to their widest cell (at most ``cap`` characters, the last column not
    padded), a rule under the header row, and what a null means when one is shown."""
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]) - 1)]
    if cap is not None:
        widths = [min(cap, w) for w in widths]
    for j, r in enumerate(rows):
        print(indent + "  ".join([c.ljust(w) for c, w in zip(r, widths)] + [r[-1]]))
        if j == 0 and rule:
            last = max(len(r[-1]) for r in rows)
            print(indent + "  ".join("-" * w for w in widths + [last]))
    if null_note and any(re.search(r"\bnull\b", c) for r in rows[1:] for c in r):
        print("null: no value (a settle time never reached, an empty metric window, or a run "
              "that did not finish)")


def print_summary(outcomes, scenario=None) -> None:
    """The metrics table; then, when the scenario says what its runs should give (expect:),
    one verdict line per run, and what each column is (the metrics' descriptions)."""
    from ..expectations import judge, line

    rows = []
    for o in outcomes:
        label = o.variant or "-"
        rt = o.stats.as_dict()["real_time_factor"]
        rows.append((label, o.metrics, rt, o.stats.error))
    names = sorted({k for _, m, _, _ in rows for k in m})
    header = ["variant", *names, "x real time"]
    table = [header] + [[label, *[fmt(m.get(k)) for k in names], fmt(rt)]
                        for label, m, rt, _ in rows]
    print_table(table)
    if scenario is None:
        return
    if scenario.expect:
        print("\nagainst the targets (the scenario's expect:):")
        width = max(len(r[0]) for r in rows)
        for o in outcomes:
            text = line(judge(scenario, o.variant, o.metrics)) or "no target given"
            if o.stats.error:
                text = f"did not finish: {o.stats.error}"
            print(f"  {(o.variant or '-'):<{width}}  {text}")
    described = [(n, scenario.metrics[n]["description"]) for n in names
                 if "description" in scenario.metrics.get(n, {})]
    if described:
        print("\ncolumns:")
        width = max(len(n) for n, _ in described)
        for n, d in described:
            print(f"  {n:<{width}}  {d}")
