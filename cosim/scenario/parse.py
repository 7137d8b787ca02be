"""Scenario YAML -> :class:`~.model.Scenario`: structure checks, variants, ``--set`` overrides.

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
      - plant.pos -> logger.x32 (rounded)   # a named conversion: to the nearest Float32
    events:
      - {at: 2.0, set: {ctrl.r: 0.5}}
    record: {interval: 0.01, variables: [plant.pos, ctrl.u, "plant.*"]}
    metrics:
      final_pos: {type: final, signal: plant.pos}
    variants:                          # named overrides; `cosim run FILE --variant NAME`
      stiff: {plant.k: 100.0, stop_time: 2.0}

The scenario without any variant is the variant named ``base`` (:data:`BASE`), a name that a
file's own variants may therefore not use.

``parameters`` sets parameters, start values of states and values of unconnected inputs;
a vector name takes a list (or one number for every element). Every problem is reported as
``file:line:col: what is wrong (what is expected)``, all of them at once. Names and values are
checked against the FMUs later, by :func:`.resolve.resolve`.
"""

from __future__ import annotations

import re
from pathlib import Path

from ..errors import ScenarioError
import cosim.scenario.yamlpos as yamlpos
from .model import ComponentSpec, Connection, EventSpec, Scenario, Value
from .overrides import add_value, apply_sets
from .problems import Problems, number, suggest
from .yamlpos import PosDict, PosList

TOP_KEYS = {"name", "description", "stop_time", "step", "algorithm", "realtime", "components",
            "connections", "events", "record", "metrics", "variants", "expect"}
EXPECT_KEYS = {"variants", "check", "paper", "known"}
COMPONENT_KEYS = {"fmu", "step", "parameters", "parameters_file", "logging"}
RECORD_KEYS = {"interval", "variables"}
EVENT_KEYS = {"at", "set"}
VARIANT_TOP_KEYS = {"stop_time", "description"}
ALGORITHMS = ("gauss-seidel", "jacobi")
BASE = "base"  # the variant name of the scenario as written, without overrides
_CONN = re.compile(r"^\s*([A-Za-z_][\w]*)\.(\S+)\s*->\s*([A-Za-z_][\w]*)\.(\S+?)"
                   r"(?:\s+\((\w+)\))?\s*$")
#: the conversions a connection may name (cosim/scenario/exact.py says what each allows)
CONVERSIONS = ("rounded",)


def _check_keys(d: PosDict, allowed: set, where: str, problems: Problems) -> None:
    for k in d:
        if k not in allowed:
            problems.add(d.key_pos(k), f"{where}: unknown key {k!r}{suggest(str(k), allowed)}; "
                                       f"expected one of {', '.join(sorted(allowed))}")


def _dotted(key: str, pos, problems: Problems, where: str):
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
    p = Problems()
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
    stop = number(doc.get("stop_time", 1.0), doc.pos_of("stop_time"), "stop_time", p,
                  positive=True, allow_zero=False)
    step = number(doc.get("step", 1e-3), doc.pos_of("step"), "step", p, positive=True,
                  allow_zero=False)
    algorithm = doc.get("algorithm", "gauss-seidel")
    if algorithm not in ALGORITHMS:
        p.add(doc.pos_of("algorithm"), f"algorithm: {algorithm!r} is not one of "
                                       f"{', '.join(ALGORITHMS)}"
                                       f"{suggest(str(algorithm), ALGORITHMS)}")
        algorithm = "gauss-seidel"
    realtime = doc.get("realtime", False)
    if not isinstance(realtime, bool):
        p.add(doc.pos_of("realtime"), f"realtime: expected true or false, got {realtime!r}")
        realtime = False

    spec_files: dict[str, list[Path]] = {}  # component -> parameter files it read
    components = _parse_components(doc, path, p, spec_files)
    connections = _parse_connections(doc, p)
    events = _parse_events(doc, p)
    rec_interval, rec_vars = _parse_record(doc, p)
    metrics, metrics_pos = _parse_metrics(doc, p)
    expect = _parse_expect(doc, p)
    variants = doc.get("variants", PosDict())
    if not isinstance(variants, PosDict):
        p.add(doc.pos_of("variants"), "variants: expected a mapping of name -> overrides")
        variants = PosDict()
    for vname, body in variants.items():
        if not isinstance(body, PosDict):
            p.add(variants.pos_of(vname), f"variants.{vname}: expected a mapping of "
                                          f"'component.variable: value' overrides")
        if vname == BASE:
            p.add(variants.key_pos(vname), f"variants.{BASE}: {BASE!r} names the scenario "
                                           "without overrides; give this variant another name")
    p.raise_if_any()
    positions = {key: doc.pos_of(key) for key in ("stop_time", "step", "algorithm") if key in doc}
    if isinstance(doc.get("record"), PosDict) and "interval" in doc["record"]:
        positions["record.interval"] = doc["record"].pos_of("interval")
    files = [path] + [f for spec in components.values() for f in spec_files.get(spec.name, [])]
    scenario = Scenario(path=path, name=name, stop_time=stop, step=step, components=components,
                        description=description, algorithm=algorithm, realtime=realtime,
                        connections=connections, events=events, record_interval=rec_interval,
                        record_variables=rec_vars, metrics=metrics, metrics_pos=metrics_pos,
                        expect=expect, variants=dict(variants), pos=positions, files=files)
    # what the file expects of its runs names the file's own metrics and variants
    from ..expectations import problems as expectation_problems

    for pos, what in expectation_problems(scenario):
        p.add(pos, what)
    p.raise_if_any()
    if variant is not None:
        apply_variant(scenario, variant)
    if sets:
        apply_sets(scenario, sets)
    return scenario


