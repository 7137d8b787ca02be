"""Stop conditions: end a run before its stop time when the recording shows it should (a tuning
run that diverges, a contact force above a limit).

A condition reads recorded signals (``component.variable``; the master records them for it)
and is checked at every record instant: the run ends at the first recorded row where it
holds, that row is the last one, and ``RunStats.ended_by`` says ``"stop condition TEXT at t =
T s"``. Two kinds:

* :class:`Threshold`, also written as text: ``"plant.contact_normal_force > 50"``,
  ``"abs(plant.pos) >= 1e3"`` (operators ``>``, ``>=``, ``<``, ``<=``);
* :class:`Predicate`: any Python test of the row, e.g. for a tuner's early stopping::

      Predicate(("plant.pos",), lambda t, x: not math.isfinite(x) or abs(x) > 1.0,
                "plant.pos diverged")

Use them with ``Master(resolved, stop_when=...)`` (a condition or its text). The master
checks the rows written since the last check between runs of its stepping loop, at least every
:data:`CHECK_STEPS` base steps; the FMUs may have stepped a little past the row that ended the
run, but nothing after that row is kept, so the result does not depend on how often it checks.
"""

from __future__ import annotations

import operator
import re
from dataclasses import dataclass
from typing import Callable, Protocol

import numpy as np

from .errors import CosimError
from .recording import Recording

CHECK_STEPS = 256  # most base steps between two checks (what a run may step past its end)

_OPS = {">": operator.gt, ">=": operator.ge, "<": operator.lt, "<=": operator.le}
_TEXT = re.compile(r"^\s*(abs\(\s*)?([A-Za-z_]\w*\.[^\s()<>=]+?)(\s*\))?\s*(>=|<=|>|<)\s*(\S+)\s*$")


class StopCondition(Protocol):
    signals: tuple[str, ...]  # the recorded "component.variable" columns it reads
    text: str  # how it is reported

    def first(self, time: np.ndarray, values: np.ndarray) -> int | None:
        """The first row (of ``values``: rows x len(signals)) at which the run must end."""


@dataclass(frozen=True)
class Threshold:
    """``signal OP value``, or ``abs(signal) OP value``."""

    signal: str
    op: str
    value: float
    absolute: bool = False

    @property
    def signals(self) -> tuple[str, ...]:
        return (self.signal,)

    @property
    def text(self) -> str:
        s = f"abs({self.signal})" if self.absolute else self.signal
        return f"{s} {self.op} {self.value:g}"

    def first(self, time: np.ndarray, values: np.ndarray) -> int | None:
        x = values[:, 0]
        hit = np.flatnonzero(_OPS[self.op](np.abs(x) if self.absolute else x, self.value))
        return int(hit[0]) if hit.size else None


@dataclass(frozen=True)
class Predicate:
    """``test(t, *values)`` of each row (values in the order of ``signals``) -> bool."""

    signals: tuple[str, ...]
    test: Callable[..., bool]
    text: str

    def first(self, time: np.ndarray, values: np.ndarray) -> int | None:
        for i, (t, row) in enumerate(zip(time, values)):
            if self.test(float(t), *(float(v) for v in row)):
                return i
        return None


def parse_stop_condition(text: str) -> Threshold:
    """``"plant.f > 50"`` -> Threshold; a CosimError in one line otherwise."""
    m = _TEXT.match(text)
    if m is None or bool(m.group(1)) != bool(m.group(3)):
        raise CosimError(f"stop condition {text!r}: expected 'component.variable OP number' "
                         "or 'abs(component.variable) OP number' with OP one of > >= < <=")
    try:
        value = float(m.group(5))
    except ValueError:
        raise CosimError(f"stop condition {text!r}: {m.group(5)!r} is not a number") from None
    return Threshold(m.group(2), m.group(4), value, absolute=bool(m.group(1)))


def as_condition(stop_when: StopCondition | str | None) -> StopCondition | None:
    return parse_stop_condition(stop_when) if isinstance(stop_when, str) else stop_when


class StopMonitor:
    """Checks a condition on the rows of ``recording`` written since the last check."""

    def __init__(self, condition: StopCondition, recording: Recording):
        self.condition, self.recording = condition, recording
        self.next_row = 0

    def check(self) -> int | None:
        """The first new row where the condition holds, else None."""
        rec = self.recording
        r0, r1 = self.next_row, rec.rows
        if r1 <= r0:
            return None
        self.next_row = r1
        values = np.column_stack([rec[s][r0:r1] for s in self.condition.signals])
        hit = self.condition.first(rec.time[r0:r1], values)
        return None if hit is None else r0 + hit
