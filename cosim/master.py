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
* cosim/stepping/: the two stepping loops over that schedule, python_loop.py and c_loop.c
  (built and laid out by c_loop.py, its structs in c_loop_layout.py). The C loop runs unless
  ``use_c_loop=False``, a recorded variable must be read from an FMU (a state or another
  local), ``COSIM_PYTHON_LOOP`` is set or it cannot be compiled here; the Python loop makes
  exactly the same calls in the same order (tested bit-identical). Both move Real, Integer
  (Enumerations included) and Boolean values, and widen Integer outputs to Real inputs;
* cosim/recording_observer.py: the recording, an observer told each record instant (the C
  loop writes the rows of Real signals itself);
* cosim/stop.py: conditions that end a run early, an observer told after each stretch of base
  steps (``StepObserver``: at most ``max_steps`` at a time) that ends the run by raising
  ``RunEnded``;
* cosim/events.py: the manipulators: scenario values and events set on the FMUs;
* cosim/pacing.py: chunks, progress bar, real-time pacing (between chunks: a paced run
  steps one base step per chunk), the Ctrl-C hook;
* cosim/fmu_instance.py and cosim/lifecycle.py: each FMU instance and its place in the FMI 2.0
  state machine, which decides what is called on it after a failure; cosim/pool.py: instances
  kept for the next run (fmi2Reset instead of a new instantiation);
* a chunk observer (``Master(observer=...)``, cosim/run_files.py): it may give the recording a
  file to live in (``recording_file``), is told the recording when the loop starts, and is
  called between chunks of about ``observer.chunk_wall_s`` of wall time each (it may end the
  run with KeyboardInterrupt, when a signal was deferred).

How a run ends (``RunStats.ended_by``, ``error``):

