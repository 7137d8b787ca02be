"""Scenario YAML: load, check against the FMUs, apply variants and overrides.

A scenario file::

    name: msd_pid                      # identifier (used for result folders)
    description: text
    stop_time: 5.0                     # s
    step: 0.001                        # base communication step, s
    algorithm: gauss-seidel            # or jacobi (see cosim/master.py for the semantics)
    realtime: false                    # pace the loop to the wall clock (HIL)
    components:
      plant: {fmu: msd_plant, step: 0.001, parameters: {m: 1.0}}
      ctrl:  {fmu: pid, parameters_file: gains.yaml, parameters: {r: 1.0}}
      ext:   {fmu: ../other/any.fmu}   # a path (relative to this file) to any FMI 2.0 CS FMU
    connections:
      - plant.pos -> ctrl.y            # whole vectors too: plant.q -> ctrl.q
      - ctrl.u -> plant.F
    events:
      - {at: 2.0, set: {ctrl.r: 0.5}}
    record: {interval: 0.01, variables: [plant.pos, ctrl.u, "plant.*"]}
    metrics:
      final_pos: {type: final, signal: plant.pos}
    variants:                          # named overrides; `cosim run FILE --variant NAME`
      stiff: {plant.k: 100.0, stop_time: 2.0}

``parameters`` sets parameters, start values of states and values of unconnected inputs;
a vector name takes a list (or one number for every element). Every problem is reported as
``file:line:col: what is wrong (what is expected)``, all of them at once.
"""

from __future__ import annotations

import difflib
import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import yaml

from . import yamlpos
from .errors import CosimError, FmuLoadError, ScenarioError
from .fmu_instance import ModelInfo
from .yamlpos import Pos, PosDict, PosList

TOP_KEYS = {"name", "description", "stop_time", "step", "algorithm", "realtime", "components",
            "connections", "events", "record", "metrics", "variants"}
COMPONENT_KEYS = {"fmu", "step", "parameters", "parameters_file", "logging"}
RECORD_KEYS = {"interval", "variables"}
EVENT_KEYS = {"at", "set"}
VARIANT_TOP_KEYS = {"stop_time", "description"}
ALGORITHMS = ("gauss-seidel", "jacobi")
SETTABLE = {"parameter", "input", "local"}
_CONN = re.compile(r"^\s*([A-Za-z_][\w]*)\.(\S+)\s*->\s*([A-Za-z_][\w]*)\.(\S+)\s*$")
_STEP_TOL = 1e-9


def suggest(name: str, choices) -> str:
    close = difflib.get_close_matches(name, list(choices), n=1, cutoff=0.6)
    return f" (did you mean {close[0]!r}?)" if close else ""


@dataclass
class Value:
    """A value set on ``component.variable`` with where it was written."""

    component: str
    variable: str  # as written (scalar or vector name)
    value: object
    pos: Pos | str


@dataclass
class ComponentSpec:
    name: str
    fmu: str
    pos: Pos
    step: float | None = None
    logging: bool = False
    values: list[Value] = field(default_factory=list)
    fmu_path: Path | None = None
    project_fmu: str | None = None


@dataclass
class Connection:
    """src.var -> dst.var: as written (vector names allowed) or, once resolved, scalar."""

    src: str
    src_var: str
    dst: str
    dst_var: str
    pos: Pos


@dataclass
class EventSpec:
    time: float
    values: list[Value]
    pos: Pos


@dataclass
class Scenario:
    path: Path
    name: str
    description: str
    stop_time: float
    step: float
    algorithm: str
    realtime: bool
    components: dict[str, ComponentSpec]
    connections: list[Connection]
    events: list[EventSpec]
    record_interval: float | None
    record_variables: list[tuple[str, Pos]]
    metrics: dict[str, dict]
    metrics_pos: dict[str, Pos]
    variants: dict[str, PosDict]
    variant: str | None = None


# ----------------------------------------------------------------------------- parsing


class _Problems:
    def __init__(self):
        self.items: list[str] = []

    def add(self, pos, message: str) -> None:
        self.items.append(f"{pos}: {message}")

    def raise_if_any(self) -> None:
        if self.items:
            raise ScenarioError(self.items)


def _number(value, pos, what: str, problems: _Problems, positive=False, allow_zero=True):
    """A float from YAML (PyYAML reads '1e-3' as a string; accept it when it is a number)."""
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


