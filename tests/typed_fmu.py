"""A test FMU with ports of every FMI 2.0 type (C source: tests/fmus/typed_ports.c), built with
the project's toolchain into a test folder."""

from __future__ import annotations

from pathlib import Path

from fmus.model_description import ModelInterface, ScalarVariable
from fmus.packing import FmuSources, pack_fmu

SOURCE = Path(__file__).resolve().parent / "fmus" / "typed_ports.c"


def typed_ports_interface(string_input: bool = True) -> ModelInterface:
    """The FMU's interface; without ``string_input`` it has no String input, which a run needs
    until the master sets String values."""
    # value references per type follow this order; typed_ports.c's enums match it
    V = ScalarVariable
    variables = [
        V("rate", "parameter", start=0.5, unit="m/s", description="dh/dt"),
        V("u", "input", start=0.0, unit="m", description="unused Real input"),
        V("h", "output", start=1.0, initial="exact", unit="m",
          description="a state output: start value settable before initialisation"),
        V("y", "output", unit="m", description="2 h (calculated)"),
        V("mode", "parameter", type="Integer", start=1),
        V("k_in", "input", type="Integer", start=0),
        V("count", "output", type="Integer", description="steps taken"),
        V("b_in", "input", type="Boolean", start=False),
        V("flag", "output", type="Boolean", description="count is odd"),
        V("label", "parameter", type="String", start="typed"),
        V("name_out", "output", type="String", description="the label"),
    ] + ([V("s_in", "input", type="String", start="")] if string_input else [])
    return ModelInterface("typed_ports", "test FMU: one port of each FMI 2.0 type", variables,
                          default_step=0.001)


def build_typed_ports(folder: Path, string_input: bool = True) -> Path:
    return pack_fmu(FmuSources(typed_ports_interface(string_input), [SOURCE]),
                    Path(folder) / "typed_ports.fmu")
