"""One FMI 2.0 Co-Simulation FMU loaded through fmpy, with raw FMI entry points for the hot loop.

fmpy does the loading (``read_model_description``, ``extract``, ``FMU2Slave``); the master's
per-step calls go through the FMU's own C functions fetched from the loaded library with
minimal ctypes argument conversion, because fmpy's Python wrappers check status and build
arrays on every call (about 2 us each), which would dominate a 1 kHz co-simulation.
"""

from __future__ import annotations

import functools
import logging
import os
import shutil
import tempfile
import zipfile
from ctypes import POINTER, byref, c_char_p, c_double, c_int, c_size_t, c_uint, c_void_p
from dataclasses import dataclass, field
from pathlib import Path
from xml.etree import ElementTree

import fmpy
from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, fmi2StepFinishedTYPE)

from .errors import FmuLoadError
from .instance_base import InstanceBase
from .lifecycle import Lifecycle

STATUS = {0: "fmi2OK", 1: "fmi2Warning", 2: "fmi2Discard", 3: "fmi2Error", 4: "fmi2Fatal",
          5: "fmi2Pending"}
_LOG_LEVEL = {0: logging.DEBUG, 1: logging.WARNING, 2: logging.WARNING, 3: logging.ERROR,
              4: logging.CRITICAL, 5: logging.INFO}


@dataclass
class VariableInfo:
    name: str
    vr: int
    type: str  # the FMI C type: Real, Integer, Boolean, String (an Enumeration is an Integer)
    causality: str
    variability: str
    initial: str | None
    start: object
    unit: str | None
    description: str
    enumeration: str | None = None  # the declared type's name, for an Enumeration
    items: dict[str, int] = field(default_factory=dict)  # its item names -> values
    fmi_type: str = ""  # FMI 3.0: the variable's type (Float32, UInt16, ...); "" for FMI 2.0

    def item_name(self, value) -> str | None:
        """The item of an Enumeration with this value, if any."""
        return next((n for n, v in self.items.items() if v == value), None)


def fmi_version(path: Path) -> str | None:
    """The ``fmiVersion`` attribute of an FMU's modelDescription.xml, read before fmpy parses
    it (fmpy reads an FMI 3.0 description with other element names and fails on the first
    one it misses); None when the file is not a readable FMU (fmpy reports that)."""
    try:
        with zipfile.ZipFile(path) as zf, zf.open("modelDescription.xml") as f:
            for _, element in ElementTree.iterparse(f, events=("start",)):
                return element.get("fmiVersion")  # the root element
    except (zipfile.BadZipFile, KeyError, OSError, ElementTree.ParseError):
        return None
    return None


#: an archive that unpacks to more than this is refused (a real FMU or SSP is far smaller;
#: a larger one is a mistake or a zip bomb), as is one larger than the free space it goes to
MAX_UNPACKED_BYTES = 8 * 2**30


def check_unpacked_size(path: Path, infos: list, target: Path) -> None:
    """Refuse, before extracting anything, an archive whose entries would not fit."""
    total = sum(i.file_size for i in infos)
    biggest = max(infos, key=lambda i: i.file_size, default=None)
    try:
        free = shutil.disk_usage(target).free
    except OSError:
        free = None
    limit = MAX_UNPACKED_BYTES if free is None else min(MAX_UNPACKED_BYTES, free)
    if total > limit:
        raise FmuLoadError(
            f"{path}: unpacks to {total / 2**30:.3g} GiB (its largest entry "
            f"{biggest.filename}: {biggest.file_size / 2**30:.3g} GiB), more than "
            + (f"the {free / 2**30:.3g} GiB free in {target}" if limit == free else
               f"{MAX_UNPACKED_BYTES / 2**30:g} GiB") + "; refusing to unpack it")


def check_binary(path: Path, model_identifier: str, platform: str = fmpy.platform) -> None:
    """The FMU must carry a binary for this platform (FMI 2.0's folder name ``platform``, or
    FMI 3.0's platform tuple): found here, before any run, not as an error from a temporary
    folder in every run."""
    wanted = f"binaries/{platform}/{model_identifier}{fmpy.sharedLibraryExtension}"
    with zipfile.ZipFile(path) as z:
        infos = z.infolist()
    check_unpacked_size(path, infos, Path(tempfile.gettempdir()))
    names = [i.filename for i in infos]
    if wanted in names:
        return
    platforms = sorted({n.split("/")[1] for n in names
                        if n.startswith("binaries/") and n.count("/") >= 2 and n.split("/")[1]})
    sources = any(n.startswith("sources/") and n.endswith(".c") for n in names)
    raise FmuLoadError(f"{path}: no binary for this platform ({wanted}); the FMU has "
                       + (f"binaries for {', '.join(platforms)}" if platforms else "no binaries")
                       + ("; it has C sources: compile them for this platform (e.g. fmpy's "
                          "'fmpy compile')" if sources else "; export it for " + platform))


