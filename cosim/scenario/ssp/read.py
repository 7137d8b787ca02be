"""An SSP 1.0 package -> :class:`~cosim.scenario.model.Scenario` (``cosim run system.ssp``).

Read from the package's SystemStructure.ssd: the components (FMUs inside the package), the
connections between their connectors, the parameter values (``.ssv`` files or inline
parameter sets) and the default experiment's stop time; from our annotation (.format), when
present, everything else a scenario has. Without it (a package from another tool) the base
step is OSP libcosim's ``osp:FixedStepAlgorithm baseStepSize`` when the DefaultExperiment
carries it (and a component's ``osp:StepSizeHint`` its step), else the smallest
``DefaultExperiment stepSize`` of the FMUs, every component running at it; Gauss-Seidel,
recording every numeric output.

What this workbench cannot run is refused, one line each naming the feature and where it is:
sub-systems, signal dictionaries, system connectors, parameter mappings, connection
transformations, components that are not FMUs inside the package, Model Exchange, a start
time other than 0. The FMUs are unpacked once per package content into ``build/ssp/<hash>/``.
"""

from __future__ import annotations

import hashlib
import json
import math
import re
import shutil
import tempfile
import zipfile
from pathlib import Path, PurePosixPath

from lxml import etree

from ...errors import CosimError, ScenarioError
from ...fmu_instance import check_unpacked_size
from ..model import ComponentSpec, Connection, EventSpec, Scenario, Value
from ..overrides import apply_sets
from ..parse import BASE
from ..problems import Problems
from .format import (ANNOTATION_TYPE, FMU_MIME, OSP_ANNOTATION_TYPE, SSD_NAME, SSV_MIME,
                     parse_value, schema_dir, tag)


class _Package:
    """The opened zip, and where its problems are placed (``pkg.ssp!/file:line``)."""

    def __init__(self, path: Path, zf: zipfile.ZipFile, problems: Problems):
        self.path, self.zf, self.p = path, zf, problems

    def where(self, member: str, element=None) -> str:
        line = getattr(element, "sourceline", None)
        return f"{self.path}!/{member}" + (f":{line}" if line else "")

    def xml(self, member: str, schema: str):
        """Parse a member, checked against its SSP 1.0 schema; None after a problem."""
        try:
            data = self.zf.read(member)
        except KeyError:
            return None
        try:
            root = etree.fromstring(data, etree.XMLParser(resolve_entities=False))
        except etree.XMLSyntaxError as e:
            self.p.add(f"{self.path}!/{member}:{e.lineno}", f"invalid XML: {e.msg}")
            return None
        xsd = _schema(schema)
        if xsd is not None and not xsd.validate(root):
            err = xsd.error_log[0]
            self.p.add(f"{self.path}!/{member}:{err.line}", f"not valid SSP 1.0 ({schema}): "
                                                            f"{err.message}")
            return None
        return root


_SCHEMAS: dict[str, etree.XMLSchema] = {}


def _schema(name: str):
    d = schema_dir()
    if d is None:
        return None
    if name not in _SCHEMAS:
        _SCHEMAS[name] = etree.XMLSchema(etree.parse(str(d / name)))
    return _SCHEMAS[name]


def _q(el) -> str:
    """An element's local name."""
    return etree.QName(el).localname


