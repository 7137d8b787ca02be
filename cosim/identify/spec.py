"""Identification files (``cosim identify SPEC``): which FMU, how it is configured, which log
columns reach which of its inputs, which of its outputs were measured and how noisy, which
parameters to fit within which bounds, and which logs to fit and to validate on. Paths are
relative to the file. Every bad entry is one 'file:line:col: what' line (InputError).

    scenario: ../scenarios/identification/excitation.yaml   # the FMU and its configuration
    component: plant                                          # (or fmu: + parameters: + step:)
    inputs:            # FMU input (a vector name or one element) <- log column, or a number
      q_ref: exc.q_ref
      tau: 0.0
    measured:          # FMU output <- log column, with the noise std in the output's unit
      q: {column: plant.q, noise: 1.2e-5}
    fit:               # label -> a scale on FMU variables, or one FMU variable's value
      mass: {scale: [arm_mass_scale], bounds: [0.5, 2.0]}
      command_delay: {variable: command_delay, bounds: [0.0, 0.005], grid: 0.001}
    logs: [fit/recording.npz]          # fitted on
    validate: [heldout/recording.npz]  # predicted, never fitted on
    global_start: {trials: 12, seed: 0}   # Optuna CMA-ES before the least squares (optional)
    skip: 0.5          # s at the start of each log left out of the residuals (optional)
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from ..studies.errors import InputError

KEYS = {"scenario", "component", "variant", "fmu", "parameters", "step", "inputs", "measured",
        "fit", "logs", "validate", "global_start", "skip", "description", "workers"}
FIT_KEYS = {"scale", "variable", "bounds", "grid", "start"}


@dataclass
class Measured:
    output: str        # FMU output (vector base name or element)
    column: str        # log column (same shape)
    noise: float | None  # std in the output's unit; None: estimated from the log


@dataclass
class FitParam:
    label: str
    targets: list[str]       # FMU variables (vector base names or elements)
    scale: bool              # True: the value multiplies the targets' nominal values
    low: float
    high: float
    grid: float | None = None  # a discrete parameter: values low, low + grid, ..., high
    start: float | None = None
    where: str = ""


@dataclass
class IdentifySpec:
    file: Path
    fmu: str                       # project FMU name or path
    values: dict[str, object]      # the FMU's configuration (scalar names -> values)
    step: float                    # communication step of the log, s
    inputs: dict[str, object]      # FMU input -> log column name or a number
    measured: list[Measured]
    params: list[FitParam]
    logs: list[Path]
    validate: list[Path] = field(default_factory=list)
    trials: int = 0                # CMA-ES trials of the global start (0: none)
    seed: int = 0
    skip: float = 0.0
    workers: int | None = None
    component: str | None = None   # the scenario's component (its --set prefix), if any
    where: dict[str, str] = field(default_factory=dict)


def _need(doc, key: str, kind, what: str):
    if key not in doc:
        raise InputError(f"{doc.pos}: missing '{key}' ({what})")
    v = doc[key]
    if not isinstance(v, kind):
        raise InputError(f"{doc.pos_of(key)}: '{key}' must be {what}")
    return v


def _number(doc, key, what, positive=False):
    v = doc[key]
    if isinstance(v, bool) or not isinstance(v, (int, float)) or (positive and not v > 0):
        raise InputError(f"{doc.pos_of(key)}: '{key}' must be {what}, found {v!r}")
    return float(v)


def _paths(doc, key: str, base: Path) -> list[Path]:
    from ..scenario.yamlpos import PosList

    if key not in doc:
        return []
    v = doc[key]
    if isinstance(v, str):
        v = [v]
        positions = [doc.pos_of(key)]
    elif isinstance(v, PosList):
        positions = v.item_pos
    else:
        raise InputError(f"{doc.pos_of(key)}: '{key}' must be a log path or a list of them")
    out = []
    for p, pos in zip(v, positions):
        if not isinstance(p, str):
            raise InputError(f"{pos}: expected a path of a recording (.npz or .csv)")
        path = (base / p).resolve()
        if not path.is_file():
            raise InputError(f"{pos}: log {p} not found (expected recording.npz or a CSV)")
        out.append(path)
    return out


def _configuration(doc, base: Path) -> tuple[str, dict, float]:
    """(FMU, its values, step) from a scenario's component, or given directly."""
    if "scenario" in doc:
        from ..errors import ScenarioError
        from ..scenario import load_scenario, resolve

        comp = _need(doc, "component", str, "the scenario's component to identify")
        path = (base / str(doc["scenario"])).resolve()
        try:
            sc = load_scenario(path, variant=doc.get("variant"))
            res = resolve(sc)
        except ScenarioError as e:
            raise InputError(f"{doc.pos_of('scenario')}: scenario {doc['scenario']}: "
                             f"{e.problems[0]}") from None
        if comp not in sc.components:
            raise InputError(f"{doc.pos_of('component')}: the scenario has no component "
                             f"{comp!r} (it has {', '.join(sc.components)})")
        c = sc.components[comp]
        return str(c.fmu_path), dict(res.values[comp]), float(c.step or sc.step)
    fmu = _need(doc, "fmu", str, "a project FMU name or an .fmu path")
    if fmu.endswith(".fmu"):
        fmu = str((base / fmu).resolve())
    values = doc.get("parameters", {})
    if not isinstance(values, dict):
        raise InputError(f"{doc.pos_of('parameters')}: 'parameters' must map names to values")
    if "step" not in doc:
        raise InputError(f"{doc.pos}: missing 'step' (the log's communication step, s)")
    return fmu, dict(values), _number(doc, "step", "a positive step in s", positive=True)