@functools.lru_cache(maxsize=4096)
def real_path(path: str) -> str:
    """``os.path.realpath``, once per path string: a batch asks it for each FMU of each run
    (about 1 ms a run otherwise); size and modification time, checked on every call beside it,
    tell a replaced file."""
    return os.path.realpath(path)


class ModelInfo:
    """What the master needs of a model description: variables by name, dependencies.
    ``ModelInfo.of(path)`` shares one read per FMU file (path, size, mtime) in a process: a
    batch resolves the same scenario many times."""

    _read: dict[tuple, "ModelInfo"] = {}
    fmi_major = 2  # the FMI version: 2, or 3 for cosim/fmi3_model.py's Fmi3ModelInfo

    def __new__(cls, path: Path):
        """An FMI 3.0 FMU's description is read by Fmi3ModelInfo (cosim/fmi3_model.py)."""
        if cls is ModelInfo and Path(path).exists() and \
                (fmi_version(Path(path)) or "").startswith("3."):
            from .fmi3_model import Fmi3ModelInfo

            return super().__new__(Fmi3ModelInfo)
        return super().__new__(cls)

    @classmethod
    def of(cls, path: Path) -> "ModelInfo":
        """The model description of the FMU at ``path``, read once per file version."""
        try:
            st = os.stat(path)
        except OSError:
            return cls(path)  # reports the missing file
        key = (real_path(str(path)), st.st_size, st.st_mtime_ns)
        info = cls._read.get(key)
        if info is None:
            info = cls._read[key] = cls(path)
        return info

    def __init__(self, path: Path):
        self.path = Path(path)
        if not self.path.exists():
            raise FmuLoadError(f"{self.path}: FMU file not found")
        version = fmi_version(self.path)
        if version is not None and not version.startswith("2."):
            raise FmuLoadError(f"{self.path}: FMI {version} FMU: this workbench runs FMI 2.0 "
                               "and 3.0 Co-Simulation; export the model as one of those")
        try:
            md = fmpy.read_model_description(str(self.path), validate=False)
        except (zipfile.BadZipFile, KeyError, OSError) as e:
            raise FmuLoadError(f"{self.path}: not a valid FMU (expected a zip with "
                               f"modelDescription.xml): {e}") from None
        except Exception as e:  # fmpy raises plain Exceptions on bad XML
            raise FmuLoadError(f"{self.path}: cannot read modelDescription.xml: "
                               f"{str(e).splitlines()[0]}") from None
        if md.fmiVersion != "2.0":
            raise FmuLoadError(f"{self.path}: FMI {md.fmiVersion} FMU; only FMI 2.0 and 3.0 are "
                               "supported")
        if md.coSimulation is None:
            raise FmuLoadError(f"{self.path}: not a Co-Simulation FMU (Model Exchange only)")
        self.md = md
        self.model_identifier = md.coSimulation.modelIdentifier
        check_binary(self.path, self.model_identifier)
        self.variables: dict[str, VariableInfo] = {}
        for v in md.modelVariables:
            enum = v.type == "Enumeration" and v.declaredType is not None
            self.variables[v.name] = VariableInfo(
                v.name, v.valueReference, "Integer" if v.type == "Enumeration" else v.type,
                v.causality, v.variability, v.initial, v.start,
                v.unit or (v.declaredType.unit if v.declaredType is not None else None),
                v.description or "", v.declaredType.name if enum else None,
                {i.name: int(i.value) for i in v.declaredType.items} if enum else {})
        # direct feedthrough: output name -> input names (None = depends on all inputs)
        inputs = [v.name for v in md.modelVariables if v.causality == "input"]
        self.dependencies: dict[str, list[str]] = {}
        listed = {u.variable.name: u for u in md.outputs}
        for v in md.modelVariables:
            if v.causality != "output":
                continue
            u = listed.get(v.name)
            if u is None or u.dependencies is None:
                self.dependencies[v.name] = list(inputs)  # undeclared: assume all
            else:
                self.dependencies[v.name] = [d.name for d in u.dependencies
                                             if d.causality == "input"]
        self.can_get_set_state = bool(md.coSimulation.canGetAndSetFMUstate)
        self._vectors: dict[str, list[str]] | None = None

    def names(self, causality: str | None = None) -> list[str]:
        return [n for n, v in self.variables.items() if causality in (None, v.causality)]

    def vectors(self) -> dict[str, list[str]]:
        """'q' -> ['q[1]', ..., 'q[n]'] for every Modelica-style vector in the FMU (computed
        once: resolution asks for it for every variable it expands)."""
        if self._vectors is None:
            out: dict[str, list[tuple[int, str]]] = {}
            for n in self.variables:
                if n.endswith("]") and "[" in n:
                    base, idx = n[:-1].rsplit("[", 1)
                    if idx.isdigit():
                        out.setdefault(base, []).append((int(idx), n))
            self._vectors = {b: [n for _, n in sorted(items)] for b, items in out.items()}
        return self._vectors


