"""Checks of a scenario's times against its time grid t_k = k * step, 0 <= t_k <= stop_time.

Each component communicates every whole multiple of the base step and must land on stop_time
exactly (else its last fmi2DoStep would cross the end and the FMU refuses it mid-run); events
must fall inside the run (an event at or after stop_time would never apply); metric windows,
record interval and events lie on or inside the grid. Every problem names where it was written.
"""

from __future__ import annotations

import math

from .model import Scenario
from .problems import Problems

STEP_TOL = 1e-9  # relative: a step this close to a whole multiple of the base step is one
GRID_TOL = 1e-6  # in base steps: stop and event times this close to the grid are on it


def communication_steps(scenario: Scenario, p: Problems):
    """component -> communication step (s) and its ratio to the base step (a whole number)."""
    base = scenario.step
    steps, ratios = {}, {}
    for name, spec in scenario.components.items():
        h = spec.step or base
        n = round(h / base)
        if n < 1 or abs(n * base - h) > STEP_TOL * max(h, base):
            p.add(spec.step_pos or spec.pos, f"components.{name}.step: {h!r} s is not a whole "
                                             f"multiple of the base step {base!r} s")
            n = 1
        steps[name], ratios[name] = n * base, n
    return steps, ratios


def base_steps(scenario: Scenario) -> int:
    """The number of base steps of the run."""
    return int(round(scenario.stop_time / scenario.step))


def check_stop_time(scenario: Scenario, ratios: dict[str, int], p: Problems) -> None:
    """stop_time is a whole number of base steps and of every component's step."""
    n_total = scenario.stop_time / scenario.step
    where = scenario.where("stop_time")
    if abs(n_total - round(n_total)) > GRID_TOL:
        p.add(where, f"stop_time {scenario.stop_time!r} s is not a whole number of base steps "
                     f"({scenario.step!r} s)")
        return
    n = base_steps(scenario)
    for name, ratio in ratios.items():
        if ratio > 1 and n % ratio:
            spec = scenario.components[name]
            h = ratio * scenario.step
            also = f" (components.{name}.step at {spec.step_pos})" if spec.step_pos else ""
            p.add(where, f"stop_time {scenario.stop_time!r} s is not a whole multiple of "
                         f"{name}'s step {h:.12g} s{also}: its last step would end at "
                         f"{(n // ratio + 1) * h:.12g} s, after the run")


def check_event_times(scenario: Scenario, p: Problems) -> None:
    """Every event lies in [0, stop_time): one at or after the end would never apply."""
    for ev in scenario.events:
        if ev.time < 0:
            p.add(ev.pos, f"event at t = {ev.time!r} s: before the start of the run (t = 0)")
        elif ev.time >= scenario.stop_time - GRID_TOL * scenario.step:
            p.add(ev.pos, f"event at t = {ev.time!r} s: not before stop_time "
                          f"{scenario.stop_time!r} s, so it would never apply")


def _window_problem(t0: float, t1: float, stop: float) -> str | None:
    tol = 1e-9 * max(1.0, stop)
    if t0 < -tol:
        return f"starts at {t0!r} s, before the run (t = 0)"
    if t0 >= stop - tol:
        return f"starts at {t0!r} s, at or after the end of the run (stop_time {stop!r} s)"
    if t1 > stop + tol:
        return f"ends at {t1!r} s, after the end of the run (stop_time {stop!r} s)"
    if t1 <= t0:
        return f"ends at {t1!r} s, not after its start {t0!r} s"
    return None


def _as_time(value) -> float | None:
    try:
        x = float(value)
    except (TypeError, ValueError):
        return None
    return x if math.isfinite(x) else None


def check_metric_windows(scenario: Scenario, p: Problems) -> None:
    """from/to, last and windows of every metric lie inside [0, stop_time]."""
    stop = scenario.stop_time
    for name, body in scenario.metrics.items():
        where = scenario.metrics_pos.get(name)
        spans = []
        if "from" in body or "to" in body:
            spans.append(("from/to", body.get("from", 0.0), body.get("to", stop)))
        for i, w in enumerate(body.get("windows") or []):
            if isinstance(w, list) and len(w) == 2:
                spans.append((f"windows[{i}]", w[0], w[1]))
        for label, a, b in spans:
            t0, t1 = _as_time(a), _as_time(b)
            if t0 is None or t1 is None:
                p.add(where, f"metrics.{name}.{label}: expected times in seconds, got "
                             f"[{a!r}, {b!r}]")
                continue
            problem = _window_problem(t0, t1, stop)
            if problem:
                p.add(where, f"metrics.{name}: the window {label} {problem}")
        if "last" in body:
            last = _as_time(body["last"])
            if last is None or last <= 0 or last > stop * (1 + 1e-9):
                p.add(where, f"metrics.{name}.last: {body['last']!r} s is not a time in "
                             f"(0, stop_time {stop!r} s]")


def record_every(scenario: Scenario, p: Problems) -> int:
    """The recording interval in base steps (a whole number)."""
    base = scenario.step
    interval = scenario.record_interval or base
    every = round(interval / base)
    if every < 1 or abs(every * base - interval) > STEP_TOL * interval:
        p.add(scenario.where("record.interval"), f"record.interval {interval!r} s is not a "
                                                 f"whole multiple of the base step {base!r} s")
        every = 1
    return every
