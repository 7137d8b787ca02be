"""Scenario -> ResolvedScenario: check a scenario against its FMUs and expand it to scalars.

:func:`resolve` is a list of steps, each a small function that reads the scenario and the
models and adds what is wrong to one :class:`~.problems.Problems`, so that every problem is
reported at once (except when an FMU cannot be read: nothing else can be checked then).
Nothing here depends on how the scenario was written (YAML today, SSP later).
"""

from __future__ import annotations

import os
from dataclasses import replace
from pathlib import Path

import numpy as np

from ..errors import CosimError, FmuLoadError, ScenarioError
from ..fmu_instance import ModelInfo
from ..metrics import check_metric, signals_of
import cosim.scenario.exact as exact
import cosim.scenario.timegrid as timegrid
from .graph import check_algebraic_loops
from .model import ComponentSpec, Connection, ResolvedScenario, Scenario, Value, located
from .problems import Problems, number, suggest

SETTABLE = {"parameter", "input", "local", "output"}  # outputs: initial="exact"/"approx" only
#: (source type, destination type) of the connections that convert: Integer widens to Real
WIDENING = {("Integer", "Real")}

TEXT = ("String", "Binary")  # the types that are not recorded and not connected

#: (component, scalar input) -> the connection that feeds it
Sources = dict[tuple[str, str], Connection]


def resolve(scenario: Scenario, build: bool = True) -> ResolvedScenario:
    """Check the scenario against its FMUs and expand it to scalar variables."""
    p = Problems()
    models = _load_models(scenario, build, p)
    p.raise_if_any()  # the checks below need every model
    steps, ratios = timegrid.communication_steps(scenario, p)
    timegrid.check_stop_time(scenario, ratios, p)
    connections = _expand_connections(scenario.connections, models, p)
    sources = _sources_of_inputs(connections, p)
    if scenario.algorithm == "gauss-seidel":
        check_algebraic_loops(models, connections, p)
    values = _start_values(scenario, models, sources, p)
    _check_every_input_is_fed(scenario, models, sources, values, p)
    timegrid.check_event_times(scenario, p)
    events = _events(scenario, models, sources, p)
    record = _record_list(scenario, models, p)
    record_every = timegrid.record_every(scenario, p)
    _check_recording_fits(scenario, len(record), record_every, p)
    _check_metrics(scenario, models, p)
    timegrid.check_metric_windows(scenario, p)
    p.raise_if_any()
    return ResolvedScenario(scenario, models, steps, ratios, values, connections, events, record,
                            record_every)


# ----------------------------------------------------------------------------- FMUs


def resolve_fmu(spec: ComponentSpec, scenario_path: Path, build: bool) -> Path:
    """The FMU file of a component: a path, or a project FMU (built if needed).

    The only place that asks the project's FMU registry."""
    if spec.fmu.endswith(".fmu") or "/" in spec.fmu:
        f = Path(spec.fmu)
        return f if f.is_absolute() else (scenario_path.parent / f).resolve()
    from .. import registry

    if spec.fmu not in registry.PROJECT_FMUS:
        raise ScenarioError([located(
            spec.pos, f"components.{spec.name}.fmu: unknown project FMU {spec.fmu!r}"
                      f"{suggest(spec.fmu, registry.PROJECT_FMUS)}; expected one of "
                      f"{', '.join(registry.names())} or a path to a .fmu file")])
    spec.project_fmu = spec.fmu
    if build:
        try:
            path, _ = registry.build(spec.fmu)
        except Exception as e:
            raise CosimError(located(spec.pos, f"building FMU {spec.fmu!r} failed: "
                                           f"{str(e).strip().splitlines()[0]}")) from None
        return path
    return registry.fmu_path(spec.fmu)


def _load_models(scenario: Scenario, build: bool, p: Problems) -> dict[str, ModelInfo]:
    """Locate (building if needed) each component's FMU, then read its model description."""
    models: dict[str, ModelInfo] = {}
    for name, spec in scenario.components.items():
        try:
            spec.fmu_path = resolve_fmu(spec, scenario.path, build)
            models[name] = ModelInfo.of(spec.fmu_path)
        except ScenarioError as e:
            p.extend(e.problems)
        except FmuLoadError as e:
            p.add(spec.pos, f"components.{name}.fmu: {e}")
    return models


