"""FMU instances kept between runs, for batches (a sweep worker, a tuner's trials): a run takes
an instance back with ``fmi2Reset`` instead of extracting and instantiating the FMU again.

    pool = InstancePool()
    for values in trials:
        rec, stats = Master(resolve(load_scenario(path, sets=values)), pool=pool).run()
    pool.close()

or, for the same resolved scenario with other values, ``Master.rerun`` (cosim/master.py). An
instance is reused for the same component name, FMU file (path, size and modification time)
and logging flag. After fmi2Reset an FMU is as right after fmi2Instantiate (FMI 2.0), so a
reused run is the same as a fresh one (tested bit-identical, also after a failed run). An
instance whose FMU returned fmi2Fatal, or whose fmi2Reset failed, is freed, never reused.
"""

from __future__ import annotations

import os

from .fmu_instance import FmuInstance, ModelInfo, real_path


def _key(info: ModelInfo, name: str, logging_on: bool) -> tuple:
    st = os.stat(info.path)
    return (real_path(str(info.path)), st.st_size, st.st_mtime_ns, info.md.guid, name,
            bool(logging_on))


class InstancePool:
    """Idle FMU instances by component; ``take`` one for a run, ``give_back`` it after."""

    def __init__(self):
        self._idle: dict[tuple, list[FmuInstance]] = {}
        self.reused = 0  # instances taken back with fmi2Reset (for tests and reports)

    def take(self, info: ModelInfo, name: str, logging_on: bool = False) -> FmuInstance:
        """An instance ready for a run (as after fmi2Instantiate): an idle one reset, or new."""
        idle = self._idle.get(_key(info, name, logging_on), [])
        while idle:
            inst = idle.pop()
            if inst.reset():
                self.reused += 1
                return inst
            inst.close()
        if info.fmi_major == 3:
            from .fmi3_instance import Fmi3Instance

            return Fmi3Instance(info, name, logging_on=logging_on)
        return FmuInstance(info, name, logging_on=logging_on)

    def give_back(self, inst: FmuInstance) -> None:
        """After a run: terminated if it was initialised, kept if it can be reset, else freed."""
        try:
            inst.terminate()
        except Exception:
            pass
        if inst.slave is not None and inst.lifecycle.reusable:
            self._idle.setdefault(_key(inst.info, inst.name, inst.logging_on), []).append(inst)
        else:
            inst.close()

    def close(self) -> None:
        for idle in self._idle.values():
            for inst in idle:
                inst.close()
        self._idle.clear()

    def __enter__(self) -> "InstancePool":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