def _fit_param(label, entry, pos) -> FitParam:
    from ..scenario.yamlpos import PosDict

    if not isinstance(entry, PosDict):
        raise InputError(f"{pos}: fit '{label}' must be a mapping: {{scale: [VARIABLES], "
                         "bounds: [LOW, HIGH]}} or {variable: NAME}")
    unknown = set(entry) - FIT_KEYS
    if unknown:
        k = sorted(unknown)[0]
        raise InputError(f"{entry.key_pos(k)}: unknown key {k!r} in fit '{label}' (expected "
                         f"{', '.join(sorted(FIT_KEYS))})")
    if ("scale" in entry) == ("variable" in entry):
        raise InputError(f"{entry.pos}: fit '{label}' needs one of 'scale' (a list of FMU "
                         "variables it multiplies) or 'variable' (one FMU variable)")
    scale = "scale" in entry
    targets = entry["scale"] if scale else [entry["variable"]]
    if isinstance(targets, str):
        targets = [targets]
    if not targets or not all(isinstance(t, str) for t in targets):
        raise InputError(f"{entry.pos_of('scale' if scale else 'variable')}: expected FMU "
                         "variable names")
    low = high = None
    if "bounds" in entry:
        b = entry["bounds"]
        if not (isinstance(b, list) and len(b) == 2 and
                all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in b) and
                b[0] < b[1]):
            raise InputError(f"{entry.pos_of('bounds')}: bounds must be [LOW, HIGH] numbers, "
                             "LOW < HIGH")
        low, high = float(b[0]), float(b[1])
    grid = _number(entry, "grid", "a positive spacing", positive=True) if "grid" in entry \
        else None
    start = _number(entry, "start", "a number") if "start" in entry else None
    return FitParam(label, list(targets), scale, low, high, grid, start, str(entry.pos))


def load_spec(path) -> IdentifySpec:
    from ..scenario.yamlpos import PosDict, load_mapping

    path = Path(path)
    doc = load_mapping(path, "identification", InputError)
    for k in doc:
        if k not in KEYS:
            raise InputError(f"{doc.key_pos(k)}: unknown key {k!r} (expected "
                             f"{', '.join(sorted(KEYS))})")
    base = path.resolve().parent
    fmu, values, step = _configuration(doc, base)
    inputs = _need(doc, "inputs", PosDict, "a mapping FMU input -> log column or number")
    for k, v in inputs.items():
        if isinstance(v, bool) or not isinstance(v, (str, int, float)):
            raise InputError(f"{inputs.pos_of(k)}: input {k}: expected a log column or a number")
    measured_doc = _need(doc, "measured", PosDict, "a mapping FMU output -> {column, noise}")
    measured = []
    for out, m in measured_doc.items():
        if isinstance(m, str):
            measured.append(Measured(out, m, None))
            continue
        if not isinstance(m, PosDict) or "column" not in m or set(m) - {"column", "noise"}:
            raise InputError(f"{measured_doc.pos_of(out)}: measured {out}: expected a column "
                             "name or {column: NAME, noise: STD}")
        noise = _number(m, "noise", "a positive std", positive=True) if "noise" in m else None
        measured.append(Measured(out, str(m["column"]), noise))
    fit_doc = _need(doc, "fit", PosDict, "a mapping label -> parameter to fit")
    params = [_fit_param(k, v, fit_doc.pos_of(k)) for k, v in fit_doc.items()]
    logs = _paths(doc, "logs", base)
    if not logs:
        raise InputError(f"{doc.pos}: missing 'logs' (the recordings to fit on)")
    spec = IdentifySpec(path, fmu, values, step, dict(inputs), measured, params, logs,
                        _paths(doc, "validate", base))
    if "global_start" in doc:
        g = doc["global_start"]
        if not isinstance(g, PosDict) or set(g) - {"trials", "seed"}:
            raise InputError(f"{doc.pos_of('global_start')}: global_start: expected "
                             "{trials: N, seed: S}")
        spec.trials = int(_number(g, "trials", "a whole number of trials", positive=True)) \
            if "trials" in g else 12
        spec.seed = int(_number(g, "seed", "a whole number")) if "seed" in g else 0
    if "skip" in doc:
        spec.skip = _number(doc, "skip", "a time in s")
    if "workers" in doc:
        spec.workers = int(_number(doc, "workers", "a number of workers", positive=True))
    spec.component = doc.get("component") if "scenario" in doc else None
    spec.where = {k: str(doc.pos_of(k)) for k in doc}
    spec.where.update({f"fit.{k}": str(fit_doc.pos_of(k)) for k in fit_doc})
    spec.where.update({f"inputs.{k}": str(inputs.pos_of(k)) for k in inputs})
    spec.where.update({f"measured.{k}": str(measured_doc.pos_of(k)) for k in measured_doc})
    return spec
