"""The client side of a study: parse and check the scenario once, hash its FMUs once, check
every swept name and value before any worker starts, and turn points into :class:`RunSpec`s.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass
from pathlib import Path

from ..errors import ScenarioError
from .errors import InputError
from .fmu_shipping import sha256_of
from .worker_run import RunSpec, format_value, sets_of, stop_signals
from .store import run_key


@dataclass
class Prepared:
    path: Path
    variant: str | None
    base_sets: list[str]
    scenario: object  # parsed, the variant applied, no --set yet (applied per run)
    fmus: dict[str, str]  # component -> sha256
    fmu_files: dict[str, Path]  # sha256 -> local file
    scenario_bytes: bytes
    components_doc: dict  # every component's parsed values (covers parameters_file)

    def spec(self, label: str, point: dict, extra_sets: list[str] | None = None,
             stop: str | None = None, keep_files: bool = True) -> RunSpec:
        sets = list(self.base_sets) + list(extra_sets or []) + sets_of(point)
        key = run_key(self.scenario_bytes, self.components_doc, self.fmus, self.variant, sets,
                      extra=f"stop={stop}")
        return RunSpec(key, label, self.scenario, sets, dict(self.fmus), dict(point),
                       keep_files=keep_files, stop=stop)

    def for_variant(self, variant: str | None) -> "Prepared":
        """The same file, FMUs and --set values with another variant (no second build)."""
        from ..scenario import load_scenario

        if variant == self.variant:
            return self
        base = load_scenario(self.path, variant=variant)
        return Prepared(self.path, variant, self.base_sets, base, self.fmus, self.fmu_files,
                        self.scenario_bytes, _components_doc(base))


def prepare(path, variant: str | None = None, sets: list[str] | None = None) -> Prepared:
    """Load and fully resolve the scenario here (building FMUs if needed): a bad scenario
    fails before a cluster starts."""
    from ..scenario import load_scenario, resolve

    path = Path(path)
    base = load_scenario(path, variant=variant)
    checked = load_scenario(path, variant=variant, sets=sets)
    resolve(checked)
    fmus = {n: sha256_of(c.fmu_path) for n, c in checked.components.items()}
    files = {fmus[n]: Path(c.fmu_path) for n, c in checked.components.items()}
    return Prepared(path, variant, list(sets or []), base, fmus, files, path.read_bytes(),
                    _components_doc(base))


def _components_doc(sc) -> dict:
    """Every value the scenario sets (its parameters_files included) and its time grid."""
    doc = {n: [[v.variable, format_value(v.value)] for v in c.values]
           for n, c in sc.components.items()}
    doc["_scenario"] = [sc.stop_time, sc.step, sc.algorithm]
    return doc


def check_points(prep: Prepared, points: list[dict], extra_sets: list[str] | None = None,
                 stop: str | None = None, origins: dict[str, str] | None = None) -> None:
    """Resolve the scenario with each swept key at its smallest and largest number and at each
    distinct other value (lists, booleans), and with the extra sets alone, so a misspelt name
    or a bad value is one line before any run. ``origins``: where each set was written (a
    study file's place), for the error."""
    from ..scenario import apply_sets, resolve

    checks: list[tuple[str, object]] = []
    keys = list(dict.fromkeys(k for p in points for k in p))
    for k in keys:
        values = [p[k] for p in points if k in p]
        numbers = [v for v in values if isinstance(v, (int, float)) and not isinstance(v, bool)]
        if numbers:  # the extremes are what a min/max of the variable can refuse
            checks += [(k, min(numbers)), (k, max(numbers))]
        distinct: dict[str, object] = {}
        for v in values:
            if v not in numbers:
                distinct.setdefault(format_value(v), v)
        checks += [(k, v) for v in distinct.values()]
    if stop:
        sc = copy.deepcopy(prep.scenario)
        for name in stop_signals(stop):
            sc.record_variables.append((name, "--stop"))
        apply_sets(sc, prep.base_sets)
        try:
            resolve(sc, build=False)
        except ScenarioError as e:
            raise InputError(f"--stop {stop}: {e.problems[0]}") from None
    if extra_sets and not checks:
        checks = [(None, None)]  # the extra sets (a case, a seed, a group) on their own
    for k, v in checks:
        sc = copy.deepcopy(prep.scenario)
        item = f"{k}={format_value(v)}" if k is not None else None
        try:
            apply_sets(sc, list(prep.base_sets) + list(extra_sets or []) + ([item] if item else []),
                       origins)
            resolve(sc, build=False)
        except ScenarioError as e:
            msg = e.problems[0]
            raise InputError(msg if item is None or item in msg else f"{item}: {msg}") from None