def _check_keys(d: PosDict, allowed: set, where: str, problems: _Problems) -> None:
    for k in d:
        if k not in allowed:
            problems.add(d.key_pos(k), f"{where}: unknown key {k!r}{suggest(str(k), allowed)}; "
                                       f"expected one of {', '.join(sorted(allowed))}")


def _dotted(key: str, pos, problems: _Problems, where: str):
    if not isinstance(key, str) or "." not in key:
        problems.add(pos, f"{where}: {key!r} must be 'component.variable'")
        return None
    comp, var = key.split(".", 1)
    return comp, var


def load_scenario(path, variant: str | None = None, sets: list[str] | None = None) -> Scenario:
    """Parse and check the structure of a scenario file; apply a variant and --set overrides."""
    path = Path(path)
    if not path.exists():
        raise ScenarioError([f"{path}: scenario file not found"])
    try:
        doc = yamlpos.load(path)
    except yamlpos.YamlError as e:
        raise ScenarioError([str(e)]) from None
    except OSError as e:
        raise ScenarioError([f"{path}: cannot read: {e.strerror}"]) from None
    p = _Problems()
    if not isinstance(doc, PosDict):
        raise ScenarioError([f"{path}:1:1: a scenario must be a mapping of keys "
                             f"({', '.join(sorted(TOP_KEYS))})"])
    _check_keys(doc, TOP_KEYS, "scenario", p)
    name = doc.get("name", path.stem)
    if not isinstance(name, str) or not re.match(r"^[\w.-]+$", name):
        p.add(doc.pos_of("name"), f"name: {name!r} must be letters, digits, '_', '-' or '.'")
        name = path.stem
    description = str(doc.get("description", ""))
    for req in ("stop_time", "step", "components"):
        if req not in doc:
            p.add(doc.pos, f"missing required key {req!r}")
    stop = _number(doc.get("stop_time", 1.0), doc.pos_of("stop_time"), "stop_time", p,
                   positive=True, allow_zero=False)
    step = _number(doc.get("step", 1e-3), doc.pos_of("step"), "step", p, positive=True,
                   allow_zero=False)
    algorithm = doc.get("algorithm", "gauss-seidel")
    if algorithm not in ALGORITHMS:
        p.add(doc.pos_of("algorithm"), f"algorithm: {algorithm!r} is not one of "
                                       f"{', '.join(ALGORITHMS)}{suggest(str(algorithm), ALGORITHMS)}")
        algorithm = "gauss-seidel"
    realtime = doc.get("realtime", False)
    if not isinstance(realtime, bool):
        p.add(doc.pos_of("realtime"), f"realtime: expected true or false, got {realtime!r}")
        realtime = False

    components = _parse_components(doc, path, p)
    connections = _parse_connections(doc, p)
    events = _parse_events(doc, p)
    rec_interval, rec_vars = _parse_record(doc, p)
    metrics, metrics_pos = _parse_metrics(doc, p)
    variants = doc.get("variants", PosDict())
    if not isinstance(variants, PosDict):
        p.add(doc.pos_of("variants"), "variants: expected a mapping of name -> overrides")
        variants = PosDict()
    for vname, body in variants.items():
        if not isinstance(body, PosDict):
            p.add(variants.pos_of(vname), f"variants.{vname}: expected a mapping of "
                                          f"'component.variable: value' overrides")
    p.raise_if_any()
    scenario = Scenario(path, name, description, stop, step, algorithm, realtime, components,
                        connections, events, rec_interval, rec_vars, metrics, metrics_pos,
                        dict(variants))
    if variant is not None:
        apply_variant(scenario, variant)
    if sets:
        apply_sets(scenario, sets)
    return scenario


def _parse_components(doc, path: Path, p: _Problems) -> dict[str, ComponentSpec]:
    comps = doc.get("components", PosDict())
    out: dict[str, ComponentSpec] = {}
    if not isinstance(comps, PosDict) or not comps:
        p.add(doc.pos_of("components"), "components: expected a mapping of name -> {fmu: ...}")
        return out
    for cname, body in comps.items():
        where = f"components.{cname}"
        if not isinstance(cname, str) or not re.match(r"^[A-Za-z_]\w*$", cname):
            p.add(comps.key_pos(cname), f"{where}: component names are identifiers")
            continue
        if not isinstance(body, PosDict):
            p.add(comps.pos_of(cname), f"{where}: expected a mapping with at least 'fmu'")
            continue
        _check_keys(body, COMPONENT_KEYS, where, p)
        fmu = body.get("fmu")
        if not isinstance(fmu, str) or not fmu:
            p.add(body.pos, f"{where}.fmu: expected a project FMU name or a path to a .fmu file")
            continue
        spec = ComponentSpec(cname, fmu, body.pos_of("fmu"))
        if "step" in body:
            spec.step = _number(body["step"], body.pos_of("step"), f"{where}.step", p,
                                positive=True, allow_zero=False)
        spec.logging = bool(body.get("logging", False))
        if "parameters_file" in body:
            spec.values += _load_parameter_file(body["parameters_file"], path,
                                                body.pos_of("parameters_file"), cname, p)
        params = body.get("parameters", PosDict())
        if not isinstance(params, PosDict):
            p.add(body.pos_of("parameters"), f"{where}.parameters: expected a mapping "
                                             "variable -> value")
        else:
            spec.values += [Value(cname, str(k), v, params.pos_of(k)) for k, v in params.items()]
        out[cname] = spec
    return out