* at the stop time: ``ended_by`` None, ``error`` None;
* a component's fmi2DoStep returns fmi2Discard and fmi2GetBooleanStatus(fmi2Terminated) is
  true: the FMU asks to end the simulation. The run ends at that communication point t_k
  (every component's outputs at t_k are known; the row at t_k is the last one), ``ended_by``
  is "component X requested termination at t = ... s", no error. Recorded states of
  components that had already stepped past t_k are NaN in that row;
* a stop condition holds at a record instant (cosim/stop.py): that row is the last one,
  ``ended_by`` is "stop condition ... at t = ... s";
* an FMU call fails (fmi2Error, fmi2Fatal, or fmi2Discard without termination): ``error``
  names the component, the call and the time; everything recorded until then is kept.

Afterwards each instance gets only the calls the FMI 2.0 state machine allows in its state:
fmi2Terminate if it is initialised (never after fmi2Error or before initialisation), then
fmi2FreeInstance (or, in a pool, fmi2Reset before the next run).

Per active component and base step a loop makes one ``fmi2GetReal`` (outputs written
straight into one vector of all outputs), one ``fmi2SetReal`` per run of consecutive source
outputs feeding its inputs (read straight from that vector: a whole-vector connection is one
run) and one ``fmi2DoStep``, through the FMU's C functions with preallocated ctypes buffers and
no per-step allocation, dict or name lookup.
"""

from __future__ import annotations

import logging
import time
from ctypes import c_double, c_int
from dataclasses import dataclass, field, replace
from functools import partial
from pathlib import Path
from typing import Callable, Protocol

import numpy as np

import cosim.pacing as pacing
from .errors import CosimError, SimulationError
from .events import EventQueue, ValueSetter
from .fmi3_adapter import A3_EVENT
from .fmu_instance import FmuInstance
from .pool import InstancePool
from .recording_observer import Recorder
from .recording import Recording
from .scenario import ResolvedScenario
from .schedule import Schedule, build_schedule, feedthrough_order, visiting_order
from .stepping.python_loop import PythonLoop
from .stepping.stepper import StepFailed, Stepper
from .stop import RunEnded, StopCondition, StopObserver, as_condition, check_signals, \
    recorded_with

__all__ = ["ChunkObserver", "Master", "RunStats", "StepObserver", "feedthrough_order"]
log = logging.getLogger("cosim.master")

#: reads a signal of the running co-simulation by "component.variable" (None: not a signal)
SignalReader = Callable[[str], "float | None"]


class ChunkObserver(Protocol):
    chunk_wall_s: float  # about this much wall time between two calls of after_chunk
    recording_file: "Path | None"  # where the recording's rows go as they are written

    def started(self, recording: Recording, read: SignalReader) -> None:
        """The stepping loop is about to start (the FMUs are initialised)."""

    def after_chunk(self, k_done: int, t: float) -> None:
        """Base steps < k_done are done (t = k_done * base); may raise KeyboardInterrupt."""


class StepObserver(Protocol):
    """An observer of the stepping loop (a stop condition's): the master steps at most
    ``max_steps`` base steps before it tells the observer how far the loop got."""

    max_steps: int

    def after_steps(self, k_done: int) -> None:
        """Base steps < k_done are done (and their rows recorded); may raise RunEnded."""


@dataclass
class RunStats:
    sim_time_s: float = 0.0  # simulated time reached
    # the stepping loop alone, from its first base step to the outputs at the end (pacing
    # included when paced); set-up and initialisation are not in it
    wall_time_s: float = 0.0
    setup_time_s: float = 0.0  # FMUs extracted and instantiated (or reset), schedule, plan
    init_time_s: float = 0.0  # values set, initialisation mode, outputs at t = 0
    steps: int = 0
    # time charged to each component: from the clock reading before its FMU calls to the one
    # after them, so it includes the master's per-call bookkeeping (a fraction of a us); their
    # sum plus master_overhead_s is wall_time_s
    component_time_s: dict[str, float] = field(default_factory=dict)
    component_steps: dict[str, int] = field(default_factory=dict)
    error: str | None = None
    # why the run ended before its stop time without an error: "component X requested
    # termination at t = ... s" or "stop condition ... at t = ... s"; None otherwise
    ended_by: str | None = None
    loop: str = "python"  # "C" when the C loop (cosim/stepping/c_loop.c) stepped the run
    interrupted: bool = False  # stopped by Ctrl-C; the recording holds the rows until then

    def as_dict(self) -> dict:
        rt = self.sim_time_s / self.wall_time_s if self.wall_time_s > 0 else None
        comp_total = sum(self.component_time_s.values())
        return {"sim_time_s": self.sim_time_s, "wall_time_s": self.wall_time_s,
                "real_time_factor": rt, "setup_time_s": self.setup_time_s,
                "init_time_s": self.init_time_s, "steps": self.steps,
                "component_time_s": self.component_time_s,
                "component_steps": self.component_steps,
                "master_overhead_s": self.wall_time_s - comp_total,
                "loop": self.loop, "ended_by": self.ended_by, "error": self.error,
                "interrupted": self.interrupted}


@dataclass
class _Run:
    """What ``Master._setup`` builds for one run."""

    resolved: ResolvedScenario
    schedule: Schedule
    instances: list[FmuInstance]  # in visiting order
    signals: np.ndarray  # every Real output, the Real copies of the others, mirrored values
    discrete: np.ndarray  # every Integer and Boolean output (int32)
    set_values: ValueSetter
    events: EventQueue
    recorder: Recorder
    acc: list[int]  # ns charged to each component
    python_loop: PythonLoop  # also does the passes at initialization and at the end
    loop: Stepper  # what steps the run: python_loop, or a c_loop.Plan (the C loop)
    observers: list[StepObserver]  # told after each stretch of steps (a stop condition)
    k_done: int = 0  # base steps completed
    chunk: int = 1  # base steps of the next chunk, with an observer (grows to its wall time)


def _next_chunk(chunk: int, steps: int, seconds: float, target_s: float) -> int:
    """The next chunk's steps so that it takes about target_s: at most 4 times the last (a
    stall does not make the next chunk long), at least 1."""
    if steps < chunk:  # cut short by an event: says nothing of the speed
        return chunk
    fit = steps * target_s / seconds if seconds > 0 else 4 * chunk
    return max(1, min(4 * chunk, int(fit)))


class Master:
    """Runs one resolved scenario. ``run()`` returns (Recording, RunStats); on an FMU error the
    recording holds every row up to the failure and ``stats.error`` says what happened.

    ``execution`` (cosim/pacing.py) says how the loop is driven: by default it paces to the
    wall clock when the scenario says ``realtime: true`` and shows a bar when ``progress``.
    ``stop_when`` (cosim/stop.py: a condition or its text, e.g. "plant.f > 50") ends the run at
    the first record instant where it holds. ``pool`` (cosim/pool.py) keeps the FMU instances
    after the run for the next one; without it each run instantiates its FMUs and frees them.
    Used as a context manager (``with Master(r) as m: m.run(); m.rerun({...})``) a master keeps
    its own pool until the block ends."""

    def __init__(self, resolved: ResolvedScenario, progress: bool = False,
                 use_c_loop: bool = True, execution: pacing.Execution | None = None,
                 stop_when: StopCondition | str | None = None,
                 pool: InstancePool | None = None, observer: ChunkObserver | None = None):
        self.resolved = resolved
        self.observer = observer
        self.use_c_loop = use_c_loop  # the C loop (cosim/stepping/); False: the Python loop
        self.order = visiting_order(resolved)  # refuses an algebraic loop here
        sc = resolved.scenario
        self.execution = execution or pacing.for_scenario(sc.realtime, progress, sc.name)
        self.stop_when = as_condition(stop_when)
        if self.stop_when is not None:
            check_signals(self.stop_when, resolved.models)
        self.pool = pool
        self._own_pool = False
        self.used_c_loop = False  # whether the last run() stepped in C

    def __enter__(self) -> "Master":
        if self.pool is None:
            self.pool, self._own_pool = InstancePool(), True
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        """Free the instances of the master's own pool (a pool given to it stays open)."""
        if self._own_pool and self.pool is not None:
            self.pool.close()
            self.pool, self._own_pool = None, False

    # ------------------------------------------------------------------ set-up

    def _setup(self, resolved: ResolvedScenario, instances: list[FmuInstance],
               pool: InstancePool) -> _Run:
        """Everything a run needs. FMUs are appended to ``instances`` as they are taken from
        the pool, so that the caller gives them back whatever fails."""
        if self.stop_when is not None:
            resolved = replace(resolved, record=recorded_with(resolved.record,
                                                              self.stop_when))
        schedule = build_schedule(resolved, self.order)
        for name in self.order:
            inst = pool.take(resolved.models[name], name,
                             logging_on=resolved.scenario.components[name].logging)
            instances.append(inst)
            inst.used = True
            inst.set_rounding(resolved.models[name].variables[k.dst_var].vr
                              for k in resolved.connections
                              if k.dst == name and k.conversion == "rounded")
        signals = np.zeros(schedule.n_signals)
        discrete = np.zeros(schedule.n_discrete, dtype=np.int32)
        set_values = ValueSetter(dict(zip(self.order, instances)), schedule.mirrored, signals)
        events = EventQueue(resolved.events, schedule.base, set_values)
        recorder = Recorder(resolved, schedule, instances, signals,
                            self.observer.recording_file if self.observer else None)
        acc = [0] * len(instances)
        python_loop = PythonLoop(schedule, instances, signals, discrete, recorder.observe,
                                 recorder.every, acc)
        plan = self._c_loop_plan(schedule, instances, signals, discrete, recorder, acc)
        observers: list[StepObserver] = []
        if self.stop_when is not None:
            observers.append(StopObserver(self.stop_when, recorder.recording, schedule.base))
        return _Run(resolved, schedule, instances, signals, discrete, set_values, events,
                    recorder, acc, python_loop, plan if plan is not None else python_loop,
                    observers)

    def _c_loop_plan(self, schedule, instances, signals, discrete, recorder: Recorder, acc):
        """The C loop's plan when it can step this run, else None (the Python loop)."""
        rec_slots = recorder.c_fast_path()
        if not self.use_c_loop or rec_slots is None:
            return None
        from .stepping import c_loop

        if c_loop.library() is None:
            return None
        return c_loop.Plan(schedule, instances, signals, discrete, rec_slots, recorder.every,
                           recorder.recording, acc)

    @staticmethod
    def _signal_reader(run: _Run) -> SignalReader:
        slots, signals = run.schedule.signal_slots, run.signals

        def read(name: str) -> float | None:
            slot = slots.get(tuple(name.split(".", 1)))
            return None if slot is None else float(signals[slot])
        return read

    def _initialize(self, run: _Run) -> None:
        """Values set, initialization mode, outputs at t = 0 passed to the connected inputs."""
        stop = run.resolved.scenario.stop_time
        for name, inst in zip(self.order, run.instances):
            inst.setup(stop)
            run.set_values(name, run.resolved.values[name], 0.0)
        for inst in run.instances:
            inst.enter_initialization()
        run.python_loop.passes(0, 0)
        for inst in run.instances:
            inst.exit_initialization()
        run.acc[:] = [0] * len(run.acc)  # component times count the stepping loop only

    # ------------------------------------------------------------------ the algorithm

    def _advance(self, run: _Run, k0: int, k1: int) -> None:
        """Base steps k0 .. k1-1: the loop runs from event step to event step (and at most
        each step observer's ``max_steps`` between two calls of it)."""
        k = k0
        obs = self.observer
        while k < k1:
            run.events.apply_due(k)
            stop = run.events.next_stop(k, k1)
            for o in run.observers:
                stop = min(stop, k + o.max_steps)
            if obs is not None:
                stop = min(stop, k + run.chunk)
                t0 = time.perf_counter()
            try:
                run.loop.run(k, stop)
            except StepFailed as f:
                if f.status != A3_EVENT:
                    raise
                self._step_event(run, f)  # step f.k is complete after it
                stop = f.k + 1
            if obs is not None:
                run.chunk = _next_chunk(run.chunk, stop - k, time.perf_counter() - t0,
                                        obs.chunk_wall_s)
            run.k_done = k = stop
            for o in run.observers:
                o.after_steps(k)
            if obs is not None:
                obs.after_chunk(k, k * run.schedule.base)

    def _finish(self, run: _Run) -> None:
        """Outputs at the stop time, for the last recorded row."""
        n = run.schedule.n_steps
        run.python_loop.passes(0, n)
        if n % run.recorder.every == 0:
            run.recorder.observe(n, n * run.schedule.base)
        for o in run.observers:
            o.after_steps(n)

    def _step_event(self, run: _Run, f: StepFailed) -> None:
        """An FMI 3.0 component's fmi3DoStep at base step f.k reported an event, an early
        return or the end of the simulation (cosim/fmi3_adapter.c stops the loop there): its
        event is handled and its step completed to the grid, the components after it in that
        step step (from Python, each handled alike), and the run ends at t_{k+1} if one
        asked to terminate."""
        k, sched = f.k, run.schedule
        step = sched.phases[k % sched.cycle].step
        t = k * sched.base
        ending = []
        for ci in step[step.index(f.comp):]:
            inst, slot = run.instances[ci], sched.components[ci]
            if ci == f.comp:
                st = A3_EVENT
            else:
                st = inst.c_do_step(inst.component, c_double(t), c_double(slot.h), c_int(1))
            if st == A3_EVENT:
                if inst.handle_step_event(t, slot.h):
                    ending.append(inst.name)
            elif st > 1:
                raise StepFailed(k, ci, "fmi2DoStep", st)
        run.k_done = k + 1
        if ending:
            k1 = k + 1
            run.python_loop.passes(k1 % sched.cycle, k1)
            if k1 % run.recorder.every == 0:
                run.recorder.observe(k1, k1 * sched.base)
            raise RunEnded(k1, f"component {ending[0]!r} requested termination at "
                             f"t = {k1 * sched.base:.6g} s")

    def _step_failed(self, run: _Run, f: StepFailed) -> None:
        """A loop's FMU call failed at base step f.k: a component that ends the simulation
        (fmi2Discard and fmi2Terminated) ends the run there; anything else is an error."""
        run.k_done = f.k
        inst = run.instances[f.comp]
        inst.loop_failed(f.call, f.status)
        t = f.k * run.schedule.base
        if f.call == "fmi2DoStep" and f.status == 2:
            if inst.terminated_by_itself():
                if f.k % run.recorder.every != 0:  # the row at t_k was not written yet
                    step = run.schedule.phases[f.k % run.schedule.cycle].step
                    stepped = frozenset(step[:step.index(f.comp)])
                    run.recorder.observe(f.k, t, stale=stepped)
                raise RunEnded(f.k, f"component {inst.name!r} requested termination at "
                                  f"t = {t:.6g} s")
            err = inst.call_failed(f.call, f.status, t)
            raise SimulationError(f"{err} (and {inst.TERMINATION_REPORT} is false: the FMU did "
                                  "not ask to end the simulation)", time=t)
        raise inst.call_failed(f.call, f.status, t)

    def run(self) -> tuple[Recording | None, RunStats]:
        """One run of the resolved scenario."""
        return self._run(self.resolved)

    def rerun(self, values: dict[str, object]) -> tuple[Recording | None, RunStats]:
        """Run again with other values: ``{"comp.var": value}`` (vector names take a list or
        one number) over the scenario's own, checked as ``--set`` is. With a pool (or inside
        ``with Master(...)``) the FMUs are reset, not instantiated again."""
        from .scenario.overrides import override_values, values_of

        return self._run(replace(self.resolved,
                                 values=override_values(self.resolved, values_of(values))))

    def _run(self, resolved: ResolvedScenario) -> tuple[Recording | None, RunStats]:
        stats = RunStats()
        t_setup = time.perf_counter()
        pool = self.pool if self.pool is not None else InstancePool()
        instances: list[FmuInstance] = []
        run: _Run | None = None
        stepped = False  # whether the loop started (then component times are reported)
        try:
            try:
                run = self._setup(resolved, instances, pool)
                t_init = time.perf_counter()
                stats.setup_time_s = t_init - t_setup
                self._initialize(run)
                stats.init_time_s = time.perf_counter() - t_init
                self.used_c_loop = run.loop is not run.python_loop
                stats.loop = "C" if self.used_c_loop else "python"
                stepped = True
                if self.observer is not None:
                    self.observer.started(run.recorder.recording, self._signal_reader(run))
                try:
                    self.execution.run(partial(self._advance, run), run.schedule.n_steps,
                                       run.schedule.base)
                finally:  # the loop alone, as the execution layer timed it
                    stats.wall_time_s = self.execution.loop_time_s
                run.k_done = run.schedule.n_steps
                t_end = time.perf_counter()
                try:
                    self._finish(run)
                finally:  # the outputs at the stop time belong to the loop
                    stats.wall_time_s += time.perf_counter() - t_end
            except StepFailed as f:
                self._step_failed(run, f)
        except RunEnded as e:
            run.k_done = e.k
            stats.ended_by = e.reason
            log.info("%s", e.reason)
        except CosimError as e:  # an FMU call failed, or an FMU could not be loaded
            stats.error = str(e)  # the caller reports it (the CLI: one line)
            log.info("%s", e)
        except KeyboardInterrupt:  # Ctrl-C: keep what was recorded; the caller decides
            stats.interrupted = True
        finally:
            k_done = run.k_done if run is not None else 0
            stats.steps = k_done
            stats.sim_time_s = k_done * resolved.scenario.step
            if stepped:
                for slot in run.schedule.components:
                    stats.component_time_s[slot.name] = float(run.acc[slot.index]) * 1e-9
                    stats.component_steps[slot.name] = k_done // slot.ratio + (
                        1 if k_done % slot.ratio else 0)
            for inst in instances:
                if self.pool is not None:
                    pool.give_back(inst)
                else:
                    inst.close()
            if self.pool is None:
                pool.close()
        return (run.recorder.recording if run is not None else None), stats