def _parse_components(doc, path: Path, p: Problems,
                      files: dict[str, list[Path]]) -> dict[str, ComponentSpec]:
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
            spec.step = number(body["step"], body.pos_of("step"), f"{where}.step", p,
                               positive=True, allow_zero=False)
            spec.step_pos = body.pos_of("step")
        spec.logging = bool(body.get("logging", False))
        if "parameters_file" in body:
            spec.values += _load_parameter_file(body["parameters_file"], path,
                                                body.pos_of("parameters_file"), cname, p,
                                                files.setdefault(cname, []))
        params = body.get("parameters", PosDict())
        if not isinstance(params, PosDict):
            p.add(body.pos_of("parameters"), f"{where}.parameters: expected a mapping "
                                             "variable -> value")
        else:
            spec.values += [Value(cname, str(k), v, params.pos_of(k)) for k, v in params.items()]
        out[cname] = spec
    return out


def _load_parameter_file(rel, scenario_path: Path, pos, cname, p: Problems,
                         read: list[Path]) -> list[Value]:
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
    read.append(f)
    return [Value(cname, str(k), v, d.pos_of(k)) for k, v in d.items()]


def _parse_connections(doc, p: Problems) -> list[Connection]:
    conns = doc.get("connections", PosList())
    out = []
    if not isinstance(conns, PosList):
        p.add(doc.pos_of("connections"), "connections: expected a list of 'a.x -> b.y'")
        return out
    for i, c in enumerate(conns):
        pos = conns.pos_of(i)
        if isinstance(c, PosDict) and set(c) in ({"from", "to"}, {"from", "to", "convert"}):
            c = f"{c['from']} -> {c['to']}" + (f" ({c['convert']})" if "convert" in c else "")
        m = _CONN.match(c) if isinstance(c, str) else None
        if not m:
            p.add(pos, f"connections[{i}]: {c!r} must read 'source.output -> target.input' "
                       "(optionally followed by a conversion: '(rounded)')")
            continue
        if m[5] is not None and m[5] not in CONVERSIONS:
            p.add(pos, f"connections[{i}]: unknown conversion {m[5]!r}; expected one of "
                       f"{', '.join(CONVERSIONS)}")
            continue
        out.append(Connection(m[1], m[2], m[3], m[4], pos, m[5]))
    return out


def _parse_events(doc, p: Problems) -> list[EventSpec]:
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
        t = number(e.get("at"), e.pos_of("at"), f"events[{i}].at", p, positive=True)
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


def _parse_record(doc, p: Problems):
    rec = doc.get("record")
    if rec is None:
        return None, []
    if not isinstance(rec, PosDict):
        p.add(doc.pos_of("record"), "record: expected {interval: s, variables: [c.v, ...]}")
        return None, []
    _check_keys(rec, RECORD_KEYS, "record", p)
    interval = None
    if "interval" in rec:
        interval = number(rec["interval"], rec.pos_of("interval"), "record.interval", p,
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


def _parse_expect(doc, p: Problems) -> list[dict]:
    """``expect:``: per variant (glob patterns), a check over its metrics that a good run
    passes, the paper's number it stands for and, if it is a known finding of this model, why
    it fails (``cosim run`` prints a verdict line per variant)."""
    items = doc.get("expect", PosList())
    if not isinstance(items, PosList):
        p.add(doc.pos_of("expect"), "expect: expected a list of {variants, check, paper, known}")
        return []
    out = []
    for i, body in enumerate(items):
        where = f"expect[{i + 1}]"
        if not isinstance(body, PosDict) or not isinstance(body.get("check"), str):
            p.add(items.pos_of(i), f"{where}: expected a mapping with 'check' (an expression "
                                   "over the metrics, e.g. settle_time_s <= 4.0)")
            continue
        _check_keys(body, EXPECT_KEYS, where, p)
        pats = body.get("variants", "*")
        pats = [pats] if isinstance(pats, str) else pats
        if not isinstance(pats, list) or not all(isinstance(x, str) for x in pats):
            p.add(body.pos_of("variants"), f"{where}.variants: expected a glob or a list of them")
            continue
        out.append({"variants": list(pats), "check": body["check"],
                    "paper": str(body["paper"]) if "paper" in body else None,
                    "known": str(body["known"]) if "known" in body else None,
                    "pos": body.pos_of("check")})
    return out


def _parse_metrics(doc, p: Problems):
    from ..metrics import METRICS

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
    """Apply a named variant: its stop_time, description and ``component.variable`` values.
    ``base`` is the scenario as written: nothing to apply."""
    if variant == BASE:
        scenario.variant = BASE
        return
    if variant not in scenario.variants:
        names = sorted(scenario.variants)
        raise ScenarioError([f"--variant {variant}: {scenario.path} has no variant {variant!r}"
                             f"{suggest(variant, names + [BASE])}; variants: "
                             f"{', '.join([BASE] + names)}"])
    body = scenario.variants[variant]
    p = Problems()
    for key, value in body.items():
        pos = body.pos_of(key)
        if key in VARIANT_TOP_KEYS:
            if key == "stop_time":
                scenario.stop_time = number(value, pos, f"variants.{variant}.stop_time", p,
                                            positive=True, allow_zero=False) or scenario.stop_time
                scenario.pos["stop_time"] = pos
            else:
                scenario.description = str(value)
            continue
        cv = _dotted(key, body.key_pos(key), p, f"variants.{variant}")
        if cv:
            add_value(scenario, Value(cv[0], cv[1], value, pos), p)
    p.raise_if_any()
    scenario.variant = variant
