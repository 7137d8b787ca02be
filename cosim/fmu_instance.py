"""One FMI 2.0 Co-Simulation FMU loaded through fmpy, with raw FMI entry points for the hot loop.

fmpy does the loading (``read_model_description``, ``extract``, ``FMU2Slave``); the master's
per-step calls go through the FMU's own C functions fetched from the loaded library with
minimal ctypes argument conversion, because fmpy's Python wrappers check status and build
arrays on every call (about 2 us each), which would dominate a 1 kHz co-simulation.
"""

from __future__ import annotations

import atexit
import logging
import os
import shutil
import tempfile
import threading
import zipfile
from ctypes import byref, c_int, c_void_p
from dataclasses import dataclass
from pathlib import Path

import fmpy
from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, fmi2StepFinishedTYPE)

from .errors import FmuLoadError

STATUS = {0: "fmi2OK", 1: "fmi2Warning", 2: "fmi2Discard", 3: "fmi2Error", 4: "fmi2Fatal",
          5: "fmi2Pending"}
_LOG_LEVEL = {0: logging.DEBUG, 1: logging.WARNING, 2: logging.WARNING, 3: logging.ERROR,
              4: logging.CRITICAL, 5: logging.INFO}


@dataclass
class VariableInfo:
    name: str
    vr: int
    type: str  # Real, Integer, Boolean, String (Enumeration counts as Integer)
    causality: str
    variability: str
    initial: str | None
    start: object
    unit: str | None
    description: str


# Reuse between runs in one process (the sweep's workers turn it on with keep_loaded_fmus()):
# model descriptions parsed once, FMUs extracted once and their binaries kept loaded (fmpy's
# FMU2Slave with its bound functions), keyed by the file's path, size and mtime (a rebuilt
# FMU is a new key). Each run still makes a fresh instance (fmi2Instantiate .. fmi2FreeInstance)
# from a loaded copy that no other live instance uses, so two instances never share one
# loaded binary (an FMU's globals stay per instance, as with a fresh extraction). Off by
# default: one-off runs stay exactly as before.
_REUSE = {"on": False}
_MD_CACHE: dict[tuple, object] = {}
_INFO_CACHE: dict[tuple, "ModelInfo"] = {}
_EXTRACTED: dict[tuple, list[tuple[str, object]]] = {}  # key -> free (folder, loaded slave)
_POOL_LOCK = threading.Lock()
_POOL_ROOT: list[str] = []


def keep_loaded_fmus(on: bool = True) -> None:
    """Reuse parsed model descriptions and extracted FMUs for the rest of this process."""
    _REUSE["on"] = on


def _file_key(path: Path) -> tuple:
    st = os.stat(path)
    return (str(Path(path).resolve()), st.st_size, st.st_mtime_ns)


def _read_model_description(path: Path):
    if not _REUSE["on"]:
        return fmpy.read_model_description(str(path), validate=False)
    key = _file_key(path)
    md = _MD_CACHE.get(key)
    if md is None:
        md = _MD_CACHE[key] = fmpy.read_model_description(str(path), validate=False)
    return md


def _take_extracted(path: Path) -> tuple[str, tuple | None, object]:
    """A folder holding the extracted FMU, the pool key to give it back under (None: a
    private copy, removed on close) and its still loaded FMU2Slave, if any."""
    if not _REUSE["on"]:
        tmp = tempfile.mkdtemp(prefix="cosim-fmu-")
        return fmpy.extract(str(path), unzipdir=tmp), None, None
    key = _file_key(path)
    with _POOL_LOCK:
        free = _EXTRACTED.setdefault(key, [])
        if free:
            folder, slave = free.pop()
            return folder, key, slave
        if not _POOL_ROOT:
            _POOL_ROOT.append(tempfile.mkdtemp(prefix="cosim-fmu-pool-"))
            atexit.register(shutil.rmtree, _POOL_ROOT[0], True)
    tmp = tempfile.mkdtemp(dir=_POOL_ROOT[0])
    return fmpy.extract(str(path), unzipdir=tmp), key, None


def _give_back(folder: str, key: tuple | None, slave=None) -> None:
    if key is None:
        shutil.rmtree(folder, ignore_errors=True)
    else:
        with _POOL_LOCK:
            _EXTRACTED.setdefault(key, []).append((folder, slave))


