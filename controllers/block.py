"""The CasADi discrete-time block that every controller is written as.

A block is one CasADi ``Function``

    x_next, y = f(x, u, p)           (one call = one sample period T_s)

whose named arguments each play a role: a *state* (its next value is one of the function's
outputs), an *input*, a *parameter*, the sample *time* ``t`` or the sample period ``T_s``.
:class:`BlockBuilder` writes such a function from symbolic expressions. Vectors become
``name[1]`` .. ``name[n]``. :mod:`controllers.block_export` turns a block into an FMU.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import casadi as ca
import numpy as np

from fmus.model_description import EnumerationType

#: units of the 6-vectors [linear; angular]: a wrench [force; torque], a twist [velocity;
#: angular velocity] and its rate
WRENCH_UNITS = ["N"] * 3 + ["N.m"] * 3
TWIST_UNITS = ["m/s"] * 3 + ["rad/s"] * 3
TWIST_RATE_UNITS = ["m/s2"] * 3 + ["rad/s2"] * 3

ROLES = ("state", "input", "parameter", "output", "time", "sample_period")
_IDENT = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")


@dataclass
class Port:
    """Metadata of one named argument or result of a block function."""

    name: str
    role: str
    size: int = 1
    start: float | list[float] = 0.0
    unit: str | list[str] | None = None  # one for every element, or a list of one per element
    description: str = ""
    type: str = "Real"  # "Integer" or "Enumeration" only for scalar parameters
    min: int | None = None
    max: int | None = None
    declared_type: EnumerationType | None = None  # the items of an Enumeration
    next_of: str | None = None  # for a state-update result: the state it updates
    specialise: bool = False  # an Enumeration compiled once per item (block_functions)

    def starts(self) -> list[float]:
        s = list(np.ravel(self.start)) if np.ndim(self.start) else [self.start] * self.size
        if len(s) != self.size:
            raise ValueError(f"{self.name}: {len(s)} start values for size {self.size}")
        return [float(v) for v in s]

    def units(self) -> list[str | None]:
        if isinstance(self.unit, (list, tuple)):
            if len(self.unit) != self.size:
                raise ValueError(f"{self.name}: {len(self.unit)} units for size {self.size}")
            return list(self.unit)
        return [self.unit] * self.size

    def scalar_names(self) -> list[str]:
        return [self.name] if self.size == 1 else [f"{self.name}[{i + 1}]" for i in range(self.size)]


@dataclass
class Block:
    """A CasADi block function and the roles of its arguments and results."""

    name: str
    description: str
    function: ca.Function
    ports: list[Port]
    sample_period: float = 1e-3

    def port(self, name: str) -> Port:
        for p in self.ports:
            if p.name == name:
                return p
        raise KeyError(name)


class BlockBuilder:
    """Write a block from symbolic expressions (SX).

    >>> b = BlockBuilder("gain", "y = k u")
    >>> u = b.input("u"); k = b.parameter("k", start=2.0)
    >>> b.output("y", k * u)
    >>> block = b.build()
    """

    def __init__(self, name: str, description: str, sample_period: float = 1e-3):
        if not _IDENT.match(name):
            raise ValueError(f"block name {name!r} must be a C identifier")
        self.name, self.description, self.sample_period = name, description, sample_period
        self._args: list[tuple[Port, ca.SX]] = []
        self._results: list[tuple[Port, ca.SX]] = []
        self._t = None
        self._ts = None

    def _arg(self, port: Port) -> ca.SX:
        sym = ca.SX.sym(port.name, port.size)
        self._args.append((port, sym))
        return sym

    def input(self, name, size=1, start=0.0, unit=None, description=""):
        return self._arg(Port(name, "input", size, start, unit, description))

    def parameter(self, name, size=1, start=0.0, unit=None, description="", type="Real",
                  min=None, max=None):
        return self._arg(Port(name, "parameter", size, start, unit, description, type, min, max))

    def enumeration(self, name: str, declared_type: EnumerationType, start: str,
                    description: str = "", specialise: bool = False) -> ca.SX:
        """A parameter choosing one item of ``declared_type`` (``start``: an item name); in the
        CasADi graph it is the item's integer value. ``specialise``: the FMU holds the block
        compiled once per item and runs the selected one (for a parameter that switches between
        laws, each of which the others would otherwise compute and throw away every sample)."""
        value = declared_type.value_of(start)
        return self._arg(Port(name, "parameter", 1, value, None, description, "Enumeration",
                              declared_type.min, declared_type.max, declared_type=declared_type,
                              specialise=specialise))

    def state(self, name, size=1, start=0.0, unit=None, description=""):
        return self._arg(Port(name, "state", size, start, unit, description))

    @property
    def t(self) -> ca.SX:
        """Time of the current sample, s."""
        if self._t is None:
            self._t = self._arg(Port("t", "time", 1, 0.0, "s", "sample time"))
        return self._t

    @property
    def T_s(self) -> ca.SX:
        """The sample period parameter, s."""
        if self._ts is None:
            self._ts = self._arg(Port("T_s", "sample_period", 1, self.sample_period, "s",
                                      "sample period"))
        return self._ts

    def next(self, state: str, expr) -> None:
        port = next((p for p, _ in self._args if p.name == state and p.role == "state"), None)
        if port is None:
            raise KeyError(f"{state!r} is not a state of {self.name}")
        self._results.append((Port(f"{state}_next", "state", port.size, next_of=state),
                              ca.SX(expr)))

    def output(self, name, expr, unit=None, description=""):
        expr = ca.SX(expr)
        self._results.append((Port(name, "output", expr.numel(), 0.0, unit, description),
                              ca.vec(expr)))

    def build(self) -> Block:
        _ = self.T_s  # every block has a sample period parameter
        names_in = [p.name for p, _ in self._args]
        names_out = [p.name for p, _ in self._results]
        f = ca.Function(self.name, [s for _, s in self._args], [e for _, e in self._results],
                        names_in, names_out)
        ports = [p for p, _ in self._args] + [p for p, _ in self._results]
        return Block(self.name, self.description, f, ports, self.sample_period)
