"""Any FMI 2.0 co-simulation FMU as a component, through FMPy.

Scalar variables named ``x[1]..x[n]`` become one vector variable ``x`` of size ``n``, so our own
FMUs connect exactly like the native components; other FMUs' scalars connect by name.
Every FMU call goes through :meth:`FmuComponent._call`, which turns a bad status into a
:class:`~cosim.core.errors.ComponentFailure` naming the FMU, the time and the FMU's own log messages.
"""

from __future__ import annotations

import atexit
import os
import signal
import shutil
import tempfile
import threading
import zipfile
from collections import deque
from pathlib import Path
from typing import Any

import numpy as np

from .component import Component
from .errors import ComponentFailure, FMUError
from .variables import Variable, choices_in, vector_index

_STATUS = {0: "OK", 1: "Warning", 2: "Discard", 3: "Error", 4: "Fatal", 5: "Pending"}


#: archive limits, checked before anything is extracted (raise them with these environment variables)
MAX_BYTES = int(os.environ.get("COSIM_MAX_ARCHIVE_BYTES", 512 * 2**20))
MAX_MEMBERS = int(os.environ.get("COSIM_MAX_ARCHIVE_MEMBERS", 20_000))


def safe_extract(path: str | Path, target: Path | None = None, kind: str = "FMU",
                 required: str = "modelDescription.xml") -> Path:
    """Unzip an FMU (or SSP), refusing non-zips, absolute paths, ``..`` and links (zip slip), and
    archives whose members would unpack to more than :data:`MAX_BYTES` or number more than
    :data:`MAX_MEMBERS` (a zip bomb): nothing is written unless every member passes."""
    path = Path(path)
    if not path.is_file():
        raise FMUError(f"{path}: no such {kind} file")
    if not zipfile.is_zipfile(path):
        raise FMUError(f"{path}: not an {kind} (not a zip archive)")
    with zipfile.ZipFile(path) as z:
        infos = z.infolist()
        total = sum(i.file_size for i in infos)
        if len(infos) > MAX_MEMBERS or total > MAX_BYTES:
            raise FMUError(f"{path}: refusing to extract: {len(infos)} members, {total / 2**20:.0f} MiB unpacked "
                           f"(limits {MAX_MEMBERS} members, {MAX_BYTES / 2**20:.0f} MiB; raise "
                           "COSIM_MAX_ARCHIVE_MEMBERS or COSIM_MAX_ARCHIVE_BYTES if you trust it)")
    target = Path(tempfile.mkdtemp(prefix="cosim_fmu_")) if target is None else target
    root = target.resolve()
    with zipfile.ZipFile(path) as z:
        for info in z.infolist():
            name = info.filename
            dest = (root / name).resolve()
            is_link = (info.external_attr >> 16) & 0o170000 == 0o120000
            if name.startswith(("/", "\\")) or ".." in Path(name).parts or not dest.is_relative_to(root) or is_link:
                shutil.rmtree(target, ignore_errors=True)
                raise FMUError(f"{path}: refusing to extract {name!r}: it points outside the {kind} folder "
                               "(zip slip)")
        if required not in z.namelist():
            shutil.rmtree(target, ignore_errors=True)
            raise FMUError(f"{path}: not an {kind} (no {required})")
        z.extractall(root)
    return target


_extracted: dict[Path, Path] = {}


def _cleanup() -> None:
    for d in _extracted.values():
        shutil.rmtree(d, ignore_errors=True)


atexit.register(_cleanup)


def open_fmu(path: str | Path):
    """``(unzip_dir, model_description)`` for an FMI 2.0 or 3.0 co-simulation FMU (extracted once per process)."""
    from fmpy import read_model_description

    path = Path(path).resolve()
    key = path
    if key not in _extracted or not _extracted[key].exists():
        _extracted[key] = safe_extract(path)
    unzip = _extracted[key]
    import xml.etree.ElementTree as ET

    try:
        version = ET.parse(unzip / "modelDescription.xml").getroot().get("fmiVersion")
    except ET.ParseError as exc:
        raise FMUError(f"{path}: modelDescription.xml is not XML: {exc}") from None
    if version not in ("2.0", "3.0"):
        raise FMUError(f"{path}: FMI version {version}, only FMI 2.0 and 3.0 co-simulation FMUs are supported")
    try:
        md = read_model_description(str(unzip), validate=False)
    except Exception as exc:
        raise FMUError(f"{path}: cannot read its modelDescription.xml (FMI version {version}): {exc}") from None
    if md.fmiVersion != version:
        raise FMUError(f"{path}: FMI version {md.fmiVersion}, only FMI 2.0 and 3.0 co-simulation FMUs are supported")
    if version == "3.0" and ET.parse(unzip / "modelDescription.xml").getroot().find("ModelVariables/ScalarVariable") is not None:
        raise FMUError(f"{path}: FMI version 3.0 declared, but its variables are FMI 2.0 ScalarVariables")
    if md.coSimulation is None:
        raise FMUError(f"{path}: not a co-simulation FMU (model exchange only)")
    return unzip, md


