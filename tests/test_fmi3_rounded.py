"""A named conversion on a connection, ``a.y -> b.u (rounded)``: a float into an FMI 3.0
Float32 at its nearest value, in both loops and through SSP; refused where it does not apply,
suggested where it would help."""

from __future__ import annotations

import numpy as np
import pytest

from cosim.errors import ScenarioError
from cosim.master import Master
from cosim.scenario import load_scenario, resolve
from cosim_helpers import write_scenario
from fmi3_fmus import TYPES3_INPUTS


def rounded_scenario(tmp_path, fmi3_fmus, test_fmus, suffix=" (rounded)"):
    lines = ["stop_time: 0.3", "step: 0.1", "components:",
             f"  f: {{fmu: {test_fmus['typed']}, parameters: {{x_in: 0.1, n_in: 0, mode_in: 1, "
             "b_in: false, tag: ''}}",
             f"  t: {{fmu: {fmi3_fmus['types3']}, parameters: "
             + "{" + ", ".join(f"{k}: {v}" for k, v in TYPES3_INPUTS.items()
                               if k != "u_Float32") + "}}",
             "connections:", f"  - f.y -> t.u_Float32{suffix}"]
    return write_scenario(tmp_path, "\n".join(lines) + "\n")


@pytest.mark.parametrize("use_c_loop", [True, False], ids=["C", "python"])
def test_a_connection_named_rounded_sets_the_nearest_float32(tmp_path, fmi3_fmus, test_fmus,
                                                             use_c_loop):
    path = rounded_scenario(tmp_path, fmi3_fmus, test_fmus)
    rec, stats = Master(resolve(load_scenario(path)), use_c_loop=use_c_loop).run()
    assert stats.error is None, stats.error
    y = rec["f.y"]  # typed: 2 x_in + ... = 10.2 (mode 1), not a Float32
    assert y[0] == 10.2
    np.testing.assert_array_equal(rec["t.y_Float32"], np.float32(y).astype(float))
    assert rec["t.y_Float32"][0] != y[0]


def test_rounded_is_named_where_it_would_help_and_refused_where_it_does_not_apply(
        tmp_path, fmi3_fmus, test_fmus):
    path = rounded_scenario(tmp_path, fmi3_fmus, test_fmus, suffix="")
    with pytest.raises(ScenarioError) as e:
        resolve(load_scenario(path))
    assert "f.y is Float64 but t.u_Float32 is Float32: Float64 -> Float32 does not keep every " \
           "value exactly (a connection may widen an integer, or an integer into a float that " \
           "holds it, or Float32 -> Float64, or name a conversion: '-> ... (rounded)')" \
           in str(e.value)
    path = rounded_scenario(tmp_path, fmi3_fmus, test_fmus, suffix=" (truncated)")
    with pytest.raises(ScenarioError) as e:
        load_scenario(path)
    assert str(e.value).endswith("connections[0]: unknown conversion 'truncated'; expected one "
                                 "of rounded")
    assert str(e.value).startswith(f"{path}:7:")
    text = path.read_text().replace("f.y -> t.u_Float32 (truncated)",
                                    "t.y_Int64 -> t.u_Float32 (rounded)")
    path.write_text(text)
    with pytest.raises(ScenarioError) as e:
        resolve(load_scenario(path))
    assert "t.y_Int64 -> t.u_Float32 (rounded): rounding applies from a float to a Float32, " \
           "not Int64 -> Float32" in str(e.value)


def test_a_rounded_connection_survives_an_ssp_round_trip(tmp_path, fmi3_fmus, test_fmus):
    from cosim.cli import main

    path = rounded_scenario(tmp_path, fmi3_fmus, test_fmus)
    ssp = tmp_path / "r.ssp"
    assert main(["export", str(path), "--ssp", str(ssp)]) == 0
    a, _ = Master(resolve(load_scenario(path))).run()
    b, stats = Master(resolve(load_scenario(ssp))).run()
    assert stats.error is None, stats.error
    np.testing.assert_array_equal(a.data[:a.rows], b.data[:b.rows])
