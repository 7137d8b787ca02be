"""The co-simulation master: connects FMI 2.0 CS FMUs and steps them on a fixed base grid.

Time grid: t_k = k * h_base. Component i communicates every n_i base steps (h_i = n_i h_base);
at t_k the *active* components are those with k mod n_i == 0. Inputs are held between a
component's communication points (zero-order hold).

Algorithms (what an input sees, for a connection y_A -> u_B):

* ``gauss-seidel`` (default). At t_k, the active components are visited in the topological
  order of the direct-feedthrough graph (edge A -> B when an output of A feeds an input of B
  on which some output of B depends directly). Visiting B sets the inputs whose sources were
  already visited, then reads B's outputs, which are therefore the same-instant values
  y_B(t_k) = g(x_B(t_k), u_B(t_k)). Inputs whose sources come later (they cannot change B's
  outputs) are set after the pass. Then every active component steps from t_k to t_k + h_i.
  So a chain of feedthrough blocks adds no delay, and a loop is closed through the component
  without feedthrough (the plant), whose input u(t_k) acts over [t_k, t_k + h): the sampled-data
  closed loop of a discrete controller with a zero-order hold, with no extra delay. A cycle of
  feedthrough is an algebraic loop and is refused, naming its variables.
* ``jacobi``. At t_k every active component's outputs are read first, with the inputs set at
  the previous communication point, then all inputs are set, then all components step. Each
  connection into a feedthrough output therefore adds one communication step of delay: at the
  end of a chain of m feedthrough blocks the signal is m steps late compared to Gauss-Seidel.

The master keeps the algorithm: it sets the run up, initializes the FMUs, advances the
loop from event step to event step and fills RunStats. The other layers of a run:

* cosim/schedule.py: the schedule with named fields (component slots, input runs, the passes
  and steps of every phase of the multirate cycle), built once from the resolved scenario;
* cosim/stepping.py and cosim/kernel.c (through cosim/kernel.py, layout in
  cosim/kernel_layout.py): the two stepping loops over that schedule. The C loop runs unless
  ``use_kernel=False``, a recorded variable must be read from an FMU (a state, an Integer or
  Boolean), ``COSIM_PYTHON_LOOP`` is set or it cannot be compiled here; the Python loop makes
  exactly the same calls in the same order (tested bit-identical);
* cosim/recorder.py: the recording, an observer told each record instant (the C loop writes
  the rows of Real signals itself);
* cosim/events.py: the manipulators: scenario values and events set on the FMUs;
* cosim/execution.py: chunks, progress bar, real-time pacing (between chunks: a paced run
  steps one base step per chunk), the Ctrl-C hook.

Per active component and base step a loop makes one ``fmi2GetReal`` (outputs written
straight into one vector of all outputs), one ``fmi2SetReal`` per run of consecutive source
outputs feeding its inputs (read straight from that vector: a whole-vector connection is one
run) and one ``fmi2DoStep``, through the FMU's C functions with preallocated ctypes buffers and
no per-step allocation, dict or name lookup.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field
from functools import partial

import numpy as np

from . import execution as execution_mod
from .errors import CosimError
from .events import EventQueue, ValueSetter
from .fmu_instance import FmuInstance
from .recorder import Recorder
from .recording import Recording
from .scenario import ResolvedScenario
from .schedule import Schedule, build_schedule, feedthrough_order, visiting_order
from .stepping import PythonLoop, StepFailed, Stepper

__all__ = ["Master", "RunStats", "feedthrough_order"]
log = logging.getLogger("cosim.master")


@dataclass
class RunStats:
    sim_time_s: float = 0.0
    wall_time_s: float = 0.0  # the stepping loop alone
    init_time_s: float = 0.0
    steps: int = 0
    # time charged to each component: from the clock reading before its FMU calls to the one
    # after them, so it includes the master's per-call bookkeeping (a fraction of a us)
    component_time_s: dict[str, float] = field(default_factory=dict)
    component_steps: dict[str, int] = field(default_factory=dict)
    error: str | None = None
    loop: str = "python"  # "C" when cosim/kernel.c stepped the run
    interrupted: bool = False  # stopped by Ctrl-C; the recording holds the rows until then

    def as_dict(self) -> dict:
        rt = self.sim_time_s / self.wall_time_s if self.wall_time_s > 0 else None
        comp_total = sum(self.component_time_s.values())
        return {"sim_time_s": self.sim_time_s, "wall_time_s": self.wall_time_s,
                "real_time_factor": rt, "init_time_s": self.init_time_s, "steps": self.steps,
                "component_time_s": self.component_time_s,
                "component_steps": self.component_steps,
                "master_overhead_s": max(0.0, self.wall_time_s - comp_total),
                "loop": self.loop, "error": self.error, "interrupted": self.interrupted}


@dataclass
class _Run:
    """What ``Master._setup`` builds for one run."""

    schedule: Schedule
    instances: list[FmuInstance]  # in visiting order
    signals: np.ndarray  # every Real output, then the mirrored values
    set_values: ValueSetter
    events: EventQueue
    recorder: Recorder
    acc: list[int]  # ns charged to each component
    python_loop: PythonLoop  # also does the passes at initialization and at the end
    loop: Stepper  # what steps the run: python_loop, or a kernel.Plan (the C loop)
    k_done: int = 0  # base steps completed


class Master:
    """Runs one resolved scenario. ``run()`` returns (Recording, RunStats); on an FMU error the
    recording holds every row up to the failure and ``stats.error`` says what happened.

    ``execution`` (cosim/execution.py) says how the loop is driven: by default it paces to the
    wall clock when the scenario says ``realtime: true`` and shows a bar when ``progress``."""

    def __init__(self, resolved: ResolvedScenario, progress: bool = False,
                 use_kernel: bool = True, execution: execution_mod.Execution | None = None):
        self.resolved = resolved
        self.use_kernel = use_kernel  # the C loop (cosim/kernel.c); False: the Python loop
        self.order = visiting_order(resolved)  # refuses an algebraic loop here
        sc = resolved.scenario
        self.execution = execution or execution_mod.for_scenario(sc.realtime, progress, sc.name)
        self.used_kernel = False  # whether the last run() stepped in C

    # ------------------------------------------------------------------ set-up

    def _setup(self, instances: list[FmuInstance]) -> _Run:
        """Everything a run needs. FMUs are appended to ``instances`` as they are loaded, so
        that the caller closes them whatever fails."""
        r = self.resolved
        schedule = build_schedule(r, self.order)
        for name in self.order:
            instances.append(FmuInstance(r.models[name], name,
                                         logging_on=r.scenario.components[name].logging))
        signals = np.zeros(schedule.n_signals)
        set_values = ValueSetter(dict(zip(self.order, instances)), schedule.mirrored, signals)
        events = EventQueue(r.events, schedule.base, set_values)
        recorder = Recorder(r, schedule, instances, signals)
        acc = [0] * len(instances)
        python_loop = PythonLoop(schedule, instances, signals, recorder.observe,
                                 recorder.every, acc)
        plan = self._kernel_plan(schedule, instances, signals, recorder, acc)
        return _Run(schedule, instances, signals, set_values, events, recorder, acc,
                    python_loop, plan if plan is not None else python_loop)

    def _kernel_plan(self, schedule, instances, signals, recorder: Recorder, acc):
        """The C loop's plan when it can step this run, else None (the Python loop)."""
        rec_slots = recorder.c_fast_path()
        if not self.use_kernel or rec_slots is None:
            return None
        from . import kernel

        if kernel.library() is None:
            return None
        return kernel.Plan(schedule, instances, signals, rec_slots, recorder.every,
                           recorder.recording, acc)

    def _initialize(self, run: _Run) -> None:
        """Values set, initialization mode, outputs at t = 0 passed to the connected inputs."""
        stop = self.resolved.scenario.stop_time
        for name, inst in zip(self.order, run.instances):
            inst.slave.setupExperiment(startTime=0.0, stopTime=stop)
            run.set_values(name, self.resolved.values[name], 0.0)
        for inst in run.instances:
            try:
                inst.slave.enterInitializationMode()
            except Exception as e:
                raise inst.call_failed("fmi2EnterInitializationMode", getattr(e, "status", 3),
                                       0.0) from None
        run.python_loop.passes(0, 0)
        for inst in run.instances:
            try:
                inst.slave.exitInitializationMode()
            except Exception as e:
                raise inst.call_failed("fmi2ExitInitializationMode", getattr(e, "status", 3),
                                       0.0) from None
        run.acc[:] = [0] * len(run.acc)  # component times count the stepping loop only

    # ------------------------------------------------------------------ the algorithm

    def _advance(self, run: _Run, k0: int, k1: int) -> None:
        """Base steps k0 .. k1-1: the loop runs from event step to event step."""
        k = k0
        while k < k1:
            run.events.apply_due(k)
            stop = run.events.next_stop(k, k1)
            run.loop.run(k, stop)
            run.k_done = k = stop

    def _finish(self, run: _Run) -> None:
        """Outputs at the stop time, for the last recorded row."""
        n = run.schedule.n_steps
        run.python_loop.passes(0, n)
        if n % run.recorder.every == 0:
            run.recorder.observe(n, n * run.schedule.base)

    def run(self) -> tuple[Recording | None, RunStats]:
        stats = RunStats()
        t_init = time.perf_counter()
        instances: list[FmuInstance] = []
        run: _Run | None = None
        stepped = False  # whether the loop started (then component times are reported)
        try:
            try:
                run = self._setup(instances)
                self._initialize(run)
                stats.init_time_s = time.perf_counter() - t_init
                self.used_kernel = run.loop is not run.python_loop
                stats.loop = "C" if self.used_kernel else "python"
                stepped = True
                t0 = time.perf_counter()
                try:
                    self.execution.run(partial(self._advance, run), run.schedule.n_steps,
                                       run.schedule.base)
                finally:
                    stats.wall_time_s = time.perf_counter() - t0
                self._finish(run)
            except StepFailed as f:
                run.k_done = f.k
                raise run.instances[f.comp].call_failed(
                    f.call, f.status, f.k * run.schedule.base) from None
        except CosimError as e:  # an FMU call failed, or an FMU could not be loaded
            stats.error = str(e)
            log.error("%s", e)
        except KeyboardInterrupt:  # Ctrl-C: keep what was recorded; the caller decides
            stats.interrupted = True
        finally:
            k_done = run.k_done if run is not None else 0
            stats.steps = k_done
            stats.sim_time_s = k_done * self.resolved.scenario.step
            if stepped:
                for slot in run.schedule.components:
                    stats.component_time_s[slot.name] = float(run.acc[slot.index]) * 1e-9
                    stats.component_steps[slot.name] = k_done // slot.ratio + (
                        1 if k_done % slot.ratio else 0)
            for inst in instances:
                inst.close()
        return (run.recorder.recording if run is not None else None), stats