def _is_fmi3(md) -> bool:
    return str(md.fmiVersion).startswith("3")


def _array_size(md, sv) -> int:
    """The number of entries of an FMI 3.0 array variable (its dimensions' fixed or structural sizes)."""
    by_vr = {v.valueReference: v for v in md.modelVariables}
    n = 1
    for d in sv.dimensions:
        size = d.start if d.start is not None else getattr(by_vr.get(d.valueReference), "start", None)
        n *= int(size)
    return n


def _starts(sv, n: int) -> tuple[float, ...] | float:
    if n == 1:
        return _start(sv)
    try:
        vals = [float(x) for x in str(sv.start).split()] if sv.start not in (None, "") else []
    except ValueError:
        vals = []
    return tuple(vals) if len(vals) == n else 0.0


def fmu_variables(md) -> tuple[list[Variable], dict[str, Any]]:
    """Group scalars ``x[j]`` into vectors (an FMI 3.0 array is one already):
    ``(variables, parameters_by_name)``. Inputs and outputs are real-valued (FMI 3.0: ``Float64``)."""
    groups: dict[tuple[str, str], dict[int, Any]] = {}
    params = {}
    out = []
    fmi3 = _is_fmi3(md)
    for sv in md.modelVariables:
        if sv.causality == "parameter":
            params[sv.name] = sv
            continue
        if sv.causality not in ("input", "output"):
            continue
        if fmi3 and sv.type != "Float64":
            continue  # exchanged values are reals (our masters move Float64 only)
        if fmi3 and sv.dimensions:
            n = _array_size(md, sv)
            out.append(Variable(sv.name, sv.causality, n, sv.unit or "", sv.description or "", _starts(sv, n)))
            continue
        base, idx = vector_index(sv.name)
        groups.setdefault((base, sv.causality), {})[idx if idx is not None else -1] = sv
    for (base, causality), entries in groups.items():
        if -1 in entries:
            sv = entries[-1]
            out.append(Variable(base, causality, 1, sv.unit or "", sv.description or "", _start(sv)))
            continue
        n = max(entries) + 1
        if sorted(entries) != list(range(n)):
            raise FMUError(f"{md.modelName}: vector {base!r} has gaps in its indices {sorted(i + 1 for i in entries)}")
        svs = [entries[j] for j in range(n)]
        out.append(Variable(base, causality, n, tuple(s.unit or "" for s in svs), svs[0].description or "",
                            tuple(_start(s) for s in svs)))
    return out, params


def _start(sv) -> float:
    try:
        return float(sv.start) if sv.start not in (None, "") else 0.0
    except (TypeError, ValueError):
        return 0.0


def expand_parameters(md, given: dict[str, Any], where: str) -> list[tuple[Any, Any]]:
    """``(scalar_variable, value)`` for each given parameter: a vector name (``eta0``) expands to
    its scalars ``eta0[1]..`` (a single value broadcasts), a scalar name (``eta0[2]``) is itself."""
    by_name = {sv.name: sv for sv in md.modelVariables}
    params = [sv.name for sv in md.modelVariables if sv.causality == "parameter"]
    out = []
    for key, value in given.items():
        if key in by_name and getattr(by_name[key], "dimensions", None):  # an FMI 3.0 array parameter
            sv = by_name[key]
            n = _array_size(md, sv)
            vals = list(np.ravel(value)) if np.ndim(value) else [value] * n
            if len(vals) != n:
                raise FMUError(f"{where}: parameter {key!r} has {n} entries, got {len(vals)} values")
            for v in vals:
                if not _fits(sv.type, v):
                    raise FMUError(f"{where}: parameter {key!r} = {value!r}: the FMU declares it {sv.type}")
            out.append((sv, vals))
            continue
        if key in by_name:
            items = [(key, value)]
        else:
            n = len([k for k in params if vector_index(k)[0] == key])
            if n == 0:
                names = sorted({vector_index(k)[0] for k in params})
                raise FMUError(f"{where}: no parameter {key!r}; parameters: {', '.join(names)}")
            if isinstance(value, str):
                vals = [value] * n
            else:
                arr = np.asarray(value, dtype=object).ravel() if np.ndim(value) else np.asarray([value] * n, dtype=object)
                if arr.size != n:
                    raise FMUError(f"{where}: parameter {key!r} has {n} entries, got {arr.size} values")
                vals = list(arr)
            items = [(f"{key}[{j + 1}]", vals[j]) for j in range(n)]
        for scalar, v in items:
            sv = by_name[scalar]
            if sv.causality not in ("parameter", "input"):
                raise FMUError(f"{where}: {scalar!r} is a {sv.causality}, not a parameter")
            choices = choices_in(sv.description) if _KIND.get(sv.type) == "Integer" else None
            if choices is not None and isinstance(v, str):  # a choice travels as its index (Param.fmi_kind)
                if v not in choices:
                    raise FMUError(f"{where}: parameter {scalar!r} = {v!r}: allowed values are "
                                   f"{', '.join(map(repr, choices))}")
                v = choices.index(v)
            if not _fits(sv.type, v):
                raise FMUError(f"{where}: parameter {scalar!r} = {v!r}: the FMU declares it {sv.type}")
            out.append((sv, v))
    return out