def _load_parameter_file(rel, scenario_path: Path, pos, cname, p: _Problems) -> list[Value]:
    if not isinstance(rel, str):
        p.add(pos, "parameters_file: expected a path to a YAML file")
        return []
    f = (scenario_path.parent / rel) if not Path(rel).is_absolute() else Path(rel)
    if not f.exists():
        p.add(pos, f"parameters_file: {f} not found")
        return []
    try:
        d = yamlpos.load(f)
    except yamlpos.YamlError as e:
        p.add(pos, f"parameters_file: {e}")
        return []
    if not isinstance(d, PosDict):
        p.add(pos, f"parameters_file: {f} must hold a mapping variable -> value")
        return []
    return [Value(cname, str(k), v, d.pos_of(k)) for k, v in d.items()]


def _parse_connections(doc, p: _Problems) -> list[Connection]:
    conns = doc.get("connections", PosList())
    out = []
    if not isinstance(conns, PosList):
        p.add(doc.pos_of("connections"), "connections: expected a list of 'a.x -> b.y'")
        return out
    for i, c in enumerate(conns):
        pos = conns.pos_of(i)
        if isinstance(c, PosDict) and set(c) == {"from", "to"}:
            c = f"{c['from']} -> {c['to']}"
        m = _CONN.match(c) if isinstance(c, str) else None
        if not m:
            p.add(pos, f"connections[{i}]: {c!r} must read 'source.output -> target.input'")
            continue
        out.append(Connection(m[1], m[2], m[3], m[4], pos))
    return out


def _parse_events(doc, p: _Problems) -> list[EventSpec]:
    evs = doc.get("events", PosList())
    out = []
    if not isinstance(evs, PosList):
        p.add(doc.pos_of("events"), "events: expected a list of {at: time, set: {c.v: value}}")
        return out
    for i, e in enumerate(evs):
        pos = evs.pos_of(i)
        if not isinstance(e, PosDict):
            p.add(pos, f"events[{i}]: expected {{at: time, set: {{component.variable: value}}}}")
            continue
        _check_keys(e, EVENT_KEYS, f"events[{i}]", p)
        t = _number(e.get("at"), e.pos_of("at"), f"events[{i}].at", p, positive=True)
        sets = e.get("set")
        if not isinstance(sets, PosDict) or not sets:
            p.add(e.pos_of("set"), f"events[{i}].set: expected a mapping component.variable: value")
            continue
        values = []
        for k, v in sets.items():
            cv = _dotted(k, sets.key_pos(k), p, f"events[{i}].set")
            if cv:
                values.append(Value(cv[0], cv[1], v, sets.pos_of(k)))
        if t is not None:
            out.append(EventSpec(t, values, pos))
    return sorted(out, key=lambda ev: ev.time)


def _parse_record(doc, p: _Problems):
    rec = doc.get("record")
    if rec is None:
        return None, []
    if not isinstance(rec, PosDict):
        p.add(doc.pos_of("record"), "record: expected {interval: s, variables: [c.v, ...]}")
        return None, []
    _check_keys(rec, RECORD_KEYS, "record", p)
    interval = None
    if "interval" in rec:
        interval = _number(rec["interval"], rec.pos_of("interval"), "record.interval", p,
                           positive=True, allow_zero=False)
    variables = rec.get("variables", PosList())
    if not isinstance(variables, PosList):
        p.add(rec.pos_of("variables"), "record.variables: expected a list of 'component.variable'")
        return interval, []
    out = []
    for i, v in enumerate(variables):
        if not isinstance(v, str) or "." not in v:
            p.add(variables.pos_of(i), f"record.variables[{i}]: {v!r} must be "
                                       "'component.variable' or 'component.*'")
            continue
        out.append((v, variables.pos_of(i)))
    return interval, out