# ----------------------------------------------------------------------------- names


def _expand(model: ModelInfo, var: str) -> list[str] | None:
    """The scalar names of a scalar or vector variable; None if the model has no such name."""
    if var in model.variables:
        return [var]
    return model.vectors().get(var)


def _var_problem(model: ModelInfo, comp: str, var: str) -> str:
    names = list(model.variables) + list(model.vectors())
    return f"{comp} has no variable {var!r}{suggest(var, names)}"


# ----------------------------------------------------------------------------- connections


def _expand_connections(written: list[Connection], models: dict[str, ModelInfo],
                        p: Problems) -> list[Connection]:
    """Every connection as written -> its checked scalar connections, element by element."""
    out: list[Connection] = []
    for c in written:
        for s, d in _expand_connection(c, models, p):
            if _scalar_connection_ok(c, models[c.src], s, models[c.dst], d, p):
                out.append(Connection(c.src, s, c.dst, d, c.pos, c.conversion))
    return out


def _expand_connection(c: Connection, models: dict[str, ModelInfo],
                       p: Problems) -> list[tuple[str, str]]:
    """The (source, destination) scalar name pairs of one connection; [] after a problem."""
    ok = True
    for comp in (c.src, c.dst):
        if comp not in models:
            p.add(c.pos, f"connection {c.src}.{c.src_var} -> {c.dst}.{c.dst_var}: unknown "
                         f"component {comp!r}{suggest(comp, models)}")
            ok = False
    if not ok:
        return []
    src_names = _expand(models[c.src], c.src_var)
    dst_names = _expand(models[c.dst], c.dst_var)
    if src_names is None:
        p.add(c.pos, _var_problem(models[c.src], c.src, c.src_var))
    if dst_names is None:
        p.add(c.pos, _var_problem(models[c.dst], c.dst, c.dst_var))
    if src_names is None or dst_names is None:
        return []
    if len(src_names) != len(dst_names):
        p.add(c.pos, f"{c.src}.{c.src_var} has {len(src_names)} elements but "
                     f"{c.dst}.{c.dst_var} has {len(dst_names)}")
        return []
    return list(zip(src_names, dst_names))


def _scalar_connection_ok(c: Connection, src: ModelInfo, s: str, dst: ModelInfo, d: str,
                          p: Problems) -> bool:
    """An output to an input of the same type (Integer may also feed Real) other than String,
    in the same unit (when both declare one)."""
    si, di = src.variables[s], dst.variables[d]
    if si.causality != "output":
        p.add(c.pos, f"{c.src}.{s} is an {si.causality}, not an output; a connection "
                     "goes from an output to an input")
    elif di.causality != "input":
        p.add(c.pos, f"{c.dst}.{d} is an {di.causality}, not an input; a connection "
                     "goes from an output to an input")
    elif {"String", "Binary"} & {si.type, di.type}:
        what = "String" if "String" in (si.type, di.type) else "Binary"
        p.add(c.pos, f"{c.src}.{s} -> {c.dst}.{d}: {what} variables cannot be connected "
                     f"({_shown(si)} -> {_shown(di)}); connections carry numbers and Booleans "
                     "(Strings and Binaries are parameters)")
    elif not (si.fmi_type or di.fmi_type) and si.type != di.type and \
            (si.type, di.type) not in WIDENING:
        p.add(c.pos, f"{c.src}.{s} is {si.type} but {c.dst}.{d} is {di.type}: a connection "
                     "keeps its type, except Integer -> Real")
    elif c.conversion == "rounded" and \
            not exact.rounded(exact.value_type(si), exact.value_type(di)):
        p.add(c.pos, f"{c.src}.{s} -> {c.dst}.{d} (rounded): rounding applies from a float to "
                     f"a Float32, not {exact.value_type(si)} -> {exact.value_type(di)}")
    elif c.conversion is None and not exact.exact(exact.value_type(si), exact.value_type(di)):
        st, dt = exact.value_type(si), exact.value_type(di)
        p.add(c.pos, f"{c.src}.{s} is {st} but {c.dst}.{d} is {dt}: {st} -> {dt} does not "
                     "keep every value exactly (a connection may widen an integer, or an "
                     "integer into a float that holds it, or Float32 -> Float64"
                     + (", or name a conversion: '-> ... (rounded)')" if exact.rounded(st, dt)
                        else ")"))
    elif si.unit and di.unit and si.unit != di.unit:
        p.add(c.pos, f"unit mismatch: {c.src}.{s} is in {si.unit}, {c.dst}.{d} in {di.unit}")
    else:
        return True
    return False