#: FMI 2.0 and 3.0 type names -> the kind of Python value they take
_KIND = {"Real": "Real", "Float64": "Real", "Float32": "Real", "Integer": "Integer", "Enumeration": "Integer",
         **{f"{u}Int{b}": "Integer" for u in ("", "U") for b in (8, 16, 32, 64)}, "Boolean": "Boolean",
         "String": "String"}


def _fits(fmi_type: str, v: Any) -> bool:
    """Whether a value is one of an FMI type (strictly: a string is never a number, a bool never a Real)."""
    fmi_type = _KIND.get(fmi_type, fmi_type)
    if fmi_type == "Real":
        return isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, (bool, np.bool_))
    if fmi_type == "Integer":
        return isinstance(v, (int, np.integer)) and not isinstance(v, (bool, np.bool_))
    if fmi_type == "Boolean":
        return isinstance(v, (bool, np.bool_))
    return isinstance(v, str)


class _SignalGate:
    """Ctrl-C (SIGINT) and SIGTERM are held while an FMU call runs, and raised when it returns.

    A pythonfmu slave runs in our own interpreter: a KeyboardInterrupt raised inside its Python code
    reaches pythonfmu's C++ side, which ends the call with fmi2Fatal (and a later call into that
    instance can crash the process). Held, the signal is delivered to the handler that was in place
    (the CLI's: KeyboardInterrupt) in our code right after the FMU returns, so the run ends as
    interrupted with its log closed. Installed while FMU components exist, in the main thread only."""

    def __init__(self) -> None:
        self.depth = 0
        self.pending: list[int] = []
        self.users = 0
        self.saved: dict[int, object] = {}

    def _hold(self, signum, frame) -> None:
        if self.depth > 0:
            self.pending.append(signum)
            return
        handler = self.saved.get(signum, signal.SIG_DFL)
        if callable(handler):
            handler(signum, frame)
        elif handler != signal.SIG_IGN:  # the default action (SIGTERM: end the process)
            signal.signal(signum, signal.SIG_DFL)
            signal.raise_signal(signum)

    def acquire(self) -> None:
        if threading.current_thread() is not threading.main_thread():
            return
        if self.users == 0:
            for sig in (signal.SIGINT, signal.SIGTERM):
                self.saved[sig] = signal.getsignal(sig)
                signal.signal(sig, self._hold)
        self.users += 1

    def release(self) -> None:
        if self.users == 0 or threading.current_thread() is not threading.main_thread():
            return
        self.users -= 1
        if self.users == 0:
            for sig, handler in self.saved.items():
                if signal.getsignal(sig) == self._hold:
                    signal.signal(sig, handler)
            self.saved.clear()

    def deliver(self) -> None:
        """After an FMU call: raise what arrived during it."""
        if self.pending and self.depth == 0:
            signum = self.pending[0]
            self.pending.clear()
            self._hold(signum, None)


_GATE = _SignalGate()