def _parse_metrics(doc, p: _Problems):
    from .metrics import METRICS

    mets = doc.get("metrics", PosDict())
    if not isinstance(mets, PosDict):
        p.add(doc.pos_of("metrics"), "metrics: expected a mapping name -> {type: ..., ...}")
        return {}, {}
    out, poss = {}, {}
    for name, body in mets.items():
        if not isinstance(body, PosDict) or "type" not in body:
            p.add(mets.pos_of(name), f"metrics.{name}: expected a mapping with 'type' "
                                     f"(one of {', '.join(sorted(METRICS))})")
            continue
        if body["type"] not in METRICS:
            p.add(body.pos_of("type"), f"metrics.{name}.type: unknown metric {body['type']!r}"
                                       f"{suggest(str(body['type']), METRICS)}; expected one of "
                                       f"{', '.join(sorted(METRICS))}")
            continue
        out[name] = dict(body)
        poss[name] = body.pos
    return out, poss


# ----------------------------------------------------------------------------- overrides


def apply_variant(scenario: Scenario, variant: str) -> None:
    if variant not in scenario.variants:
        names = sorted(scenario.variants)
        raise ScenarioError([f"{scenario.path}: no variant {variant!r}{suggest(variant, names)}; "
                             f"variants: {', '.join(names) if names else '(none)'}"])
    body = scenario.variants[variant]
    p = _Problems()
    for key, value in body.items():
        pos = body.pos_of(key)
        if key in VARIANT_TOP_KEYS:
            if key == "stop_time":
                scenario.stop_time = _number(value, pos, f"variants.{variant}.stop_time", p,
                                             positive=True, allow_zero=False) or scenario.stop_time
            else:
                scenario.description = str(value)
            continue
        cv = _dotted(key, body.key_pos(key), p, f"variants.{variant}")
        if cv:
            _override(scenario, Value(cv[0], cv[1], value, pos), p)
    p.raise_if_any()
    scenario.variant = variant


def apply_sets(scenario: Scenario, sets: list[str]) -> None:
    """``--set comp.var=value`` overrides (value parsed as YAML: numbers, lists, booleans)."""
    p = _Problems()
    for s in sets:
        where = f"--set {s}"
        if "=" not in s:
            p.add(where, "expected component.variable=value")
            continue
        key, text = s.split("=", 1)
        cv = _dotted(key.strip(), where, p, "--set")
        if not cv:
            continue
        try:
            value = yaml.safe_load(text)
        except yaml.YAMLError:
            p.add(where, f"cannot read the value {text!r}")
            continue
        if cv[1] == "stop_time" and cv[0] == "scenario":
            scenario.stop_time = _number(value, where, "stop_time", p, positive=True,
                                         allow_zero=False) or scenario.stop_time
            continue
        _override(scenario, Value(cv[0], cv[1], value, where), p)
    p.raise_if_any()


def _override(scenario: Scenario, v: Value, p: _Problems) -> None:
    comp = scenario.components.get(v.component)
    if comp is None:
        p.add(v.pos, f"unknown component {v.component!r}{suggest(v.component, scenario.components)}")
        return
    comp.values.append(v)  # later values win


# ----------------------------------------------------------------------------- resolution


@dataclass
class ResolvedScenario:
    """A scenario checked against its FMUs: everything scalar, every name known."""

    scenario: Scenario
    models: dict[str, ModelInfo]
    steps: dict[str, float]  # component -> communication step
    ratios: dict[str, int]  # component -> step / base step
    values: dict[str, dict[str, object]]  # component -> scalar var -> value
    connections: list[Connection]
    events: list[tuple[float, list[tuple[str, str, object]]]]
    record: list[tuple[str, str]]  # (component, scalar variable)
    record_every: int  # record each n base steps