def _shown(vi) -> str:
    return vi.fmi_type or vi.type


def _sources_of_inputs(connections: list[Connection], p: Problems) -> Sources:
    """Which connection feeds each connected input; an input has at most one."""
    seen: Sources = {}
    for c in connections:
        key = (c.dst, c.dst_var)
        if key in seen:
            first = seen[key]
            where = f" ({first.pos})" if first.pos is not None else ""
            p.add(c.pos, f"{c.dst}.{c.dst_var} is already connected from "
                         f"{first.src}.{first.src_var}{where}")
        seen[key] = c
    return seen


# ----------------------------------------------------------------------------- values


def _enumeration_value(value, info, pos, p: Problems, where: str) -> int | None:
    """An Enumeration takes an item name (``law: variable``) or an item's integer value."""
    items = info.items
    listed = ", ".join(f"{n} ({v})" for n, v in items.items())
    if isinstance(value, float) and value.is_integer():
        value = int(value)
    if isinstance(value, str) and value in items:
        return items[value]
    if isinstance(value, int) and not isinstance(value, bool) and value in items.values():
        return value
    if isinstance(value, str):
        p.add(pos, f"{where}: {value!r} is not an item of {info.enumeration}"
                   f"{suggest(value, items)}; expected one of {listed}")
    else:
        p.add(pos, f"{where}: {value!r} is not an item of {info.enumeration}; expected one of "
                   f"{listed}")
    return None


def _coerce(value, info, pos, p: Problems, where: str):
    """A value of the variable's FMI type, or None after recording why not."""
    t = info.type
    if info.items:
        return _enumeration_value(value, info, pos, p, where)
    if info.fmi_type:
        return _coerce_fmi3(value, info, pos, p, where)
    if t == "Real":
        return number(value, pos, where, p)
    if t == "Integer":
        if isinstance(value, bool) or not (isinstance(value, int) or (
                isinstance(value, float) and value.is_integer())):
            try:
                return int(str(value))
            except ValueError:
                p.add(pos, f"{where}: expected an integer, got {value!r}")
                return None
        return int(value)
    if t == "Boolean":
        if not isinstance(value, bool) and value not in (0, 1):
            p.add(pos, f"{where}: expected true or false, got {value!r}")
            return None
        return bool(value)
    return str(value)


def _coerce_fmi3(value, info, pos, p: Problems, where: str):
    """An FMI 3.0 variable's value: integers in the type's range (64-bit ones up to 2^53 in
    magnitude, what the loops carry exactly), a Float32 rounded to the nearest Float32, a
    Binary written as hex digits."""
    t = info.fmi_type
    if t in exact.INT_RANGE:
        lo, hi = exact.INT_RANGE[t]
        if t in ("Int64", "UInt64"):
            lo, hi = max(lo, -2**53), min(hi, 2**53)
        n = _coerce(value, replace(info, type="Integer", fmi_type=""), pos, p, where)
        if n is None:
            return None
        if not lo <= n <= hi:
            p.add(pos, f"{where}: {n} is outside {t}'s range here ({lo} .. {hi})")
            return None
        return n
    if t == "Float32":
        x = number(value, pos, where, p)
        return None if x is None else float(np.float32(x))
    if t == "Binary":
        try:
            return bytes.fromhex(str(value))
        except ValueError:
            p.add(pos, f"{where}: expected a Binary as hex digits (e.g. 0a1bff), got {value!r}")
            return None
    return _coerce(value, replace(info, fmi_type=""), pos, p, where)