# fmpy's logger proxy (a C function that formats the FMU's printf-style message, which ctypes
# cannot) keeps ONE process-wide Python target. So one dispatcher is installed, once, and
# never freed; each instance's callbacks carry its own componentEnvironment id, by which the
# dispatcher routes the message. Registering another Python logger with fmpy's
# addLoggerProxy would replace the target and crash once that logger is collected.
_SINKS: dict[int, tuple[logging.Logger, list, int]] = {}
_FALLBACK = logging.getLogger("cosim.fmu")


def _dispatch(env, name, status, category, message):
    logger, sink, min_status = _SINKS.get(env or 0, (_FALLBACK, None, 0))
    text = message.decode("utf-8", "replace") if message else ""
    if sink is not None and status >= min_status:
        sink.append(text)
    logger.log(_LOG_LEVEL.get(status, logging.INFO), "[%s] %s",
               category.decode() if category else "", text)


_DISPATCH_C = fmi2CallbackLoggerTYPE(_dispatch)
_TEMPLATE = fmi2CallbackFunctions()
_TEMPLATE.logger = _DISPATCH_C
try:
    from fmpy.logging import addLoggerProxy

    addLoggerProxy(byref(_TEMPLATE))  # _TEMPLATE.logger is now the formatting proxy
except Exception:  # pragma: no cover - fmpy without its logging helper: messages unformatted
    pass
_KEEP: list = []


def make_callbacks(name: str, sink: list, min_status: int = 2) -> fmi2CallbackFunctions:
    """FMI callbacks whose log messages go to logging 'cosim.fmu.NAME' and, from status
    ``min_status`` up (default fmi2Discard), also to ``sink``. Use these, not fmpy's
    addLoggerProxy, with any FMU2Slave in this process."""
    ident = len(_KEEP) + 1
    _SINKS[ident] = (logging.getLogger(f"cosim.fmu.{name}"), sink, min_status)
    cb = fmi2CallbackFunctions()
    cb.logger = _TEMPLATE.logger
    cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(fmpy.calloc)
    cb.freeMemory = fmi2CallbackFreeMemoryTYPE(fmpy.free)
    cb.stepFinished = fmi2StepFinishedTYPE()
    cb.componentEnvironment = ident
    _KEEP.append(cb)  # the FMU keeps a pointer to it for its whole life
    return cb