def resolve_fmu(spec: ComponentSpec, scenario_path: Path, build: bool) -> Path:
    """The FMU file of a component: a path, or a project FMU (built if needed)."""
    if spec.fmu.endswith(".fmu") or "/" in spec.fmu:
        f = Path(spec.fmu)
        return f if f.is_absolute() else (scenario_path.parent / f).resolve()
    from fmus import registry

    if spec.fmu not in registry.PROJECT_FMUS:
        raise ScenarioError([f"{spec.pos}: components.{spec.name}.fmu: unknown project FMU "
                             f"{spec.fmu!r}{suggest(spec.fmu, registry.PROJECT_FMUS)}; expected one"
                             f" of {', '.join(registry.names())} or a path to a .fmu file"])
    spec.project_fmu = spec.fmu
    if build:
        try:
            path, _ = registry.build(spec.fmu)
        except Exception as e:
            raise CosimError(f"{spec.pos}: building FMU {spec.fmu!r} failed: "
                             f"{str(e).strip().splitlines()[0]}") from None
        return path
    return registry.fmu_path(spec.fmu)


def _expand(model: ModelInfo, var: str) -> list[str] | None:
    if var in model.variables:
        return [var]
    return model.vectors().get(var)


def _var_problem(model: ModelInfo, comp: str, var: str) -> str:
    names = list(model.variables) + list(model.vectors())
    return f"{comp} has no variable {var!r}{suggest(var, names)}"


def _coerce(value, info, pos, p: _Problems, where: str):
    t = info.type
    if t == "Real":
        return _number(value, pos, where, p)
    if t == "Integer":
        if isinstance(value, bool) or not (isinstance(value, int) or (
                isinstance(value, float) and value.is_integer())):
            try:
                iv = int(str(value))
                return iv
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


def _scalar_values(model: ModelInfo, v: Value, p: _Problems) -> list[tuple[str, object]]:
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
        if info.causality not in SETTABLE:
            p.add(v.pos, f"{v.component}.{n} is an {info.causality}; only parameters, inputs and "
                         "states can be set")
            continue
        if info.causality == "local" and info.initial not in ("exact", "approx"):
            p.add(v.pos, f"{v.component}.{n} is a calculated local; it cannot be set")
            continue
        cx = _coerce(x, info, v.pos, p, f"{v.component}.{n}")
        if cx is not None:
            out.append((n, cx))
    return out