class FmuComponent(Component):
    """One FMU instance. ``parameters`` maps names (``amplitude``, ``eta0`` for a vector,
    ``eta0[2]`` for one entry) to values, set before initialization."""

    def __init__(self, name: str, path: str | Path, parameters: dict[str, Any] | None = None,
                 sampled: bool = False):
        self.path = Path(path)
        self.unzip, self.md = open_fmu(path)
        variables, self._param_vars = fmu_variables(self.md)
        super().__init__(name, variables)
        self.sampled = sampled
        self._by_name = {sv.name: sv for sv in self.md.modelVariables}
        self.parameters = expand_parameters(self.md, parameters or {}, f"{self.path.name} ({name})")
        self._in_vars = [v for v in variables if v.causality == "input"]
        self._out_vars = [v for v in variables if v.causality == "output"]
        self._log: deque[str] = deque(maxlen=20)
        self._fmu = None
        self._stepping = False
        self._gated = False

    # --- FMI calls through one chokepoint --------------------------------------------------------
    def _logger(self, env, instance, status, category, message):
        text = message.decode(errors="replace") if message else ""
        self._log.append(f"[{_STATUS.get(status, status)}] {text}")

    def _call(self, what: str, fn, *args, t: float = 0.0) -> None:
        from fmpy.fmi1 import FMICallException

        try:
            _GATE.depth += 1
            try:
                fn(*args)
            finally:
                _GATE.depth -= 1
            if _GATE.pending:
                _GATE.deliver()
        except FMICallException as exc:
            if _GATE.pending:  # the signal, not the FMU's answer to it, ends the run
                _GATE.deliver()
            log = "; ".join(self._log) or "no log message"
            raise ComponentFailure(self.name, t, f"FMU {self.path.name}: {what} returned "
                                   f"{_STATUS.get(exc.status, exc.status)}: {log}") from None
        except Exception as exc:
            if _GATE.pending:
                _GATE.deliver()
            log = "; ".join(self._log)
            raise ComponentFailure(self.name, t, f"FMU {self.path.name}: {what} failed: {exc}"
                                   + (f": {log}" if log else "")) from None

    def _new_slave(self, slave_class, start_time: float):
        """The FMPy slave of this FMU (``FMU2Slave``/``FMU3Slave``), with the signal gate held."""
        self._t0 = start_time
        if not self._gated:
            _GATE.acquire()
            self._gated = True
        md = self.md
        self._fmu = slave_class(guid=md.guid, unzipDirectory=str(self.unzip),
                                modelIdentifier=md.coSimulation.modelIdentifier, instanceName=self.name)
        return self._fmu

    def setup(self, start_time: float) -> None:
        from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, defaultCallbacks

        fmu = self._new_slave(FMU2Slave, start_time)
        cb = fmi2CallbackFunctions()
        cb.logger = self._logger_ref = fmi2CallbackLoggerTYPE(self._logger)
        cb.allocateMemory = defaultCallbacks.allocateMemory
        cb.freeMemory = defaultCallbacks.freeMemory
        self._callbacks = cb
        self._call("fmi2Instantiate", fmu.instantiate, False, cb, True, t=start_time)
        self._call("fmi2SetupExperiment", fmu.setupExperiment, None, start_time, t=start_time)
        for sv, v in self.parameters:
            setter = {"Real": fmu.setReal, "Integer": fmu.setInteger, "Boolean": fmu.setBoolean,
                      "String": fmu.setString}[sv.type]
            val = {"Real": float, "Integer": int, "Boolean": bool, "String": str}[sv.type](v)
            self._call(f"set {sv.name}", setter, [sv.valueReference], [val], t=start_time)
        self._call("fmi2EnterInitializationMode", fmu.enterInitializationMode, t=start_time)
        # fixed arrays for the per-step exchange (no allocation per step)
        from fmpy.fmi2 import fmi2Real, fmi2ValueReference

        def vrs(vars_):
            refs = [self._by_name[s].valueReference for v in vars_ for s in v.scalar_names()]
            return (fmi2ValueReference * len(refs))(*refs), len(refs)

        self._vr_in, self._n_in = vrs(self._in_vars)
        self._vr_out, self._n_out = vrs(self._out_vars)
        self._c_in = (fmi2Real * max(1, self._n_in))()
        self._c_out = (fmi2Real * max(1, self._n_out))()
        self._np_in = np.ctypeslib.as_array(self._c_in)
        self._np_out = np.ctypeslib.as_array(self._c_out)
        self._slices = []
        k = 0
        for v in self._out_vars:
            self._slices.append((self.outputs[v.name], k, k + v.size))
            k += v.size
        self._get(start_time)

    def _set(self, t: float) -> None:
        if self._n_in:
            k = 0
            for v in self._in_vars:
                self._np_in[k:k + v.size] = self.inputs[v.name]
                k += v.size
            self._call("fmi2SetReal", self._fmu.fmi2SetReal, self._fmu.component, self._vr_in, self._n_in,
                       self._c_in, t=t)

    def _get(self, t: float) -> None:
        if self._n_out:
            self._call("fmi2GetReal", self._fmu.fmi2GetReal, self._fmu.component, self._vr_out, self._n_out,
                       self._c_out, t=t)
            for buf, a, b in self._slices:
                buf[:] = self._np_out[a:b]
            if not np.isfinite(self._np_out[:self._n_out]).all():
                raise ComponentFailure(self.name, t, f"FMU {self.path.name}: non-finite output")

    #: the FMI functions' prefix in failure messages
    _fmi = "fmi2"

    def initialize(self, t0: float) -> None:
        self._set(t0)
        self._call(f"{self._fmi}ExitInitializationMode", self._fmu.exitInitializationMode, t=t0)
        self._stepping = True
        self._get(t0)

    def _step_call(self, t: float, h: float) -> None:
        self._call("fmi2DoStep", self._fmu.fmi2DoStep, self._fmu.component, t, h, 1, t=t)

    def do_step(self, t: float, h: float) -> None:
        self._set(t)
        self._step_call(t, h)
        self._get(t + h)

    def terminate(self) -> None:
        fmu, self._fmu = self._fmu, None
        if fmu is not None:
            if self._stepping:  # fmi2Terminate is only allowed after initialization (FMI 2.0, 4.2.4)
                try:
                    fmu.terminate()
                except Exception:
                    pass
            try:
                fmu.freeInstance()
            except Exception:
                pass
        if self._gated:
            self._gated = False
            _GATE.release()




