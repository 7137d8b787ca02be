"""Pass rates of a study's runs with their uncertainty."""

from __future__ import annotations

import math


def wilson_interval(k: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """The Wilson score interval of a proportion k / n (z = 1.96: 95 %); (nan, nan) for n = 0.
    Unlike p +- z sqrt(p (1 - p) / n) it stays within [0, 1] and is not empty at k = 0 or n."""
    if n == 0:
        return (math.nan, math.nan)
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return max(0.0, centre - half), min(1.0, centre + half)