def resolve(scenario: Scenario, build: bool = True) -> ResolvedScenario:
    """Check the scenario against its FMUs and expand it to scalar variables."""
    p = _Problems()
    models: dict[str, ModelInfo] = {}
    for name, spec in scenario.components.items():
        try:
            spec.fmu_path = resolve_fmu(spec, scenario.path, build)
            models[name] = ModelInfo(spec.fmu_path)
        except ScenarioError as e:
            p.items += e.problems
        except FmuLoadError as e:
            p.add(spec.pos, f"components.{name}.fmu: {e}")
    if p.items:
        p.raise_if_any()

    base = scenario.step
    steps, ratios = {}, {}
    for name, spec in scenario.components.items():
        h = spec.step or base
        n = round(h / base)
        if n < 1 or abs(n * base - h) > _STEP_TOL * max(h, base):
            p.add(spec.pos, f"components.{name}.step: {h!r} s is not a whole multiple of the "
                            f"base step {base!r} s")
            n = 1
        steps[name], ratios[name] = n * base, n
    n_total = scenario.stop_time / base
    if abs(n_total - round(n_total)) > 1e-6:
        p.add(scenario.path, f"stop_time {scenario.stop_time!r} is not a whole number of base "
                             f"steps {base!r}")

    conns: list[Connection] = []
    for c in scenario.connections:
        ok = True
        for comp in (c.src, c.dst):
            if comp not in models:
                p.add(c.pos, f"connection {c.src}.{c.src_var} -> {c.dst}.{c.dst_var}: unknown "
                             f"component {comp!r}{suggest(comp, models)}")
                ok = False
        if not ok:
            continue
        src_names = _expand(models[c.src], c.src_var)
        dst_names = _expand(models[c.dst], c.dst_var)
        if src_names is None:
            p.add(c.pos, _var_problem(models[c.src], c.src, c.src_var))
        if dst_names is None:
            p.add(c.pos, _var_problem(models[c.dst], c.dst, c.dst_var))
        if src_names is None or dst_names is None:
            continue
        if len(src_names) != len(dst_names):
            p.add(c.pos, f"{c.src}.{c.src_var} has {len(src_names)} elements but "
                         f"{c.dst}.{c.dst_var} has {len(dst_names)}")
            continue
        for s, d in zip(src_names, dst_names):
            si, di = models[c.src].variables[s], models[c.dst].variables[d]
            if si.causality != "output":
                p.add(c.pos, f"{c.src}.{s} is an {si.causality}, not an output; a connection "
                             "goes from an output to an input")
                continue
            if di.causality != "input":
                p.add(c.pos, f"{c.dst}.{d} is an {di.causality}, not an input; a connection "
                             "goes from an output to an input")
                continue
            if si.type != di.type:
                p.add(c.pos, f"{c.src}.{s} is {si.type} but {c.dst}.{d} is {di.type}")
                continue
            if si.type != "Real":
                p.add(c.pos, f"{c.src}.{s}: only Real connections are supported, not {si.type}")
                continue
            if si.unit and di.unit and si.unit != di.unit:
                p.add(c.pos, f"unit mismatch: {c.src}.{s} is in {si.unit}, {c.dst}.{d} in "
                             f"{di.unit}")
                continue
            conns.append(Connection(c.src, s, c.dst, d, c.pos))
    seen: dict[tuple[str, str], Connection] = {}
    for c in conns:
        key = (c.dst, c.dst_var)
        if key in seen:
            p.add(c.pos, f"{c.dst}.{c.dst_var} is already connected from "
                         f"{seen[key].src}.{seen[key].src_var} ({seen[key].pos})")
        seen[key] = c

    values: dict[str, dict[str, object]] = {n: {} for n in models}
    for name, spec in scenario.components.items():
        for v in spec.values:
            for n, x in _scalar_values(models[name], v, p):
                if (name, n) in seen:
                    p.add(v.pos, f"{name}.{n} is connected from {seen[(name, n)].src}."
                                 f"{seen[(name, n)].src_var}; it cannot also be given a value")
                    continue
                values[name][n] = x
    for name, model in models.items():
        for n in model.names("input"):
            if (name, n) not in seen and n not in values[name]:
                p.add(scenario.components[name].pos,
                      f"input {name}.{n} is neither connected nor given a value "
                      f"(connect it or set it under components.{name}.parameters)")

    events = []
    for ev in scenario.events:
        sets = []
        for v in ev.values:
            if v.component not in models:
                p.add(v.pos, f"event at t = {ev.time}: unknown component "
                             f"{v.component!r}{suggest(v.component, models)}")
                continue
            for n, x in _scalar_values(models[v.component], v, p):
                if (v.component, n) in seen:
                    p.add(v.pos, f"event: {v.component}.{n} is connected; an event cannot set it")
                    continue
                info = models[v.component].variables[n]
                if info.type != "Real":
                    p.add(v.pos, f"event: {v.component}.{n}: events set Real variables only")
                    continue
                if info.causality == "parameter" and info.variability == "fixed":
                    p.add(v.pos, f"event: {v.component}.{n} is a fixed parameter; only inputs "
                                 "and tunable parameters can change during a run")
                    continue
                sets.append((v.component, n, x))
        k = ev.time / base
        if abs(k - round(k)) > 1e-6:
            p.add(ev.pos, f"event time {ev.time!r} is not on the base step grid ({base!r} s)")
        events.append((round(k) * base, sets))

    record: list[tuple[str, str]] = []
    for text, pos in scenario.record_variables:
        comp, var = text.split(".", 1)
        if comp not in models:
            p.add(pos, f"record: unknown component {comp!r}{suggest(comp, models)}")
            continue
        if var == "*":
            names = models[comp].names("output")
        else:
            names = _expand(models[comp], var)
            if names is None:
                p.add(pos, _var_problem(models[comp], comp, var))
                continue
        for n in names:
            if models[comp].variables[n].type == "String":
                p.add(pos, f"record: {comp}.{n} is a String; only numbers can be recorded")
            elif (comp, n) not in record:
                record.append((comp, n))
    if not scenario.record_variables:
        record = [(c, n) for c, m in models.items() for n in m.names("output")
                  if m.variables[n].type != "String"]
    from .metrics import signals_of

    for body in scenario.metrics.values():  # metrics read their signals from the recording
        for sig in signals_of(body):
            comp, _, var = sig.partition(".")
            if comp in models and var in models[comp].variables and (comp, var) not in record:
                record.append((comp, var))
    interval = scenario.record_interval or base
    every = round(interval / base)
    if every < 1 or abs(every * base - interval) > _STEP_TOL * interval:
        p.add(scenario.path, f"record.interval {interval!r} s is not a whole multiple of the "
                             f"base step {base!r} s")
        every = 1
    from .metrics import check_metric

    for mname, body in scenario.metrics.items():
        for problem in check_metric(body, models):
            p.add(scenario.metrics_pos[mname], f"metrics.{mname}: {problem}")
    p.raise_if_any()
    return ResolvedScenario(scenario, models, steps, ratios, values, conns, events, record, every)