def load_ssp(path, variant: str | None = None, sets: list[str] | None = None) -> Scenario:
    """Read an SSP 1.0 package into a Scenario (``--set`` applied as for a scenario file)."""
    path = Path(path)
    if not path.exists():
        raise ScenarioError([f"{path}: SSP package not found"])
    if variant not in (None, BASE):
        raise ScenarioError([f"--variant {variant}: {path} is an SSP package, which has no "
                             "variants (export each variant as its own package)"])
    p = Problems()
    try:
        zf = zipfile.ZipFile(path)
    except (zipfile.BadZipFile, OSError) as e:
        raise ScenarioError([f"{path}: not an SSP package (expected a zip with "
                             f"{SSD_NAME}): {e}"]) from None
    with zf:
        pkg = _Package(path, zf, p)
        root = pkg.xml(SSD_NAME, "SystemStructureDescription.xsd")
        if root is None:
            if SSD_NAME not in zf.namelist():
                p.add(path, f"not an SSP package: no {SSD_NAME} at its root")
            p.raise_if_any()
        scenario = _scenario(pkg, root)
        p.raise_if_any()
        _unpack_fmus(pkg, scenario)
    p.raise_if_any()
    if sets:
        apply_sets(scenario, sets)
    if not math.isfinite(scenario.stop_time):
        raise ScenarioError([f"{pkg.where(SSD_NAME)}: no DefaultExperiment stopTime; give one "
                             "with --set scenario.stop_time=SECONDS"])
    return scenario


def _unsupported(pkg: _Package, el, what: str) -> None:
    pkg.p.add(pkg.where(SSD_NAME, el), f"unsupported SSP feature: {what}")


def _scenario(pkg: _Package, root) -> Scenario:
    ours = _our_annotation(root)
    system = root.find(tag("ssd", "System"))
    _refuse_system_features(pkg, system)
    name = re.sub(r"[^\w.-]", "_", root.get("name") or pkg.path.stem) or pkg.path.stem
    components = _components(pkg, system, root)
    connections = _connections(pkg, system, components)
    stop = _stop_time(pkg, root)
    scenario = Scenario(path=pkg.path, name=name, stop_time=stop, step=math.nan,
                        components=components, description=system.get("description", ""),
                        connections=connections, pos={"stop_time": pkg.where(SSD_NAME, root)},
                        files=[pkg.path])
    if ours is not None:
        _apply_annotation(pkg, ours, scenario)
    else:
        exp = root.find(tag("ssd", "DefaultExperiment"))
        algorithm = _osp_element(exp, "Algorithm") if exp is not None else None
        fixed = algorithm.find(tag("osp", "FixedStepAlgorithm")) if algorithm is not None \
            else None
        if fixed is not None and fixed.get("baseStepSize"):
            scenario.step = float(fixed.get("baseStepSize"))
    return scenario


def _osp_element(parent, name: str):
    """``osp:NAME`` in an OSP annotation of ``parent`` (libcosim's), or None."""
    for note in parent.findall(f"{tag('ssd', 'Annotations')}/{tag('ssc', 'Annotation')}"):
        if note.get("type") == OSP_ANNOTATION_TYPE:
            found = note.find(tag("osp", name))
            if found is not None:
                return found
    return None


def _our_annotation(root):
    for note in root.findall(f"{tag('ssd', 'Annotations')}/{tag('ssc', 'Annotation')}"):
        if note.get("type") == ANNOTATION_TYPE:
            return note.find(tag("uc", "Scenario"))
    return None


def _refuse_system_features(pkg: _Package, system) -> None:
    for el, what in ((system.find(tag("ssd", "Connectors")), "system connectors (a system "
                      "interface to an enclosing system)"),
                     (system.find(tag("ssd", "ParameterBindings")), "parameter bindings of the "
                      "system (bind values to its components)"),
                     (system.find(tag("ssd", "SignalDictionaries")), "signal dictionaries")):
        if el is not None:
            _unsupported(pkg, el, what)
    elements = system.find(tag("ssd", "Elements"))
    for el in (elements if elements is not None else []):
        if _q(el) == "System":
            _unsupported(pkg, el, f"sub-system {el.get('name')!r} (only a flat system of "
                                  "FMU components runs here)")
        elif _q(el) == "SignalDictionaryReference":
            _unsupported(pkg, el, f"signal dictionary reference {el.get('name')!r}")


