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

Use them with ``Master(resolved, stop_when=...)`` (a condition or its text). The master makes
a :class:`StopObserver` of it, an observer of the run like the recording: the master runs its
stepping loop at most :attr:`StopObserver.max_steps` (:data:`CHECK_STEPS`) base steps at a time
and tells the observer after each stretch; the observer checks the rows written since it last
looked and ends the run (:class:`RunEnded`) at the first that holds. The FMUs may have stepped
a little past that row, but nothing after it is kept, so the result does not depend on how
often it checks.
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


class RunEnded(Exception):
    """The run ends early at base step ``k`` (its row is the last one), without an error: a
    stop condition held, or a component asked to end the simulation."""

    def __init__(self, k: int, reason: str):
        self.k, self.reason = k, reason
        super().__init__(reason)


def check_signals(cond: StopCondition, models: dict) -> None:
    """A CosimError unless every signal ``cond`` reads is a scalar Real, Integer or Boolean
    variable of a component in ``models`` (name -> ModelInfo)."""
    for sig in cond.signals:
        comp, _, var = sig.partition(".")
        if comp not in models or var not in models[comp].variables:
            raise CosimError(f"stop condition {cond.text!r}: no variable {sig!r} "
                             "(expected component.variable of a scalar Real, Integer or "
                             "Boolean variable)")
        if models[comp].variables[var].type in ("String", "Binary"):
            raise CosimError(f"stop condition {cond.text!r}: {sig} is a "
                             f"{models[comp].variables[var].type}")


def recorded_with(record: list[tuple[str, str]], cond: StopCondition
                  ) -> list[tuple[str, str]]:
    """A run's recording list with what ``cond`` reads added (the observer reads the rows)."""
    out = list(record)
    for sig in cond.signals:
        key = tuple(sig.split(".", 1))
        if key not in out:
            out.append(key)
    return out


class StopObserver:
    """An observer of a run: told how far the stepping loop got, it checks the condition on the
    rows of ``recording`` written since the last time and ends the run at the first that holds
    (``recording`` is cut after that row)."""

    max_steps = CHECK_STEPS  # most base steps the master steps between two calls

    def __init__(self, condition: StopCondition, recording: Recording, base: float):
        self.condition, self.recording, self.base = condition, recording, base
        self.next_row = 0

    def first_new_row(self) -> int | None:
        """The first row written since the last check where the condition holds, else None."""
        rec = self.recording
        r0, r1 = self.next_row, rec.rows
        if r1 <= r0:
            return None
        self.next_row = r1
        values = np.column_stack([rec[s][r0:r1] for s in self.condition.signals])
        hit = self.condition.first(rec.time[r0:r1], values)
        return None if hit is None else r0 + hit

    def after_steps(self, k_done: int) -> None:
        """Base steps < k_done are done: raise RunEnded at the first new row that holds."""
        row = self.first_new_row()
        if row is None:
            return
        rec = self.recording
        rec.rows = row + 1  # nothing after the row that ended the run is kept
        t = float(rec.data[row, 0])
        raise RunEnded(int(round(t / self.base)),
                       f"stop condition {self.condition.text} at t = {t:.6g} s")
