"""Collecting scenario problems, so that every one is reported at once, one line each.

Shared by the loader (:mod:`.parse`) and resolution (:mod:`.resolve`): a problem is
``place: what is wrong (what is expected)``; :meth:`Problems.raise_if_any` raises them together
as one :class:`~cosim.errors.ScenarioError`.
"""

from __future__ import annotations

import difflib
import math

from ..errors import ScenarioError
from .model import SourcePos, located


def suggest(name: str, choices) -> str:
    """`` (did you mean 'x'?)`` for the closest of ``choices``, or nothing."""
    close = difflib.get_close_matches(name, list(choices), n=1, cutoff=0.6)
    return f" (did you mean {close[0]!r}?)" if close else ""


class Problems:
    def __init__(self):
        self.items: list[str] = []

    def add(self, pos: SourcePos, message: str) -> None:
        self.items.append(located(pos, message))

    def extend(self, lines: list[str]) -> None:
        self.items += lines

    def raise_if_any(self) -> None:
        if self.items:
            raise ScenarioError(self.items)


def number(value, pos: SourcePos, what: str, problems: Problems, positive=False,
           allow_zero=True) -> float | None:
    """A finite float, or None after recording why not (PyYAML reads '1e-3' as a string;
    it is accepted when it reads as a number)."""
    if isinstance(value, bool) or value is None or isinstance(value, (dict, list)):
        problems.add(pos, f"{what}: expected a number, got {value!r}")
        return None
    try:
        x = float(value)
    except (TypeError, ValueError):
        problems.add(pos, f"{what}: malformed number {value!r}")
        return None
    if not math.isfinite(x):
        problems.add(pos, f"{what}: expected a finite number, got {value!r}")
        return None
    if positive and (x < 0 or (x == 0 and not allow_zero)):
        problems.add(pos, f"{what}: expected a {'positive' if not allow_zero else 'non-negative'}"
                          f" number, got {value!r}")
        return None
    return x
