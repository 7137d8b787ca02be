"""The direct-feedthrough graph of a scenario: the Gauss-Seidel order, and algebraic loops.

There is an edge A -> B for a connection from an output of A into an input of B on which some
output of B depends directly (``ModelStructure/Outputs`` of B's FMU). Gauss-Seidel visits the
components in the topological order of these edges; a cycle is an algebraic loop, which a
fixed-step master cannot solve, so resolution refuses it as a scenario error placed at one
connection on the cycle (:func:`check_algebraic_loops`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from ..errors import ScenarioError
from .model import Connection, located

if TYPE_CHECKING:
    from ..fmu_instance import ModelInfo
    from .model import ResolvedScenario
    from .problems import Problems


def feedthrough_edges(models: dict[str, ModelInfo],
                      connections: list[Connection]) -> dict[str, list[Connection]]:
    """component -> the scalar connections out of it that feed a direct-feedthrough input."""
    edges: dict[str, list[Connection]] = {n: [] for n in models}
    for c in connections:
        if any(c.dst_var in deps for deps in models[c.dst].dependencies.values()):
            edges[c.src].append(c)
    return edges


def _order_or_cycle(models, connections) -> tuple[list[str], list[Connection] | None]:
    """(topological order, None), or (partial order, the connections of one cycle).

    Depth-first over the components in scenario order, so that the order is reproducible."""
    edges = feedthrough_edges(models, connections)
    order: list[str] = []
    state: dict[str, int] = {}  # 1: on the current path, 2: done

    def visit(n: str, path: list[Connection]) -> list[Connection] | None:
        state[n] = 1
        for e in edges[n]:
            m = e.dst
            if state.get(m) == 1:
                start = next((i for i, pe in enumerate(path) if pe.src == m), None)
                return [e] if start is None else path[start:] + [e]
            if state.get(m) is None:
                cycle = visit(m, path + [e])
                if cycle:
                    return cycle
        state[n] = 2
        order.append(n)
        return None

    for n in models:
        if state.get(n) is None:
            cycle = visit(n, [])
            if cycle:
                return order[::-1], cycle
    return order[::-1], None


def loop_message(cycle: list[Connection]) -> str:
    comps: list[str] = []
    for c in cycle:
        if c.src not in comps:
            comps.append(c.src)
    links = "; ".join(f"{c.src}.{c.src_var} -> {c.dst}.{c.dst_var}" for c in cycle)
    return (f"algebraic loop between {', '.join(comps)}: {links} (every output on the cycle "
            "depends directly on the input before it; break it with a component without "
            "direct feedthrough, or use algorithm: jacobi)")


def check_algebraic_loops(models: dict[str, ModelInfo], connections: list[Connection],
                          p: Problems) -> None:
    """One problem, at the first connection of the cycle, if the feedthrough graph has one."""
    _, cycle = _order_or_cycle(models, connections)
    if cycle:
        p.add(cycle[0].pos, loop_message(cycle))


def feedthrough_order(resolved: ResolvedScenario) -> list[str]:
    """Topological order of the components over direct-feedthrough connections (the
    Gauss-Seidel visiting order). A cycle raises :class:`ScenarioError`; resolution has
    already refused it for a Gauss-Seidel scenario."""
    order, cycle = _order_or_cycle(resolved.models, resolved.connections)
    if cycle:
        raise ScenarioError([located(cycle[0].pos, loop_message(cycle))])
    return order
