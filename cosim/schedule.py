"""The stepping schedule: which component sets which inputs from which outputs, in which order,
in every phase of the multirate cycle. Built once per run from the resolved scenario (no FMU
is loaded for it); the Python loop and the C loop (cosim/stepping/: python_loop.py, and c_loop.c
through c_loop.py) both step from it.

The signal vector (float64) holds every component's Real outputs (component after component,
in visiting order), then a Real copy of every Integer and Boolean output (Booleans as 0.0 and
1.0: what the recording and the Integer -> Real connections read), then one slot per recorded
value that the master sets itself (an unconnected input or a parameter, set by the scenario and
its events), so that the recording reads those like outputs. The discrete signal vector (int32,
FMI 2.0's fmi2Integer and fmi2Boolean) holds each component's Integer outputs, then its Boolean
outputs, as the FMU returned them. Inputs are set straight from these vectors in runs of
consecutive slots of one type: one fmi2SetReal, fmi2SetInteger or fmi2SetBoolean per run.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .errors import SimulationError
from .scenario import ResolvedScenario
from .scenario.graph import feedthrough_order

MAX_CYCLE = 100_000  # base steps after which the components' step ratios repeat


KINDS = ("Real", "Integer", "Boolean")  # an input run's type; its index is KRun.kind in C


@dataclass(frozen=True)
class InputRun:
    """One fmi2Set<kind>: the inputs ``vrs`` read from the consecutive slots from
    ``first_slot`` of the signal vector (Real) or of the discrete signal vector (Integer,
    Boolean)."""

    first_slot: int
    vrs: tuple[int, ...]
    kind: str = "Real"


@dataclass(frozen=True)
class ComponentSlot:
    """One component's place in the schedule."""

    index: int  # position in the visiting order
    name: str
    ratio: int  # communicates every `ratio` base steps
    h: float  # communication step, s
    out_names: tuple[str, ...]  # its Real outputs
    out_vrs: tuple[int, ...]
    out_offset: int  # slot of its first Real output in the signal vector
    early: tuple[InputRun, ...]  # set in pass 1, just before its outputs are read
    late: tuple[InputRun, ...]  # set in pass 2, once every active component's outputs are read
    int_names: tuple[str, ...] = ()  # its Integer outputs (Enumerations included)
    int_vrs: tuple[int, ...] = ()
    bool_names: tuple[str, ...] = ()  # its Boolean outputs
    bool_vrs: tuple[int, ...] = ()
    discrete_offset: int = 0  # slot of its first Integer output in the discrete vector
    copy_offset: int = 0  # slot of the Real copy of its first Integer output

    @property
    def n_discrete(self) -> int:
        return len(self.int_vrs) + len(self.bool_vrs)


@dataclass(frozen=True)
class Phase:
    """Base step k with k mod L == this phase: component indices, in visiting order."""

    pass1: tuple[int, ...]  # set early inputs, read outputs
    pass2: tuple[int, ...]  # set late inputs
    step: tuple[int, ...]  # fmi2DoStep


@dataclass(frozen=True)
class Schedule:
    algorithm: str
    base: float  # base step, s
    n_steps: int
    components: tuple[ComponentSlot, ...]
    phases: tuple[Phase, ...]  # the cycle of L = len(phases) base steps
    n_signals: int  # length of the signal vector (at least 1)
    # (component, variable) -> slot: every Real output, every mirrored value, and each
    # recorded input fed every base step from one output (the slot of that output)
    signal_slots: dict[tuple[str, str], int]
    # recorded values the master sets: it writes their slot whenever it sets them
    mirrored: dict[tuple[str, str], int]
    n_discrete: int = 1  # length of the discrete signal vector (at least 1)

    @property
    def cycle(self) -> int:
        return len(self.phases)


def visiting_order(resolved: ResolvedScenario) -> list[str]:
    """Gauss-Seidel: the feedthrough order (refuses algebraic loops); Jacobi: as declared."""
    if resolved.scenario.algorithm == "gauss-seidel":
        return feedthrough_order(resolved)
    return list(resolved.models)


def _input_runs(pairs: list[tuple[str, int, int]]) -> tuple[InputRun, ...]:
    """(kind, source slot, input vr) triples as runs of consecutive source slots of one kind
    (Real runs first: a Real-only schedule is as before)."""
    pairs = sorted(pairs, key=lambda p: (KINDS.index(p[0]), p[1], p[2]))
    runs, start = [], 0
    for j in range(1, len(pairs) + 1):
        if j == len(pairs) or pairs[j][0] != pairs[j - 1][0] or \
                pairs[j][1] != pairs[j - 1][1] + 1:
            seg = pairs[start:j]
            runs.append(InputRun(seg[0][1], tuple(vr for _, _, vr in seg), seg[0][0]))
            start = j
    return tuple(runs)