def _components(pkg: _Package, system, root) -> dict[str, ComponentSpec]:
    out: dict[str, ComponentSpec] = {}
    elements = system.find(tag("ssd", "Elements"))
    for el in elements.findall(tag("ssd", "Component")) if elements is not None else []:
        name = el.get("name")
        where = pkg.where(SSD_NAME, el)
        if not re.match(r"^[A-Za-z_]\w*$", name or ""):
            pkg.p.add(where, f"component name {name!r}: this workbench names components with "
                             "identifiers (letters, digits, '_')")
            continue
        if el.get("type", FMU_MIME) != FMU_MIME:
            _unsupported(pkg, el, f"component {name!r} of type {el.get('type')!r} (only FMUs, "
                                  f"{FMU_MIME})")
            continue
        if el.get("implementation", "any") == "ModelExchange":
            _unsupported(pkg, el, f"component {name!r}: implementation ModelExchange (this "
                                  "workbench runs FMI 2.0 and 3.0 Co-Simulation)")
            continue
        if name in out:
            pkg.p.add(where, f"component name {name!r} is used twice (also at {out[name].pos}); "
                             "each component needs its own name")
            continue
        member = _member(pkg, el, el.get("source", ""), f"component {name!r}")
        if member is None:
            continue
        spec = ComponentSpec(name, member, where)
        spec.values = _parameter_values(pkg, el, name, root)
        hint = _osp_element(el, "StepSizeHint")
        if hint is not None and hint.get("value"):
            spec.step = float(hint.get("value"))
        out[name] = spec
    if not out and not pkg.p.items:
        pkg.p.add(pkg.where(SSD_NAME, system), "the system has no FMU components")
    return out


def _member(pkg: _Package, el, source: str, what: str) -> str | None:
    """The zip member a relative URI names; None (and why) if it is not inside the package."""
    if not source or re.match(r"^[A-Za-z][\w+.-]*:", source) or source.startswith("/") \
            or "#" in source:
        _unsupported(pkg, el, f"{what}: source {source!r} is not a file inside the package")
        return None
    member = PurePosixPath(source)
    if ".." in member.parts:
        _unsupported(pkg, el, f"{what}: source {source!r} leaves the package")
        return None
    if str(member) not in pkg.zf.namelist():
        pkg.p.add(pkg.where(SSD_NAME, el), f"{what}: {source} is not in the package")
        return None
    return str(member)


def _parameter_values(pkg: _Package, comp_el, comp: str, root) -> list[Value]:
    """The values of a component's parameter bindings, later bindings winning."""
    values: list[Value] = []
    bindings = comp_el.find(tag("ssd", "ParameterBindings"))
    for b in bindings if bindings is not None else []:
        where = pkg.where(SSD_NAME, b)
        if b.get("type", SSV_MIME) != SSV_MIME:
            _unsupported(pkg, b, f"parameter binding of type {b.get('type')!r} (only {SSV_MIME})")
            continue
        if b.find(tag("ssd", "ParameterMapping")) is not None:
            _unsupported(pkg, b, "parameter mapping (ssm)")
            continue
        if b.get("sourceBase", "SSD") != "SSD":
            _unsupported(pkg, b, "parameter binding with sourceBase=\"component\"")
            continue
        prefix = b.get("prefix", "")
        if b.get("source"):
            member = _member(pkg, b, b.get("source"), f"parameter binding of {comp!r}")
            if member is None:
                continue
            pset = pkg.xml(member, "SystemStructureParameterValues.xsd")
            file = member
        else:
            inline = b.find(tag("ssd", "ParameterValues"))
            pset = inline.find(tag("ssv", "ParameterSet")) if inline is not None else None
            file = SSD_NAME
        if pset is None:
            if not b.get("source"):
                pkg.p.add(where, f"parameter binding of {comp!r}: no source and no inline "
                                 "ssv:ParameterSet")
            continue
        values += _parameter_set(pkg, pset, file, comp, prefix, root)
    return values