class FmuInstance(InstanceBase):
    """An instantiated FMU: fmpy's FMU2Slave plus raw C entry points, its log messages and its
    place in the FMI 2.0 state machine (``lifecycle``, cosim/lifecycle.py).

    Every FMI call outside the stepping loops goes through :meth:`call`, which refuses a call
    the state machine does not allow and moves the state on by the call's status; the loops
    call the FMU's functions directly and report a failing call with :meth:`loop_failed`."""

    TERMINATION_REPORT = "fmi2GetBooleanStatus(fmi2Terminated)"  # how it says it ends the run
    PREFIX, VERSION, STATUS = "fmi2", "2.0", STATUS

    def __init__(self, info: ModelInfo, instance_name: str, logging_on: bool = False):
        self.info = info
        self.name = instance_name
        self.logging_on = logging_on
        self.messages: list[str] = []  # warnings and errors the FMU logged
        self.lifecycle = Lifecycle()
        self.used = False  # whether a run has set it up since fmi2Instantiate or fmi2Reset
        self._tmp = tempfile.mkdtemp(prefix=f"cosim-{instance_name}-")
        self._load_slave(FMU2Slave, fmpy.platform)
        self.callbacks = make_callbacks(instance_name, self.messages)
        try:
            self.slave.instantiate(callbacks=self.callbacks, loggingOn=logging_on)
        except Exception:
            msg = self.messages[-1] if self.messages else "fmi2Instantiate returned NULL"
            self.slave.freeLibrary()
            self.slave = None
            self.close()
            raise FmuLoadError(f"{info.path}: instantiation failed: {msg}") from None
        self.component = c_void_p(self.slave.component)
        dll = self.slave.dll
        # fresh function objects without fmpy's argtypes: arguments are passed as ready ctypes
        self.c_get_real = dll["fmi2GetReal"]
        self.c_set_real = dll["fmi2SetReal"]
        self.c_get_integer = dll["fmi2GetInteger"]
        self.c_set_integer = dll["fmi2SetInteger"]
        self.c_get_boolean = dll["fmi2GetBoolean"]
        self.c_set_boolean = dll["fmi2SetBoolean"]
        self.c_do_step = dll["fmi2DoStep"]
        for f in (self.c_get_real, self.c_set_real, self.c_get_integer, self.c_set_integer,
                  self.c_get_boolean, self.c_set_boolean, self.c_do_step):
            f.restype = c_int
        # the other calls, with argtypes, for `call`
        self._fn = {}
        for name, args in _SIGNATURES.items():
            f = dll[name]
            f.argtypes = [c_void_p, *args]
            f.restype = None if name == "fmi2FreeInstance" else c_int
            self._fn[name] = f

    # ------------------------------------------------------------------ calls

    def _handle(self):
        return self.component

    def setup(self, stop_time: float) -> None:
        """fmi2SetupExperiment from t = 0 to ``stop_time``, no tolerance."""
        self.checked("fmi2SetupExperiment", 0.0, 0, 0.0, 0.0, 1, stop_time)

    def enter_initialization(self) -> None:
        self.checked("fmi2EnterInitializationMode", 0.0)

    def exit_initialization(self) -> None:
        self.checked("fmi2ExitInitializationMode", 0.0)

    def set_rounding(self, vrs) -> None:
        """FMI 2.0 has no Float32: no connection into it is rounded."""

    def loop_failed(self, call: str, status: int) -> None:
        """A stepping loop's direct call ``call`` returned ``status`` (above fmi2Warning)."""
        self.lifecycle.after(call, status)

    def set_values(self, type_: str, vrs: list[int], values: list) -> int:
        """One fmi2Set<type_> of ``values`` (Python numbers, bools or str); its status."""
        n = len(vrs)
        vr = (c_uint * n)(*vrs)
        if type_ == "Real":
            buf = (c_double * n)(*[float(v) for v in values])
        elif type_ in ("Integer", "Boolean"):
            buf = (c_int * n)(*[int(v) for v in values])
        elif type_ == "String":
            buf = (c_char_p * n)(*[str(v).encode("utf-8") for v in values])
        else:
            raise ValueError(f"no FMI 2.0 type {type_!r}")
        return self.call(f"fmi2Set{type_}", vr, n, buf)

    def terminated_by_itself(self) -> bool:
        """fmi2GetBooleanStatus(fmi2Terminated): whether the FMU asked to end the simulation
        (asked after fmi2DoStep returned fmi2Discard)."""
        value = c_int(0)
        if not self.lifecycle.allows("fmi2GetBooleanStatus"):
            return False
        status = self.call("fmi2GetBooleanStatus", FMI2_TERMINATED, byref(value))
        return status <= 1 and bool(value.value)

    # ------------------------------------------------------------------ end of a run



FMI2_TERMINATED = 3  # fmi2StatusKind fmi2Terminated
# argument types after the component of the calls made through FmuInstance.call
_SIGNATURES = {
    "fmi2SetupExperiment": [c_int, c_double, c_double, c_int, c_double],
    "fmi2EnterInitializationMode": [],
    "fmi2ExitInitializationMode": [],
    "fmi2Terminate": [],
    "fmi2Reset": [],
    "fmi2FreeInstance": [],
    "fmi2SetReal": [POINTER(c_uint), c_size_t, POINTER(c_double)],
    "fmi2SetInteger": [POINTER(c_uint), c_size_t, POINTER(c_int)],
    "fmi2SetBoolean": [POINTER(c_uint), c_size_t, POINTER(c_int)],
    "fmi2SetString": [POINTER(c_uint), c_size_t, POINTER(c_char_p)],
    "fmi2GetBooleanStatus": [c_int, POINTER(c_int)],
}