def _scalar_values(model: ModelInfo, v: Value, p: Problems) -> list[tuple[str, object]]:
    """A value as written (scalar, vector list or one number for a vector) -> (scalar, value)
    pairs of variables that may be set, coerced to their types."""
    names = _expand(model, v.variable)
    where = f"{v.component}.{v.variable}"
    if names is None:
        p.add(v.pos, _var_problem(model, v.component, v.variable))
        return []
    values = v.value
    if isinstance(values, (list, tuple)):
        if len(names) == 1 and names[0] == v.variable:
            p.add(v.pos, f"{where}: a scalar variable takes one value, got a list of {len(values)}")
            return []
        if len(values) != len(names):
            p.add(v.pos, f"{where}: expected {len(names)} values, got {len(values)}")
            return []
    else:
        values = [values] * len(names)  # one number for every element of a vector
    out = []
    for n, x in zip(names, values):
        info = model.variables[n]
        if info.causality not in SETTABLE or info.variability == "constant":
            what = "a constant" if info.variability == "constant" else \
                f"{'an' if info.causality[0] in 'aeiou' else 'a'} {info.causality}"
            p.add(v.pos, f"{v.component}.{n} is {what}; only parameters, inputs, states and "
                         'outputs with initial="exact" can be set')
            continue
        if info.causality in ("local", "output") and info.initial not in ("exact", "approx"):
            p.add(v.pos, f"{v.component}.{n} is an {info.causality} computed by the FMU "
                         f'(initial="{info.initial or "calculated"}"); only a start value with '
                         'initial="exact" can be set')
            continue
        cx = _coerce(x, info, v.pos, p, f"{v.component}.{n}")
        if cx is not None:
            out.append((n, cx))
    return out


def _start_values(scenario: Scenario, models: dict[str, ModelInfo], sources: Sources,
                  p: Problems) -> dict[str, dict[str, object]]:
    """component -> scalar variable -> value set before the run; later values win."""
    values: dict[str, dict[str, object]] = {n: {} for n in models}
    for spec in scenario.components.values():
        for v in spec.values:
            assign_value(values, models, sources, v, p)
    return values


def assign_value(values: dict[str, dict[str, object]], models: dict[str, ModelInfo],
                 sources: Sources, v: Value, p: Problems) -> None:
    """Lay ``v`` over ``values`` (component -> scalar variable -> value) after the checks that
    every value goes through, a scenario's own or one given from outside (cosim/scenario/
    overrides.py): a known component, variables that may be set and are not connected,
    values of their types; what is wrong goes to ``p``."""
    name = v.component
    if name not in models:
        p.add(v.pos, f"unknown component {name!r}{suggest(name, models)}")
        return
    for n, x in _scalar_values(models[name], v, p):
        if (name, n) in sources:
            src = sources[(name, n)]
            p.add(v.pos, f"{name}.{n} is connected from {src.src}.{src.src_var}; it "
                         "cannot also be given a value")
            continue
        values[name][n] = x


def _check_every_input_is_fed(scenario: Scenario, models: dict[str, ModelInfo],
                              sources: Sources, values: dict[str, dict[str, object]],
                              p: Problems) -> None:
    for name, model in models.items():
        for n in model.names("input"):
            if (name, n) not in sources and n not in values[name]:
                p.add(scenario.components[name].pos,
                      f"input {name}.{n} is neither connected nor given a value "
                      f"(connect it or set it under components.{name}.parameters)")


# ----------------------------------------------------------------------------- events


def _events(scenario: Scenario, models: dict[str, ModelInfo], sources: Sources,
            p: Problems) -> list[tuple[float, list[tuple[str, str, object]]]]:
    """(time on the base step grid, [(component, scalar variable, value)]) per event."""
    base = scenario.step
    events = []
    for ev in scenario.events:
        sets = []
        for v in ev.values:
            if v.component not in models:
                p.add(v.pos, f"event at t = {ev.time}: unknown component "
                             f"{v.component!r}{suggest(v.component, models)}")
                continue
            for n, x in _scalar_values(models[v.component], v, p):
                if _event_may_set(models[v.component], v, n, sources, p):
                    sets.append((v.component, n, x))
        k = ev.time / base
        if abs(k - round(k)) > timegrid.GRID_TOL:
            p.add(ev.pos, f"event time {ev.time!r} is not on the base step grid ({base!r} s)")
        events.append((round(k) * base, sets))
    return events