def _outputs_of_type(info, type_: str) -> tuple[str, ...]:
    return tuple(n for n in info.names("output") if info.variables[n].type == type_)


def build_schedule(resolved: ResolvedScenario, order: list[str]) -> Schedule:
    """The schedule of ``resolved`` visiting components in ``order``."""
    sc = resolved.scenario
    models = resolved.models
    out_names = {name: _outputs_of_type(models[name], "Real") for name in order}
    int_names = {name: _outputs_of_type(models[name], "Integer") for name in order}
    bool_names = {name: _outputs_of_type(models[name], "Boolean") for name in order}
    offsets: dict[str, int] = {}
    total = 0
    for name in order:
        offsets[name] = total
        total += len(out_names[name])
    # the Real copies of the Integer and Boolean outputs follow the Real outputs
    discrete_offsets: dict[str, int] = {}
    copy_offsets: dict[str, int] = {}
    n_discrete = 0
    for name in order:
        discrete_offsets[name] = n_discrete
        copy_offsets[name] = total + n_discrete
        n_discrete += len(int_names[name]) + len(bool_names[name])
    total += n_discrete

    # (component, output) -> slot: Real outputs and the copies in the signal vector, and the
    # Integer and Boolean outputs in the discrete vector
    real_slot: dict[tuple[str, str], int] = {}
    discrete_slot: dict[tuple[str, str], int] = {}
    for name in order:
        for j, n in enumerate(out_names[name]):
            real_slot[(name, n)] = offsets[name] + j
        for j, n in enumerate(int_names[name] + bool_names[name]):
            real_slot[(name, n)] = copy_offsets[name] + j
            discrete_slot[(name, n)] = discrete_offsets[name] + j

    connected = {(k.dst, k.dst_var): k for k in resolved.connections}
    mirrored: dict[tuple[str, str], int] = {}
    aliases: dict[tuple[str, str], tuple[str, str]] = {}
    for comp, var in resolved.record:
        vi = models[comp].variables[var]
        if vi.type not in KINDS or vi.causality not in ("input", "parameter"):
            continue
        if (comp, var) in connected:
            if resolved.ratios[comp] == 1:  # then the input equals its source at every step
                k = connected[(comp, var)]
                aliases[(comp, var)] = (k.src, k.src_var)
        else:
            mirrored[(comp, var)] = total + len(mirrored)
    slots = dict(mirrored)
    slots.update(real_slot)
    for key, src in aliases.items():
        slots[key] = slots[src]

    pos = {name: i for i, name in enumerate(order)}
    components = []
    for i, name in enumerate(order):
        info = models[name]
        conns = [k for k in resolved.connections if k.dst == name]
        if sc.algorithm == "gauss-seidel":
            early = [k for k in conns if pos[k.src] < i]
            late = [k for k in conns if pos[k.src] >= i]
        else:
            early, late = [], conns

        def source(k):
            """(kind, slot) an input is set from: an Integer or Boolean input from the
            discrete vector, a Real one from the signal vector (an Integer source through its
            Real copy: the widening)."""
            kind = info.variables[k.dst_var].type
            if kind == "Real":
                return kind, real_slot[(k.src, k.src_var)]
            return kind, discrete_slot[(k.src, k.src_var)]

        def runs(ks):
            return _input_runs([(*source(k), info.variables[k.dst_var].vr) for k in ks])

        components.append(ComponentSlot(
            i, name, resolved.ratios[name], resolved.steps[name], out_names[name],
            tuple(info.variables[n].vr for n in out_names[name]), offsets[name],
            runs(early), runs(late), int_names[name],
            tuple(info.variables[n].vr for n in int_names[name]), bool_names[name],
            tuple(info.variables[n].vr for n in bool_names[name]), discrete_offsets[name],
            copy_offsets[name]))

    ratios = [c.ratio for c in components]
    cycle = math.lcm(*ratios) if ratios else 1
    if cycle > MAX_CYCLE:
        raise SimulationError(f"the components' step ratios {sorted(set(ratios))} repeat "
                              f"only every {cycle} base steps; choose commensurate steps")
    phases = []
    for ph in range(cycle):
        active = tuple(c.index for c in components if ph % c.ratio == 0)
        phases.append(Phase(active, tuple(i for i in active if components[i].late), active))
    return Schedule(sc.algorithm, sc.step, int(round(sc.stop_time / sc.step)),
                    tuple(components), tuple(phases), max(total + len(mirrored), 1), slots,
                    mirrored, max(n_discrete, 1))