def _enumeration_value(pset, root, type_name: str | None, item: str) -> int | None:
    """An enumeration item's integer from the parameter set's or the SSD's Enumerations."""
    for holder in (pset, root):
        for e in holder.iter(tag("ssc", "Enumeration")):
            if type_name in (None, e.get("name")):
                for it in e.findall(tag("ssc", "Item")):
                    if it.get("name") == item:
                        return int(it.get("value"))
    return None


def _parameter_set(pkg: _Package, pset, file: str, comp: str, prefix: str, root) -> list[Value]:
    out = []
    params = pset.find(tag("ssv", "Parameters"))
    for par in params if params is not None else []:
        name = par.get("name", "")
        where = pkg.where(file, par)
        if prefix:
            if not name.startswith(prefix):
                continue  # names outside the prefix do not apply to this component
            name = name[len(prefix):]
        typed = [c for c in par if _q(c) != "Annotations"]
        if not typed:
            continue
        t = _q(typed[0])
        text = typed[0].get("value", "")
        if t == "Binary":  # hex digits, checked against the variable with the others
            value = text
        elif t == "Enumeration":
            value = _enumeration_value(pset, root, typed[0].get("name"), text)
            if value is None:
                pkg.p.add(where, f"{comp}.{name}: enumeration item {text!r} is not declared")
                continue
        else:
            try:
                value = parse_value(text, t)
            except ValueError:
                pkg.p.add(where, f"{comp}.{name}: {text!r} is not a valid {t}")
                continue
        out.append(Value(comp, name, value, where))
    return out


def _connections(pkg: _Package, system, components) -> list[Connection]:
    out = []
    conns = system.find(tag("ssd", "Connections"))
    for c in conns if conns is not None else []:
        where = pkg.where(SSD_NAME, c)
        src, dst = c.get("startElement"), c.get("endElement")
        if src is None or dst is None:
            _unsupported(pkg, c, "a connection to a system connector "
                                 f"({src or '(system)'}.{c.get('startConnector')} -> "
                                 f"{dst or '(system)'}.{c.get('endConnector')})")
            continue
        transforms = [_q(t) for t in c if _q(t) not in ("ConnectionGeometry", "Annotations")]
        if transforms:
            link = f"{src}.{c.get('startConnector')} -> {dst}.{c.get('endConnector')}"
            _unsupported(pkg, c, f"{transforms[0]} on the connection {link}")
            continue
        out.append(Connection(src, c.get("startConnector"), dst, c.get("endConnector"), where))
    return out


def _stop_time(pkg: _Package, root) -> float:
    exp = root.find(tag("ssd", "DefaultExperiment"))
    if exp is None:
        return math.nan
    start = float(exp.get("startTime", "0") or 0)
    if start != 0.0:
        _unsupported(pkg, exp, f"DefaultExperiment startTime {start!r} (runs start at t = 0)")
    return float(exp.get("stopTime")) if exp.get("stopTime") else math.nan