class Fmu3Component(FmuComponent):
    """One FMI 3.0 co-simulation FMU instance (FMPy's ``FMU3Slave``): arrays are one variable each,
    parameters are set in initialization mode (FMI 3.0 has no setupExperiment), values move as Float64."""

    _fmi = "fmi3"

    def _logger3(self, env, status, category, message):  # FMI 3.0's callback has no instance name
        self._logger(env, None, status, category, message)

    def setup(self, start_time: float) -> None:
        from fmpy.fmi3 import FMU3Slave

        fmu = self._new_slave(FMU3Slave, start_time)
        self._call("fmi3InstantiateCoSimulation", fmu.instantiate, False, True, False, False, self._logger3,
                   t=start_time)
        for sv, v in self.parameters:  # setFloat64, setInt32, setBoolean, setString, ... by the declared type
            conv = {"Real": float, "Integer": int, "Boolean": bool, "String": str}[_KIND[sv.type]]
            vals = [conv(x) for x in (v if isinstance(v, list) else [v])]
            self._call(f"set {sv.name}", getattr(fmu, f"set{sv.type}"), [sv.valueReference], vals, t=start_time)
        self._call("fmi3EnterInitializationMode", fmu.enterInitializationMode, None, start_time, None, t=start_time)
        self._vr3_in = [self._by_name[v.name].valueReference for v in self._in_vars]
        self._vr3_out = [self._by_name[v.name].valueReference for v in self._out_vars]
        self._n_in = sum(v.size for v in self._in_vars)
        self._n_out = sum(v.size for v in self._out_vars)
        self._get(start_time)

    def _set(self, t: float) -> None:
        if self._n_in:
            values = np.concatenate([self.inputs[v.name] for v in self._in_vars]).tolist()
            self._call("fmi3SetFloat64", self._fmu.setFloat64, self._vr3_in, values, t=t)

    def _get(self, t: float) -> None:
        if self._n_out:
            got: list = []
            self._call("fmi3GetFloat64", lambda: got.extend(self._fmu.getFloat64(self._vr3_out, self._n_out)), t=t)
            vals = np.asarray(got)
            k = 0
            for v in self._out_vars:
                self.outputs[v.name][:] = vals[k:k + v.size]
                k += v.size
            if not np.isfinite(vals).all():
                raise ComponentFailure(self.name, t, f"FMU {self.path.name}: non-finite output")

    def _step_call(self, t: float, h: float) -> None:
        self._call("fmi3DoStep", self._fmu.doStep, t, h, True, t=t)


def fmu_component(name: str, path: str | Path, parameters: dict[str, Any] | None = None,
                  sampled: bool = False) -> FmuComponent:
    """The component of an FMU file, FMI 2.0 or 3.0 (read from its model description)."""
    _, md = open_fmu(path)
    cls = Fmu3Component if _is_fmi3(md) else FmuComponent
    return cls(name, path, parameters, sampled)
