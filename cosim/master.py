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

The stepping loop runs in C (cosim/kernel.c, built on first use) when the schedule allows it
(no real-time pacing, no recorded state or non-Real variable); otherwise, or without a C compiler, in
Python (``_loop``). Both do exactly the same calls in the same order (tested bit-identical).
Per active component and base step the loop makes one ``fmi2GetReal`` (outputs written
straight into one vector of all outputs), one ``fmi2SetReal`` per run of consecutive source
outputs feeding its inputs (read straight from that vector: a whole-vector connection is one
run) and one ``fmi2DoStep``, through the FMU's C functions with preallocated ctypes buffers and
no per-step allocation, dict or name lookup.
"""

from __future__ import annotations

import logging
import math
import time
from ctypes import c_double, c_int, c_size_t, c_uint
from dataclasses import dataclass, field

import numpy as np

from .errors import SimulationError
from .fmu_instance import STATUS, FmuInstance
from .recording import Recording
from .scenario import ResolvedScenario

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

    def as_dict(self) -> dict:
        rt = self.sim_time_s / self.wall_time_s if self.wall_time_s > 0 else None
        comp_total = sum(self.component_time_s.values())
        return {"sim_time_s": self.sim_time_s, "wall_time_s": self.wall_time_s,
                "real_time_factor": rt, "init_time_s": self.init_time_s, "steps": self.steps,
                "component_time_s": self.component_time_s,
                "component_steps": self.component_steps,
                "master_overhead_s": max(0.0, self.wall_time_s - comp_total),
                "loop": self.loop, "error": self.error}


class _Comp:
    """Per-component run-time buffers (built once, used by the hot loop)."""

    def __init__(self, index: int, name: str, inst: FmuInstance, ratio: int, h: float):
        self.index, self.name, self.inst, self.ratio, self.h = index, name, inst, ratio, h
        self.out_names: list[str] = []
        self.out_offset = 0


def _algebraic_loop_message(cycle: list[tuple[str, str, str, str]]) -> str:
    parts = [f"{s}.{sv} -> {d}.{dv}" for s, sv, d, dv in cycle]
    comps = []
    for s, _, _, _ in cycle:
        if s not in comps:
            comps.append(s)
    return (f"algebraic loop between {', '.join(comps)}: " + "; ".join(parts) +
            " (every output on the cycle depends directly on the input before it; "
            "break it with a component without direct feedthrough, or use algorithm: jacobi)")


def feedthrough_order(resolved: ResolvedScenario) -> list[str]:
    """Topological order of the components over direct-feedthrough connections."""
    models = resolved.models
    edges: dict[str, list[tuple[str, str, str, str]]] = {n: [] for n in models}
    for c in resolved.connections:
        deps = models[c.dst].dependencies
        if any(c.dst_var in d for d in deps.values()):
            edges[c.src].append((c.src, c.src_var, c.dst, c.dst_var))
    order, state = [], {}
    names = list(models)

    def visit(n, path):
        state[n] = 1
        for e in edges[n]:
            m = e[2]
            if state.get(m) == 1:
                start = next(i for i, pe in enumerate(path) if pe[0] == m) if path else 0
                cycle = path[start:] + [e]
                if cycle[0][0] != m:
                    cycle = [e]
                raise SimulationError(_algebraic_loop_message(cycle))
            if state.get(m) is None:
                visit(m, path + [e])
        state[n] = 2
        order.append(n)

    for n in names:
        if state.get(n) is None:
            visit(n, [])
    return order[::-1]


class Master:
    """Runs one resolved scenario. ``run()`` returns (Recording, RunStats); on an FMU error the
    recording holds every row up to the failure and ``stats.error`` says what happened."""

    def __init__(self, resolved: ResolvedScenario, progress: bool = False,
                 use_kernel: bool = True):
        self.r = resolved
        self.progress = progress
        self.use_kernel = use_kernel  # the C loop (cosim/kernel.c); False: the Python loop
        self.used_kernel = False
        sc = resolved.scenario
        self.base = sc.step
        self.n_steps = int(round(sc.stop_time / sc.step))
        self.algorithm = sc.algorithm
        self.order = feedthrough_order(resolved) if sc.algorithm == "gauss-seidel" \
            else list(resolved.models)
        self.comps: list[_Comp] = []
        self.stats = RunStats()

    # ------------------------------------------------------------------ set-up

    def _instantiate(self) -> None:
        r = self.r
        for i, name in enumerate(self.order):
            spec = r.scenario.components[name]
            inst = FmuInstance(r.models[name], name, logging_on=spec.logging)
            self.comps.append(_Comp(i, name, inst, r.ratios[name], r.steps[name]))
        self.by_name = {c.name: c for c in self.comps}

    def _fail(self, comp: _Comp, call: str, status: int, t: float):
        msg = comp.inst.last_message()
        raise SimulationError(
            f"component {comp.name!r}: {call} returned {STATUS.get(status, status)} at "
            f"t = {t:.6g} s" + (f": {msg}" if msg else ""), time=t)

    def _set_values(self, comp: _Comp, values: dict[str, object], t: float) -> None:
        info = comp.inst.info
        slave = comp.inst.slave
        by_type: dict[str, tuple[list[int], list]] = {}
        known = getattr(self, "known_slots", {})
        for n, v in values.items():
            vi = info.variables[n]
            if (comp.name, n) in known:
                self.signals[known[(comp.name, n)]] = v
            vrs, vals = by_type.setdefault(vi.type, ([], []))
            vrs.append(vi.vr)
            vals.append(v)
        for t_, (vrs, vals) in by_type.items():
            fn = {"Real": slave.setReal, "Integer": slave.setInteger,
                  "Boolean": slave.setBoolean, "String": slave.setString}[t_]
            if t_ == "String":
                vals = [str(v).encode() for v in vals]
            try:
                fn(vrs, vals)
            except Exception as e:
                status = getattr(e, "status", 3)
                self._fail(comp, f"fmi2Set{t_}", status, t)

    def _build_buffers(self) -> None:
        """Lay out the vector of all Real outputs and each component's input gather."""
        r = self.r
        total = 0
        for c in self.comps:
            info = c.inst.info
            c.out_names = [n for n in info.names("output") if info.variables[n].type == "Real"]
            c.out_offset = total
            total += len(c.out_names)
        # Recorded values the master itself knows (unconnected inputs and parameters: set by
        # the scenario and its events) get slots after the outputs, so that the recording
        # reads them like outputs; so do inputs fed every step from one output.
        connected = {(k.dst, k.dst_var): k for k in r.connections}
        ratio = {c.name: c.ratio for c in self.comps}
        self.known_slots: dict[tuple[str, str], int] = {}
        aliases: dict[tuple[str, str], tuple[str, str]] = {}
        for comp, var in r.record:
            vi = r.models[comp].variables[var]
            if vi.type != "Real" or vi.causality not in ("input", "parameter"):
                continue
            if (comp, var) in connected:
                if ratio[comp] == 1:
                    k = connected[(comp, var)]
                    aliases[(comp, var)] = (k.src, k.src_var)
            else:
                self.known_slots[(comp, var)] = total + len(self.known_slots)
        self.signals = np.zeros(max(total + len(self.known_slots), 1))
        self.sig_index = dict(self.known_slots)
        for c in self.comps:
            info = c.inst.info
            for j, n in enumerate(c.out_names):
                self.sig_index[(c.name, n)] = c.out_offset + j
            n_out = len(c.out_names)
            c.out_vr = (c_uint * max(1, n_out))(*[info.variables[n].vr for n in c.out_names])
            c.out_n = c_size_t(n_out)
            c.out_buf = (c_double * max(1, n_out)).from_buffer(self.signals, 8 * c.out_offset) \
                if n_out else (c_double * 1)()
        for key, src in aliases.items():
            self.sig_index[key] = self.sig_index[src]
        pos = {c.name: c.index for c in self.comps}
        for c in self.comps:
            conns = [k for k in r.connections if k.dst == c.name]
            if self.algorithm == "gauss-seidel":
                early = [k for k in conns if pos[k.src] < c.index]
                late = [k for k in conns if pos[k.src] >= c.index]
            else:
                early, late = [], conns
            c.early = self._gather(c, early)
            c.late = self._gather(c, late)

    def _gather(self, c: _Comp, conns):
        """Inputs as runs of consecutive source outputs: each run is one fmi2SetReal reading
        straight from the output vector (no copy; a numpy gather costs more than the call)."""
        if not conns:
            return None
        info = c.inst.info
        pairs = sorted((self.sig_index[(k.src, k.src_var)], info.variables[k.dst_var].vr)
                       for k in conns)
        runs, start = [], 0
        for j in range(1, len(pairs) + 1):
            if j == len(pairs) or pairs[j][0] != pairs[j - 1][0] + 1:
                seg = pairs[start:j]
                n = len(seg)
                ptr = (c_double * n).from_buffer(self.signals, 8 * seg[0][0])
                runs.append(((c_uint * n)(*[vr for _, vr in seg]), c_size_t(n), ptr))
                start = j
        return tuple(runs)

    def _build_schedule(self) -> None:
        """Per phase (k mod L): the active components' pass-1, pass-2 and step operations."""
        ratios = [c.ratio for c in self.comps]
        L = math.lcm(*ratios) if ratios else 1
        if L > 100_000:
            raise SimulationError(f"the components' step ratios {sorted(set(ratios))} repeat "
                                  f"only every {L} base steps; choose commensurate steps")
        self.L = L
        self.p1, self.p2, self.do = [], [], []
        for ph in range(L):
            act = [c for c in self.comps if ph % c.ratio == 0]
            self.p1.append(tuple(
                (c.index, c.early, c.inst.c_set_real, c.inst.component,
                 c.inst.c_get_real, c.out_vr, c.out_n, c.out_buf) for c in act))
            self.p2.append(tuple((c.index, c.late, c.inst.c_set_real, c.inst.component)
                                 for c in act if c.late is not None))
            self.do.append(tuple((c.index, c.inst.c_do_step, c.inst.component, c_double(c.h))
                                 for c in act))

    def _build_recording(self) -> None:
        r = self.r
        sig_cols, extra = [], {}
        for comp, var in r.record:
            if (comp, var) in self.sig_index:
                sig_cols.append((comp, var))
            else:
                extra.setdefault(comp, []).append(var)
        names = [f"{c}.{v}" for c, v in sig_cols]
        self.rec_sig_idx = np.array([self.sig_index[k] for k in sig_cols], dtype=np.intp)
        self.rec_extra = []
        col = 1 + len(names)
        for comp, vars_ in extra.items():
            c = self.by_name[comp]
            info = c.inst.info
            for t_ in ("Real", "Integer", "Boolean"):
                vs = [v for v in vars_ if info.variables[v].type == t_]
                if not vs:
                    continue
                n = len(vs)
                ctype = c_double if t_ == "Real" else c_int
                buf = (ctype * n)()
                fn = c.inst.slave.dll[f"fmi2Get{t_}"]
                fn.restype = c_int
                cols = np.arange(col, col + n)
                self.rec_extra.append((c, fn, (c_uint * n)(*[info.variables[v].vr for v in vs]),
                                       c_size_t(n), buf, np.ctypeslib.as_array(buf), cols,
                                       f"fmi2Get{t_}"))
                names += [f"{comp}.{v}" for v in vs]
                col += n
        n_rows = self.n_steps // r.record_every + 2
        self.rec = Recording(names, n_rows)
        self.rec_every = r.record_every

    def _record(self, t: float) -> None:
        rec = self.rec
        row = rec.rows
        if row >= rec.data.shape[0]:
            return
        data = rec.data
        data[row, 0] = t
        n = len(self.rec_sig_idx)
        if n:
            data[row, 1:1 + n] = self.signals[self.rec_sig_idx]
        for c, fn, vr, nn, buf, view, cols, call in self.rec_extra:
            st = fn(c.inst.component, vr, nn, buf)
            if st > 1:
                self._fail(c, call, st, t)
            data[row, cols] = view
        rec.rows = row + 1

    def _events(self):
        out = []
        for t_ev, sets in self.r.events:
            k = int(round(t_ev / self.base))
            grouped: dict[str, dict[str, object]] = {}
            for comp, var, value in sets:
                grouped.setdefault(comp, {})[var] = value
            out.append((k, grouped))
        return sorted(out, key=lambda e: e[0])

    # ------------------------------------------------------------------ loop

    def _passes(self, ph: int, t: float, acc: list) -> None:
        """Pass 1 (set early inputs, read outputs) and pass 2 (set late inputs) of phase ph.
        Time is charged to each component from one clock reading to the next."""
        perf = time.perf_counter_ns
        comps = self.comps
        t_prev = perf()
        for i, early, setf, comp, getf, ovr, on, obuf in self.p1[ph]:
            if early is not None:
                for vr, n, src in early:
                    st = setf(comp, vr, n, src)
                    if st > 1:
                        self._fail(comps[i], "fmi2SetReal", st, t)
            st = getf(comp, ovr, on, obuf)
            if st > 1:
                self._fail(comps[i], "fmi2GetReal", st, t)
            now = perf()
            acc[i] += now - t_prev
            t_prev = now
        for i, late, setf, comp in self.p2[ph]:
            for vr, n, src in late:
                st = setf(comp, vr, n, src)
                if st > 1:
                    self._fail(comps[i], "fmi2SetReal", st, t)
            now = perf()
            acc[i] += now - t_prev
            t_prev = now

    def _loop(self, k0: int, k1: int, acc: list, events: list, pace: float | None) -> int:
        """Steps k0 .. k1-1. Returns the next k. This is the hot path."""
        perf = time.perf_counter_ns
        comps = self.comps
        do, L = self.do, self.L
        base = self.base
        every = self.rec_every
        record = self._record
        passes = self._passes
        next_ev = events[0][0] if events else -1
        no_prior = c_int(1)
        for k in range(k0, k1):
            t = k * base
            if k == next_ev:
                self._apply_events(events, k)
                next_ev = events[0][0] if events else -1
            ph = k % L
            passes(ph, t, acc)
            if k % every == 0:
                record(t)
            ct = c_double(t)
            t_prev = perf()
            for i, step, comp, h in do[ph]:
                st = step(comp, ct, h, no_prior)
                if st > 1:
                    self._fail(comps[i], "fmi2DoStep", st, t)
                now = perf()
                acc[i] += now - t_prev
                t_prev = now
            self.k_done = k + 1
            if pace is not None:
                lag = pace + (k + 1) * base - time.perf_counter()
                if lag > 0:
                    time.sleep(lag)
        return k1

    def _apply_events(self, events: list, k: int) -> None:
        """Apply (and drop) every pending event due at step k, in scenario order."""
        while events and events[0][0] == k:
            _, grouped = events.pop(0)
            for comp, values in grouped.items():
                self._set_values(self.by_name[comp], values, k * self.base)

    def _kernel_plan(self, pace):
        """The C loop's plan, when it can run this schedule (not paced, no recorded state or
        non-Real variable) and the kernel builds here; else None (the Python loop)."""
        if not self.use_kernel or pace is not None or self.rec_extra:
            return None
        from . import kernel

        if kernel.library() is None:
            return None
        return kernel.Plan(self)

    def _kernel_loop(self, plan, k0: int, k1: int, acc: list, events: list) -> None:
        """Steps k0 .. k1-1 in C, stopping at each event step to apply it in Python."""
        k = k0
        while k < k1:
            self._apply_events(events, k)
            stop = min(k1, events[0][0]) if events and events[0][0] > k else k1
            failure = plan.run(k, stop, acc)
            if failure is not None:
                k_fail, ci, call, status = failure
                self.k_done = k_fail
                self._fail(self.comps[ci], call, status, k_fail * self.base)
            self.k_done = k = stop

    def run(self) -> tuple[Recording | None, RunStats]:
        stats = self.stats
        sc = self.r.scenario
        t_init = time.perf_counter()
        self.k_done = 0
        self.rec = None
        try:
            self._instantiate()
            self._build_buffers()
            self._build_schedule()
            self._build_recording()
            for c in self.comps:
                c.inst.slave.setupExperiment(startTime=0.0, stopTime=sc.stop_time)
                self._set_values(c, self.r.values[c.name], 0.0)
            for c in self.comps:
                try:
                    c.inst.slave.enterInitializationMode()
                except Exception as e:
                    self._fail(c, "fmi2EnterInitializationMode", getattr(e, "status", 3), 0.0)
            acc = [0] * len(self.comps)
            self._passes(0, 0.0, acc)  # outputs at t = 0 reach connected inputs
            for c in self.comps:
                try:
                    c.inst.slave.exitInitializationMode()
                except Exception as e:
                    self._fail(c, "fmi2ExitInitializationMode", getattr(e, "status", 3), 0.0)
            acc[:] = [0] * len(acc)
            stats.init_time_s = time.perf_counter() - t_init
            events = self._events()
            while events and events[0][0] < 0:
                events.pop(0)
            self._run_loop(acc, events)
            t_end = self.n_steps * self.base
            self._passes(0, t_end, acc)  # final outputs, for the last recorded row
            if self.n_steps % self.rec_every == 0:
                self._record(t_end)
        except SimulationError as e:
            stats.error = str(e)
            log.error("%s", e)
        finally:
            stats.steps = self.k_done
            stats.sim_time_s = self.k_done * self.base
            if hasattr(self, "_acc"):
                for c in self.comps:
                    stats.component_time_s[c.name] = float(self._acc[c.index]) * 1e-9
                    stats.component_steps[c.name] = self.k_done // c.ratio + (
                        1 if self.k_done % c.ratio else 0)
            for c in self.comps:
                c.inst.close()
        return self.rec, stats

    def _run_loop(self, acc: list, events: list) -> None:
        self._acc = acc
        n = self.n_steps
        pace = None
        chunk = n
        bar = None
        if self.progress:
            from tqdm import tqdm

            bar = tqdm(total=n, unit="step", delay=2.0, leave=False, mininterval=0.5,
                       desc=self.r.scenario.name)
            chunk = max(1, n // 200)
        t0 = time.perf_counter()
        if self.r.scenario.realtime:
            pace = t0
            chunk = min(chunk, max(1, int(0.1 / self.base)))
        plan = self._kernel_plan(pace)
        self.used_kernel = plan is not None
        self.stats.loop = "C" if self.used_kernel else "python"
        k = 0
        try:
            while k < n:
                k_next = min(n, k + chunk)
                if plan is None:
                    self._loop(k, k_next, acc, events, pace)
                else:
                    self._kernel_loop(plan, k, k_next, acc, events)
                if bar is not None:
                    bar.update(k_next - k)
                k = k_next
        finally:
            self.stats.wall_time_s = time.perf_counter() - t0
            if bar is not None:
                bar.close()
