"""Sources of ``build/fmus/flow.fmu``: the water-current disturbance (see README.md here).

The C side (config header, include folders) is shared with the gauge in fmus/c_slave.py.
"""

from __future__ import annotations

from pathlib import Path

from fmus.c_slave import discrete_outputs, slave_sources
from fmus.model_description import ModelInterface, ScalarVariable, vector
from fmus.packing import FmuSources
from fmus.paths import project_root

HERE = Path(__file__).resolve().parent

#: the sample series shipped in the FMU's resources/ (a relative series_file is looked up there
#: first), so ``series_file = "flow_series.csv"`` works in any importer
SAMPLE_SERIES = "flow_series.csv"


def flow_interface() -> ModelInterface:
    P = "parameter"
    variables = [
        ScalarVariable("T_s", P, start=0.01, unit="s",
                       description="sample period; every communication step must be a whole "
                                   "multiple of it"),
        ScalarVariable("mean_speed", P, start=0.0, unit="m/s",
                       description="mean current speed along direction_B (ignored when "
                                   "series_file is set)"),
        *vector("direction_B", 3, P, start=[0.0, -1.0, 0.0], unit="1",
                description="direction of the mean current in the base frame {B} (z up); "
                            "normalised by the FMU, must not be zero; default -y as in the "
                            "paper's Fig. 10"),
        ScalarVariable("ramp_time", P, start=0.0, unit="s",
                       description="the whole current rises linearly from 0 at the start time "
                                   "to full strength after ramp_time (0: no ramp)"),
        ScalarVariable("step_time", P, start=-1.0, unit="s",
                       description="from this time on the mean speed is step_speed; negative: "
                                   "no step"),
        ScalarVariable("step_speed", P, start=0.0, unit="m/s",
                       description="mean speed after step_time"),
        ScalarVariable("gust_amplitude", P, start=0.0, unit="m/s",
                       description="amplitude of a sinusoidal gust along direction_B"),
        ScalarVariable("gust_period", P, start=10.0, unit="s",
                       description="period of the sinusoidal gust (> 0)"),
        ScalarVariable("turbulence_intensity", P, start=0.0, unit="m/s",
                       description="standard deviation of the Gauss-Markov turbulence on each "
                                   "axis of {B} (0: none)"),
        ScalarVariable("turbulence_time_constant", P, start=1.0, unit="s",
                       description="correlation time of the Gauss-Markov turbulence (> 0)"),
        ScalarVariable("integral_length_scale", P, start=0.0, unit="m",
                       description="integral length scale L of the turbulence: over a distance "
                                   "r its correlation falls as exp(-r / L); reported to the "
                                   "plant, which decorrelates its bodies from the probe with it "
                                   "(0: the whole arm sees one turbulence)"),
        ScalarVariable("seed", P, type="Integer", start=1,
                       description="seed of the turbulence; equal seeds give equal runs"),
        ScalarVariable("series_file", P, type="String", start="",
                       description="CSV of a measured current: t[s],speed[m/s] (along "
                                   "direction_B) or t[s],vx,vy,vz [m/s in {B}]; linear "
                                   "interpolation, held beyond its ends; relative paths are "
                                   "looked up in the FMU resources folder, then the working "
                                   "folder; empty: no series"),
        *vector("v_current_B", 3, "output", unit="m/s",
                description="water current velocity in the base frame {B}"),
        *vector("v_turbulence_B", 3, "output", unit="m/s",
                description="the turbulent part of v_current_B (the ramped Gauss-Markov "
                            "process), in {B}"),
        ScalarVariable("turbulence_std", "output", unit="m/s",
                       description="standard deviation of the turbulence per axis now (the "
                                   "ramp times turbulence_intensity)"),
        ScalarVariable("turbulence_correlation_time", "output", unit="s",
                       description="correlation time of the turbulence "
                                   "(turbulence_time_constant)"),
        ScalarVariable("turbulence_length_scale", "output", unit="m",
                       description="integral length scale of the turbulence "
                                   "(integral_length_scale)"),
    ]
    return ModelInterface("flow", "Water-current disturbance: mean flow, ramp, step, gusts, "
                          "Gauss-Markov turbulence or a measured series",
                          discrete_outputs(variables), default_step=0.01)


def fmu_sources(workdir: Path) -> tuple[FmuSources, tuple[str, ...]]:
    sample = project_root() / "scenarios" / "examples" / SAMPLE_SERIES
    resources = {SAMPLE_SERIES: sample} if sample.exists() else {}
    return slave_sources(flow_interface(), HERE / "flow.c", workdir, resources), ()