class ModelInfo:
    """What the master needs of a model description: variables by name, dependencies."""

    def __init__(self, path: Path):
        self.path = Path(path)
        if not self.path.exists():
            raise FmuLoadError(f"{self.path}: FMU file not found")
        if _REUSE["on"]:  # the same file read before in this process: share what was read
            cached = _INFO_CACHE.get(_file_key(self.path))
            if cached is not None:
                self.__dict__.update(cached.__dict__)
                self.path = Path(path)
                return
        try:
            md = _read_model_description(self.path)
        except (zipfile.BadZipFile, KeyError, OSError) as e:
            raise FmuLoadError(f"{self.path}: not a valid FMU (expected a zip with "
                               f"modelDescription.xml): {e}") from None
        except Exception as e:  # fmpy raises plain Exceptions on bad XML
            raise FmuLoadError(f"{self.path}: cannot read modelDescription.xml: "
                               f"{str(e).splitlines()[0]}") from None
        if md.fmiVersion != "2.0":
            raise FmuLoadError(f"{self.path}: FMI {md.fmiVersion} FMU; only FMI 2.0 is supported")
        if md.coSimulation is None:
            raise FmuLoadError(f"{self.path}: not a Co-Simulation FMU (Model Exchange only)")
        self.md = md
        self.model_identifier = md.coSimulation.modelIdentifier
        self.variables: dict[str, VariableInfo] = {}
        for v in md.modelVariables:
            t = "Integer" if v.type == "Enumeration" else v.type
            self.variables[v.name] = VariableInfo(
                v.name, v.valueReference, t, v.causality, v.variability, v.initial, v.start,
                v.unit or (v.declaredType.unit if v.declaredType is not None else None),
                v.description or "")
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
        if _REUSE["on"]:
            _INFO_CACHE[_file_key(self.path)] = self

    def names(self, causality: str | None = None) -> list[str]:
        return [n for n, v in self.variables.items() if causality in (None, v.causality)]

    def vectors(self) -> dict[str, list[str]]:
        """'q' -> ['q[1]', ..., 'q[n]'] for every Modelica-style vector in the FMU (computed
        once: resolution asks for it per name)."""
        cached = self.__dict__.get("_vectors")
        if cached is None:
            cached = self._vectors = self._find_vectors()
        return cached

    def _find_vectors(self) -> dict[str, list[str]]:
        out: dict[str, list[tuple[int, str]]] = {}
        for n in self.variables:
            if n.endswith("]") and "[" in n:
                base, idx = n[:-1].rsplit("[", 1)
                if idx.isdigit():
                    out.setdefault(base, []).append((int(idx), n))
        return {b: [n for _, n in sorted(items)] for b, items in out.items()}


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


class FmuInstance:
    """An instantiated FMU: fmpy's FMU2Slave plus raw C entry points and its log messages."""

    def __init__(self, info: ModelInfo, instance_name: str, logging_on: bool = False):
        self.info = info
        self.name = instance_name
        self.messages: list[str] = []  # warnings and errors the FMU logged
        self._tmp, self._pool_key = None, None
        try:
            unzipdir, self._pool_key, loaded = _take_extracted(info.path)
        except Exception as e:
            raise FmuLoadError(f"{info.path}: cannot extract the FMU: {e}") from None
        self._tmp = unzipdir
        if loaded is not None:  # the binary is still loaded from an earlier run: reuse it
            loaded.instanceName = instance_name
            self.slave = loaded
        else:
            try:
                self.slave = FMU2Slave(guid=info.md.guid, unzipDirectory=unzipdir,
                                       modelIdentifier=info.model_identifier,
                                       instanceName=instance_name)
            except Exception as e:
                self.close()
                raise FmuLoadError(f"{info.path}: cannot load its binary for this platform "
                                   f"({fmpy.platform}): {str(e).splitlines()[0]}") from None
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
        self.c_do_step = dll["fmi2DoStep"]
        for f in (self.c_get_real, self.c_set_real, self.c_do_step):
            f.restype = c_int

    def last_message(self) -> str:
        return self.messages[-1] if self.messages else ""

    def close(self) -> None:
        slave = getattr(self, "slave", None)
        keep = None
        if slave is not None:
            try:
                slave.terminate()
            except Exception:
                pass
            if self._pool_key is not None:
                try:  # fmi2FreeInstance alone: fmpy's freeInstance() also unloads the library
                    slave.fmi2FreeInstance(slave.component)
                except Exception:
                    pass
                keep = slave  # stays loaded for the next instance of this FMU in this process
            else:
                try:
                    slave.freeInstance()
                except Exception:
                    pass
                try:
                    slave.freeLibrary()
                except Exception:
                    pass
            self.slave = None
        if self._tmp is not None:
            _give_back(self._tmp, self._pool_key, keep)
            self._tmp = None
