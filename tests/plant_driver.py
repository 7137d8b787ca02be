"""plant.fmu for the plant's tests: the project's one FMU driver (fmu_driver.FmuDriver) with
keyword values, inputs given to each step, and a test controller that presses the probe on the
pipe through J^T."""

from __future__ import annotations

import mujoco
import numpy as np

from fmu_driver import FmuDriver
from fmus.plant import model as pm
from fmus.plant.realism_variables import CONTACT_TERMS, DRIVE_MODES, PRESETS, SERVO_TERMS, TERMS

NOISE_OFF = {"ft_noise_std": [0.0] * 6, "ft_bias_S": [0.0] * 6, "ft_drift_rate": [0.0] * 6}
#: every realism term off; the drives apply the command (CST: no velocity or position loop)
ALL_TERMS_OFF = {**{name: False for name in (*TERMS, *SERVO_TERMS, *CONTACT_TERMS)},
                 "drive_mode": DRIVE_MODES["torque"]}


def same_mujoco(reference_version) -> None:
    """Bit-identical references need the MuJoCo they were made with. MuJoCo is pinned
    (pyproject.toml), so another version is a failure, not a reason to skip: move the pin
    together with the references (tests/data/make_*_reference.py)."""
    assert str(reference_version) == mujoco.__version__, (
        f"reference made with mujoco {reference_version}, this is {mujoco.__version__}: "
        "install the pinned MuJoCo, or remake the references with the new pin")


def only(*terms: str, preset: str = "realistic") -> dict:
    """A realistic preset with just these realism terms on (and the drives in torque mode)."""
    return {"preset": PRESETS[preset], **ALL_TERMS_OFF, **{t: True for t in terms}}


class Plant(FmuDriver):
    """An initialised plant instance; ``messages``: a list that collects its whole log."""

    def __init__(self, path, messages: list | None = None, **params):
        super().__init__(path, params, name="plant", logging_on=messages is not None,
                         min_status=0 if messages is not None else None, messages=messages)

    def set(self, name: str | None = None, value=None, **values) -> None:
        """``set(name, value)`` as FmuDriver, or ``set(brake=False, tau=...)``."""
        if name is not None:
            super().set(name, value)
        self.set_many(values)

    def step(self, h: float = 0.001, **inputs) -> None:
        self.set_many(inputs)
        super().step(h)


def press_controller(m, d, x_ref, f_press):
    """Joint torques: static hold + J^T (stiff lateral/orientation hold, force -f_press along
    z_B, damping) at the state (q, qd)."""
    t = m.site(pm.TOOL_SITE).id
    jp, jr = np.zeros((3, 6)), np.zeros((3, 6))

    def tau(q, qd):
        hold = pm.static_hold_torque(q, model=m, data=d)
        d.qpos[:], d.qvel[:] = q, qd
        mujoco.mj_kinematics(m, d)
        mujoco.mj_jacSite(m, d, jp, jr, t)
        x, Rt = d.site_xpos[t], d.site_xmat[t].reshape(3, 3)
        v, w = jp @ qd, jr @ qd
        f = np.array([2000.0 * (x_ref[0] - x[0]) - 80.0 * v[0],
                      2000.0 * (x_ref[1] - x[1]) - 80.0 * v[1],
                      -f_press - 80.0 * v[2]])
        z_err = np.cross(Rt[:, 2], [0.0, 0.0, -1.0])  # turn z_T towards -z_B
        x_err = np.cross(Rt[:, 0], [-1.0, 0.0, 0.0]) * 0.5
        torque = 40.0 * (z_err + x_err) - 2.0 * w
        return hold + jp.T @ f + jr.T @ torque

    return tau
