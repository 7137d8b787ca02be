"""The peer slave's model: a mass on a spring and damper, pushed by F, held still while
hold != 0; semi-implicit Euler, one update per time resolution step (peer.dcpx)."""

from __future__ import annotations


class MassSpringDamper:
    INPUTS = {"F": 0.0, "hold": 0}
    PARAMETERS = {"m": 1.0, "c": 0.5, "k": 20.0, "x0": 0.1}

    def __init__(self, dt: float, parameters: dict | None = None):
        self.dt = dt
        self.p = {**self.PARAMETERS, **(parameters or {})}
        self.x, self.v, self.n = self.p["x0"], 0.0, 0

    def step(self, inputs: dict, steps: int = 1) -> None:
        """``steps`` resolution steps with the inputs held."""
        m, c, k = self.p["m"], self.p["c"], self.p["k"]
        for _ in range(steps):
            if inputs["hold"]:
                self.v = 0.0
            else:
                self.v += self.dt * (inputs["F"] - c * self.v - k * self.x) / m
                self.x += self.dt * self.v
            self.n += 1

    def outputs(self) -> dict:
        return {"x": self.x, "v": self.v, "n": self.n}


def trajectory(dt: float, parameters: dict, inputs, steps_per_call: int, calls: int) -> list:
    """Outputs at the start and after each of ``calls`` calls of ``steps_per_call`` steps,
    with ``inputs(k)`` the inputs of call k (k = 0: the initial ones, unused by the model)."""
    model = MassSpringDamper(dt, parameters)
    rows = [model.outputs()]
    for k in range(1, calls + 1):
        model.step(inputs(k), steps_per_call)
        rows.append(model.outputs())
    return rows
