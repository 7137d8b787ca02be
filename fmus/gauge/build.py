"""Sources of ``build/fmus/gauge.fmu``: the pulse-echo ultrasonic thickness gauge (README.md)."""

from __future__ import annotations

from pathlib import Path

from fmus.c_slave import discrete_outputs, slave_sources
from fmus.model_description import ModelInterface, ScalarVariable
from fmus.packing import FmuSources

HERE = Path(__file__).resolve().parent

#: longitudinal sound velocities, m/s (Olympus 45MG manual, "Sound velocities in common
#: materials"; Mitech MT180 manual appendix A gives 5740 and 2388)
SOUND_VELOCITY = {"stainless_steel": 5740.0, "pvc": 2395.0}


def gauge_interface() -> ModelInterface:
    P = "parameter"
    variables = [
        ScalarVariable("T_s", P, start=0.001, unit="s",
                       description="sample period; every communication step must be a whole "
                                   "multiple of it"),
        ScalarVariable("sound_velocity", P, start=SOUND_VELOCITY["stainless_steel"], unit="m/s",
                       description="sound velocity the operator sets on the gauge for the "
                                   "material (handbook: stainless steel 347 5740, PVC hard "
                                   "2395); the wall's real velocity may differ"),
        ScalarVariable("velocity_calibration_error", P, start=0.0, unit="1",
                       description="relative error of the velocity setting: the gauge converts "
                                   "with v_cal = sound_velocity * (1 + this)"),
        ScalarVariable("amplitude_min", P, start=0.25, unit="1",
                       description="least back-wall echo amplitude (relative to a square, "
                                   "seated probe) the gauge accepts as an echo (0.25: -12 dB)"),
        ScalarVariable("zero_offset_mm", P, start=0.0, unit="mm",
                       description="probe zero error added to every reading, mm"),
        ScalarVariable("force_min", P, start=5.0, unit="N",
                       description="least normal contact force for a reading"),
        ScalarVariable("force_std_max", P, start=1.5, unit="N",
                       description="largest fluctuation (exponentially weighted standard "
                                   "deviation over about settling_time/3) of the contact force "
                                   "that still counts as steady"),
        ScalarVariable("settling_time", P, start=0.5, unit="s",
                       description="time the contact conditions must hold before a reading"),
        ScalarVariable("tilt_max", P, start=0.1745, unit="rad",
                       description="largest angle between probe axis and surface normal for a "
                                   "reading (default 10 degrees)"),
        ScalarVariable("measurement_interval", P, start=3.0, unit="s",
                       description="least time between two readings (paper, path mode: 3 s)"),
        ScalarVariable("noise_std_mm", P, start=0.01, unit="mm",
                       description="standard deviation of a reading in ideal contact, mm"),
        ScalarVariable("noise_tilt_mm", P, start=0.03, unit="mm",
                       description="extra standard deviation at tilt = tilt_max (linear in the "
                                   "tilt), mm"),
        ScalarVariable("noise_force_mm", P, start=0.03, unit="mm",
                       description="extra standard deviation when the force fluctuation equals "
                                   "force_std_max (linear in the fluctuation), mm"),
        ScalarVariable("resolution_mm", P, start=0.01, unit="mm",
                       description="display resolution: readings are rounded to it, mm"),
        ScalarVariable("seed", P, type="Integer", start=1,
                       description="seed of the reading noise; equal seeds give equal runs"),
        ScalarVariable("contact_normal_force", "input", start=0.0, unit="N",
                       description="normal contact force of the probe on the surface "
                                   "(plant output of the same name; pressing is positive)"),
        ScalarVariable("probe_tilt", "input", start=0.0, unit="rad",
                       description="angle between probe axis and surface normal (plant output)"),
        ScalarVariable("in_contact", "input", start=0.0, unit="1",
                       description="1 when the probe touches the surface, else 0 (plant output)"),
        ScalarVariable("echo_time", "input", start=0.0, unit="s",
                       description="round-trip time of the back-wall echo from the probe face "
                                   "(plant output; 0 = no echo)"),
        ScalarVariable("echo_amplitude", "input", start=0.0, unit="1",
                       description="back-wall echo amplitude relative to a square, seated probe "
                                   "(plant output)"),
        ScalarVariable("thickness_mm", "output", unit="mm",
                       description="last reading, mm (0 before the first)"),
        ScalarVariable("time_of_flight", "output", unit="s",
                       description="round-trip echo time of the last reading (the echo_time "
                                   "it converted)"),
        ScalarVariable("valid", "output", unit="1",
                       description="1 from the sample a reading is taken for as long as the "
                                   "contact stays acceptable (in contact, force >= force_min, "
                                   "|tilt| <= tilt_max, an echo of amplitude >= amplitude_min, "
                                   "steady); else 0"),
        ScalarVariable("new_reading", "output", unit="1",
                       description="1 when the last communication step took a reading, else 0"),
        ScalarVariable("n_valid", "output", unit="1",
                       description="running count of readings taken"),
        ScalarVariable("settled", "output", unit="1",
                       description="1 while the contact has been acceptable for settling_time "
                                   "and the force is steady"),
    ]
    # Outputs change only in fmi2DoStep, from the inputs held during that step: no output
    # depends directly on an input, so ``dependencies`` stays empty.
    return ModelInterface("gauge", "Pulse-echo ultrasonic thickness gauge: reads the wall "
                          "thickness from the plant's back-wall echo when the probe presses steadily, "
                          "squarely and hard enough",
                          discrete_outputs(variables), default_step=0.001)


def fmu_sources(workdir: Path) -> tuple[FmuSources, tuple[str, ...]]:
    return slave_sources(gauge_interface(), HERE / "gauge.c", workdir), ()