def _event_may_set(model: ModelInfo, v: Value, n: str, sources: Sources, p: Problems) -> bool:
    """During a run only unconnected inputs and tunable parameters may change."""
    if (v.component, n) in sources:
        p.add(v.pos, f"event: {v.component}.{n} is connected; an event cannot set it")
        return False
    info = model.variables[n]
    if info.causality == "output":
        p.add(v.pos, f"event: {v.component}.{n} is an output; it takes a start value only, "
                     "before the run")
        return False
    if info.causality == "parameter" and info.variability == "fixed":
        p.add(v.pos, f"event: {v.component}.{n} is a fixed parameter; only inputs "
                     "and tunable parameters can change during a run")
        return False
    return True


# ----------------------------------------------------------------------------- recording


def _record_list(scenario: Scenario, models: dict[str, ModelInfo],
                 p: Problems) -> list[tuple[str, str]]:
    """(component, scalar variable) to record: those asked for (default: every numeric
    output), then every signal a metric reads, since metrics read the recording."""
    if scenario.record_variables:
        record = _requested_record(scenario, models, p)
    else:
        record = [(c, n) for c, m in models.items() for n in m.names("output")
                  if m.variables[n].type not in TEXT]
    for body in scenario.metrics.values():
        for sig in signals_of(body):
            comp, _, var = sig.partition(".")
            if comp in models and var in models[comp].variables and (comp, var) not in record:
                record.append((comp, var))
    return record


def _requested_record(scenario: Scenario, models: dict[str, ModelInfo],
                      p: Problems) -> list[tuple[str, str]]:
    record: list[tuple[str, str]] = []
    for text, pos in scenario.record_variables:
        comp, var = text.split(".", 1)
        if comp not in models:
            p.add(pos, f"record: unknown component {comp!r}{suggest(comp, models)}")
            continue
        if var == "*":  # every numeric output: Strings are not recorded, as by default
            names = [n for n in models[comp].names("output")
                     if models[comp].variables[n].type not in TEXT]
        else:
            names = _expand(models[comp], var)
            if names is None:
                p.add(pos, _var_problem(models[comp], comp, var))
                continue
        for n in names:
            if models[comp].variables[n].type in TEXT:
                p.add(pos, f"record: {comp}.{n} is a {models[comp].variables[n].type}; only "
                           "numbers can be recorded")
            elif (comp, n) not in record:
                record.append((comp, n))
    return record


# ----------------------------------------------------------------------------- metrics


#: the share of this machine's memory one run's recording may take (the recording is held in
#: memory for the metrics; a sweep's workers each hold one)
RECORDING_MEMORY_SHARE = 0.5


def _check_recording_fits(scenario: Scenario, n_signals: int, every: int, p: Problems) -> None:
    """Refuse a recording larger than half this machine's memory before anything runs (a
    stop_time of 1e9 s would otherwise fail only when the master allocates it)."""
    rows = scenario.stop_time / scenario.step / max(every, 1) + 2
    size = rows * (n_signals + 1) * 8.0  # float64, with the time column
    try:
        memory = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError):
        return
    if size > RECORDING_MEMORY_SHARE * memory:
        p.add(scenario.where("stop_time"),
              f"the recording would take {size / 2**30:.3g} GiB ({rows:.3g} rows of "
              f"{n_signals} signals), more than half of this machine's {memory / 2**30:.3g} GiB; "
              "shorten stop_time, record less often (record.interval) or fewer variables")


def _check_metrics(scenario: Scenario, models: dict[str, ModelInfo], p: Problems) -> None:
    for mname, body in scenario.metrics.items():
        for problem in check_metric(body, models):
            p.add(scenario.metrics_pos.get(mname), f"metrics.{mname}: {problem}")
