"""Pass rates of a campaign (`cosim sweep --study ...`) per group and per flow, each with its
95 % Wilson confidence interval, and per pipe material: what campaign.md gives per group only.

    python bench/campaign_rates.py results/<campaign>/sweep.csv [--pass "EXPR"]

The pass rule is the campaign's (its study file), given here as a Python expression over the
metric columns of sweep.csv; a run that did not finish (stopped, failed) does not pass.
"""

from __future__ import annotations

import argparse
import csv
import sys
from collections import defaultdict
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # run from a checkout, uninstalled
from cosim.studies.rates import wilson_interval as wilson  # noqa: E402

DEFAULT_PASS = ("settle_time_sensor200Hz_s <= 4.0 and peak_force_sensor200Hz_N <= 23.9 and "
                "contact_losses <= 2 and steady_error_sensor200Hz_N <= 1.0")


def passes(row: dict, rule: str) -> bool:
    if row["status"] != "ok":
        return False
    values = {}
    for k, v in row.items():
        try:
            values[k.replace(".", "_").replace("[", "_").replace("]", "")] = float(v)
        except (TypeError, ValueError):
            values[k] = None
    try:
        return bool(eval(rule, {"__builtins__": {}}, values))  # noqa: S307 (our own rule)
    except TypeError:  # a metric missing (a settle time never reached): not a pass
        return False


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("csv")
    ap.add_argument("--pass", dest="rule", default=DEFAULT_PASS)
    args = ap.parse_args()
    rows = list(csv.DictReader(open(args.csv)))
    for by in ("group", "flow.mean_speed", "plant.pipe_material"):
        tally = defaultdict(lambda: [0, 0])
        for r in rows:
            key = (r["group"], r[by]) if by != "group" else (r["group"],)
            tally[key][0] += passes(r, args.rule)
            tally[key][1] += 1
        print(f"by {by}:")
        for key, (k, n) in sorted(tally.items()):
            lo, hi = wilson(k, n)
            print(f"  {' / '.join(key):<28} {k:>3} of {n:>3} = {100 * k / n:5.1f} % "
                  f"(95 % CI {100 * lo:.1f}-{100 * hi:.1f} %)")


if __name__ == "__main__":
    main()
