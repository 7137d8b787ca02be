"""The flow FMU's report of its turbulence to the realistic plant: the turbulent part of
v_current_B alone, its standard deviation now, its correlation time and length scale."""

from __future__ import annotations

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

OUT = ["v_current_B[1]", "v_current_B[2]", "v_current_B[3]", "v_turbulence_B[1]",
       "v_turbulence_B[2]", "v_turbulence_B[3]", "turbulence_std", "turbulence_correlation_time",
       "turbulence_length_scale"]


def run(path, n, h=0.01, **params):
    md = read_model_description(str(path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    types = {v.name: v.type for v in md.modelVariables}
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(path)), modelIdentifier="flow",
                    instanceName="flow")
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    for name, value in params.items():
        names = [name] if name in vr else [f"{name}[{i}]" for i in (1, 2, 3)]
        if types[names[0]] == "Integer":
            fmu.setInteger([vr[names[0]]], [int(value)])
            continue
        values = np.broadcast_to(np.asarray(value, float), (len(names),))
        fmu.setReal([vr[x] for x in names], list(values))
    fmu.exitInitializationMode()
    rows = []
    for k in range(n):
        fmu.doStep(k * h, h)
        rows.append(fmu.getReal([vr[x] for x in OUT]))
    fmu.terminate()
    fmu.freeInstance()
    return np.array(rows)


def test_turbulent_part_is_the_current_minus_its_mean_flow(built_fmus):
    """With a ramp and a gust, v_current_B - v_turbulence_B is the same run without turbulence."""
    flow = built_fmus["flow"]
    common = dict(mean_speed=0.5, ramp_time=1.0, gust_amplitude=0.1, gust_period=2.0, seed=3)
    turbulent = run(flow, 300, turbulence_intensity=0.05, turbulence_time_constant=0.5,
                    integral_length_scale=0.25, **common)
    calm = run(flow, 300, **common)
    np.testing.assert_allclose(turbulent[:, 0:3] - turbulent[:, 3:6], calm[:, 0:3], atol=1e-15)
    assert np.abs(turbulent[:, 3:6]).max() > 0.01
    np.testing.assert_allclose(calm[:, 3:6], 0.0)
    t = 0.01 * np.arange(1, 301)
    np.testing.assert_allclose(turbulent[:, 6], 0.05 * np.minimum(1.0, t / 1.0), rtol=1e-12)
    assert turbulent[:, 7].tolist() == [0.5] * 300 and turbulent[:, 8].tolist() == [0.25] * 300


def test_a_negative_length_scale_is_refused(built_fmus):
    from fmpy.fmi1 import FMICallException

    with pytest.raises(FMICallException):
        run(built_fmus["flow"], 1, integral_length_scale=-1.0)