def _apply_annotation(pkg: _Package, ours, scenario: Scenario) -> None:
    """Our annotation: base step, algorithm, pacing, component steps, recording, events,
    metrics (.format)."""
    where = pkg.where(SSD_NAME, ours)
    try:
        scenario.step = float(ours.get("step"))
        scenario.algorithm = ours.get("algorithm", "gauss-seidel")
        scenario.realtime = ours.get("realtime") == "true"
        if ours.get("recordInterval"):
            scenario.record_interval = float(ours.get("recordInterval"))
        for c in ours.findall(tag("uc", "Component")):
            spec = scenario.components.get(c.get("name"))
            if spec is None:
                pkg.p.add(pkg.where(SSD_NAME, c), f"annotation: no component {c.get('name')!r}")
                continue
            spec.logging = c.get("logging") == "true"
            if c.get("step"):
                spec.step = float(c.get("step"))
                spec.step_pos = pkg.where(SSD_NAME, c)
        rec = ours.find(tag("uc", "Record"))
        for v in rec if rec is not None else []:
            scenario.record_variables.append((v.get("name"), pkg.where(SSD_NAME, v)))
        for ev in ours.findall(tag("uc", "Event")):
            values = []
            for s in ev.findall(tag("uc", "Set")):
                comp, _, var = s.get("variable").partition(".")
                values.append(Value(comp, var, parse_value(s.get("value"), s.get("type")),
                                    pkg.where(SSD_NAME, s)))
            scenario.events.append(EventSpec(float(ev.get("time")), values,
                                             pkg.where(SSD_NAME, ev)))
        for m in ours.findall(tag("uc", "Metric")):
            scenario.metrics[m.get("name")] = json.loads(m.text or "{}")
            scenario.metrics_pos[m.get("name")] = pkg.where(SSD_NAME, m)
        for cv in ours.findall(tag("uc", "Conversion")):
            key = (cv.get("startElement"), cv.get("startConnector"), cv.get("endElement"),
                   cv.get("endConnector"))
            hit = [c for c in scenario.connections
                   if (c.src, c.src_var, c.dst, c.dst_var) == key]
            if not hit:
                pkg.p.add(pkg.where(SSD_NAME, cv), "annotation: a conversion of no connection "
                                                   f"({key[0]}.{key[1]} -> {key[2]}.{key[3]})")
            for c in hit:
                c.conversion = cv.get("name")
    except (TypeError, ValueError) as e:
        pkg.p.add(where, f"annotation {ANNOTATION_TYPE}: malformed ({e})")


def _cache_dir(path: Path) -> Path:
    from fmus.paths import project_root

    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return project_root() / "build" / "ssp" / h.hexdigest()[:16]


def _unpack_fmus(pkg: _Package, scenario: Scenario) -> None:
    """Unpack every component's FMU (once per package content) and point the component at it;
    a package without our annotation gets its base step from the FMUs."""
    cache = _cache_dir(pkg.path)
    members = sorted({spec.fmu for spec in scenario.components.values()})
    if not cache.exists():
        # unpacked beside and renamed into place: a cache folder is complete or absent; of
        # two processes unpacking the same package at once, the second uses the first's
        tmp = None
        try:
            cache.parent.mkdir(parents=True, exist_ok=True)
            check_unpacked_size(pkg.path, [pkg.zf.getinfo(m) for m in members], cache.parent)
            tmp = Path(tempfile.mkdtemp(prefix=f".{cache.name}.", dir=cache.parent))
            for m in members:
                pkg.zf.extract(m, tmp)
            tmp.rename(cache)
        except OSError as e:
            if tmp is not None:
                shutil.rmtree(tmp, ignore_errors=True)
            if not cache.exists():
                raise CosimError(f"{pkg.path}: cannot unpack its FMUs into {cache}: "
                                 f"{e.strerror or e}") from None
    for spec in scenario.components.values():
        spec.fmu = str(cache / spec.fmu)
    if math.isnan(scenario.step):
        scenario.step = _step_from_fmus(pkg, scenario)


def _step_from_fmus(pkg: _Package, scenario: Scenario) -> float:
    from ...errors import FmuLoadError
    from ...fmu_instance import ModelInfo

    steps = []
    for spec in scenario.components.values():
        try:
            exp = ModelInfo(Path(spec.fmu)).md.defaultExperiment
        except FmuLoadError as e:
            pkg.p.add(spec.pos, f"components.{spec.name}: {e}")
            continue
        if exp is not None and exp.stepSize:
            steps.append(float(exp.stepSize))
    if not steps:
        pkg.p.add(pkg.where(SSD_NAME), "no communication step: the package has no "
                                       f"{ANNOTATION_TYPE} annotation and none of its FMUs "
                                       "declares a DefaultExperiment stepSize")
        return 1e-3
    return min(steps)
