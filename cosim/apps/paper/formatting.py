"""How numbers print in paper.md and in the shape checks' details (the tests compare with these)."""

from __future__ import annotations

import math


def fmt(x, digits: int = 2) -> str:
    """A metric as printed in paper.md: fixed decimals, "null" for a missing value."""
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "null"
    if isinstance(x, (list, tuple)):  # a per-axis or per-window metric
        return "[" + ", ".join(fmt(v, digits) for v in x) + "]"
    if isinstance(x, bool):
        return str(x)
    if isinstance(x, int) or (isinstance(x, float) and x.is_integer() and digits == 0):
        return str(int(x))
    return f"{float(x):.{digits}f}"


#: decimals used for each metric name in paper.md (default 2)
DIGITS = {"rmse_mm": 3, "min_mm": 3, "max_mm": 3, "mean_mm": 3, "true_mm": 3, "n_valid": 0,
          "contact_losses": 0, "contact_losses_sensor200Hz": 0, "path_rmse_mm": 3}


def fmt_metric(name: str, x) -> str:
    """A metric by its name: millimetres with 3 decimals, counts without, the rest 2."""
    if name.startswith("rmse_axis_mm") or name.endswith("_mm"):
        return fmt(x, 3)
    return fmt(x, DIGITS.get(name, 2))
