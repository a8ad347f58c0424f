"""Any FMI 2.0 or 3.0 co-simulation FMU as a component, through FMPy (model exchange: cosim.core.fmu_me).

The life cycle is the one the standards draw (FMI 2.0 section 4.2.4, FMI 3.0 section 4.1):
:meth:`~FmuComponent.setup` instantiates, sets up the experiment and the parameters and enters
initialization mode once; :meth:`~FmuComponent.initialize` sets inputs and gets outputs *inside*
initialization mode, as often as the master's initial exchange needs; :meth:`~FmuComponent.exit_initialization`
leaves it once; then ``do_step``. Every numeric type moves (one ctypes buffer per FMI type, viewed
as numpy); String and Binary outputs are read into :attr:`FmuComponent.text_outputs` for the log.
Every FMU call goes through :meth:`FmuComponent._call`, which turns a bad status into a
:class:`~cosim.core.errors.ComponentFailure` naming the FMU, the time and the FMU's own log messages;
a request to end the simulation becomes :class:`~cosim.core.errors.SimulationTerminated`.
"""

from __future__ import annotations

import weakref
from collections import deque
from pathlib import Path
from typing import Any

import numpy as np

from .component import Component
from .errors import ComponentFailure, FMUError, SimulationTerminated
from .fmu_archive import open_fmu, safe_extract, single_instance  # noqa: F401  (re-exported)
from .fmu_variables import expand_parameters, fmu_variables, is_fmi3, text_variables  # noqa: F401
from .signals import GATE
from .variables import Causality, Variable, vector_index

_STATUS = {0: "OK", 1: "Warning", 2: "Discard", 3: "Error", 4: "Fatal", 5: "Pending"}


#: FMUs that declare canBeInstantiatedOnlyOncePerProcess: file -> the component holding it
_SINGLE: "weakref.WeakValueDictionary[Path, FmuComponent]" = weakref.WeakValueDictionary()


class _Exchange:
    """The values of one FMI type moved in one call: value references, a ctypes buffer and its numpy view,
    and where each variable's entries sit in it."""

    def __init__(
        self,
        type_: str,
        get,
        set_,
        ctype,
        vr_type,
        refs: list[int],
        slices: list[tuple[str, int, int]],
        n: int,
        fmi3: bool,
    ):
        self.type, self.get_fn, self.set_fn, self.fmi3 = type_, get, set_, fmi3
        self.vr = (vr_type * len(refs))(*refs)
        self.nvr = len(refs)
        self.buf = (ctype * max(1, n))()
        self.view = np.ctypeslib.as_array(self.buf)[:n]
        self.slices = slices
        self.n = n
        self.integer = np.issubdtype(self.view.dtype, np.integer)
        self.boolean = self.view.dtype == np.bool_

    def args(self, component) -> tuple:
        return (component, self.vr, self.nvr, self.buf) + ((self.n,) if self.fmi3 else ())


class FmuComponent(Component):
    """One FMU instance: FMI 2.0 here, FMI 3.0 in :class:`Fmu3Component` (which overrides only the calls
    that differ). ``parameters`` maps names (``amplitude``, ``eta0`` for a vector,
    ``eta0[2]`` for one entry, an input's name for its value while unconnected) to values, set
    before initialization. ``label`` is how messages name the file."""

    #: the FMI functions' prefix in failure messages
    _fmi = "fmi2"
    #: the model description's interface this class drives
    _interface = "coSimulation"

    def __init__(
        self,
        name: str,
        path: str | Path,
        parameters: dict[str, Any] | None = None,
        sampled: bool = False,
        label: str | None = None,
    ):
        self.path = Path(path)
        self.label = label or self.path.name
        self.unzip, self.md = open_fmu(path, label)
        if getattr(self.md, self._interface) is None:
            this, other = (
                ("co-simulation", "model exchange")
                if self._interface == "coSimulation"
                else ("model-exchange", "co-simulation")
            )
            raise FMUError(
                f"{self.label}: not a {this} FMU (it offers {other} only); fmu_component picks the interface it has"
            )
        given = dict(parameters or {})
        variables, self._param_vars = fmu_variables(self.md, given)
        super().__init__(name, variables)
        self.text_variables = {n: sv.type for n, sv in text_variables(self.md).items()}
        self.sampled = sampled
        self._by_name = {sv.name: sv for sv in self.md.modelVariables}
        values = expand_parameters(self.md, given, f"{self.label} ({name})")
        # an input given a value holds it until a connection drives it (numbers: its start in our buffer)
        self.parameters = [(sv, v) for sv, v in values if sv.causality != "input"]
        self.input_values = [(sv, v) for sv, v in values if sv.causality == "input"]
        #: the inputs connections feed (None until the master says: then every input is treated as fed)
        self.fed: frozenset[str] | None = None
        for sv, v in self.input_values:
            if sv.name in self.inputs:
                self.inputs[sv.name][:] = v
            elif sv.name not in self.text_variables:
                base, idx = vector_index(sv.name)
                self.inputs[base][idx] = v
        self.text_outputs: dict[str, Any] = {
            n: None for n, sv in text_variables(self.md).items() if sv.causality == "output"
        }
        #: what the FMU logged with Warning status: (t, message), for the run's events
        self.warnings: list[tuple[float, str]] = []
        self._log: deque[str] = deque(maxlen=20)
        self._fmu: Any = None  # fmpy's FMU2Slave / FMU3Slave (untyped) once set up
        self._stepping = False
        self._gated = False
        self._done = False
        self._errors = 0  # Error and Fatal messages logged (a Discard that logged one is a failure)
        self._t = 0.0
        if single_instance(self.unzip):
            holder = _SINGLE.get(self.path.resolve())
            if holder is not None and not holder._done:
                raise FMUError(
                    f"{self.label}: canBeInstantiatedOnlyOncePerProcess = true, and component "
                    f"{holder.name!r} already instantiates it; use it once per run"
                )
            _SINGLE[self.path.resolve()] = self

    # --- FMI calls through one chokepoint --------------------------------------------------------
    def _logger(self, env, instance, status, category, message):
        text = message.decode(errors="replace") if message else ""
        self._log.append(f"[{_STATUS.get(status, status)}] {text}")
        if status == 1:
            self.warnings.append((self._t, text))
        elif status >= 3:
            self._errors += 1

    def _call(self, what: str, fn, *args, t: float = 0.0):
        from fmpy.fmi1 import FMICallException

        self._t = t
        try:
            GATE.depth += 1
            try:
                return fn(*args)
            finally:
                GATE.depth -= 1
                if GATE.pending:  # the signal, not the FMU's answer to it, ends the run
                    GATE.deliver()
        except FMICallException as exc:
            if exc.status == 2 and what.endswith("DoStep"):
                raise  # Discard: the step's caller asks whether the FMU terminated
            log = "; ".join(self._log) or "no log message"
            raise ComponentFailure(
                self.name, t, f"FMU {self.label}: {what} returned {_STATUS.get(exc.status, exc.status)}: {log}"
            ) from None
        except (ComponentFailure, SimulationTerminated):
            raise
        except Exception as exc:
            log = "; ".join(self._log)
            raise ComponentFailure(
                self.name, t, f"FMU {self.label}: {what} failed: {exc}" + (f": {log}" if log else "")
            ) from None

    def _new_slave(self, slave_class, start_time: float):
        """The FMPy slave of this FMU (``FMU2Slave``/``FMU3Slave``), with the signal gate held."""
        return self._new_instance(slave_class, self.md.coSimulation.modelIdentifier, start_time)

    def _new_instance(self, fmpy_class, model_identifier: str, start_time: float):
        """An FMPy object of the FMU's binary (a slave, or a model-exchange model), with the signal gate held."""
        self._t0 = start_time
        if not self._gated:
            GATE.acquire()
            self._gated = True
        self._fmu = fmpy_class(
            guid=self.md.guid,
            unzipDirectory=str(self.unzip),
            modelIdentifier=model_identifier,
            instanceName=self.name,
        )
        return self._fmu

    # --- values of every type ----------------------------------------------------------------------
    #: FMI 2.0 type -> the type of its get/set functions
    _TYPE = {"Real": "Real", "Integer": "Integer", "Enumeration": "Integer", "Boolean": "Boolean"}

    def _refs(self, v: Variable) -> list[int]:
        return [self._by_name[s].valueReference for s in v.scalar_names()]

    def _exchanges(self, causality: Causality, only: frozenset[str] | None = None) -> list[_Exchange]:
        from fmpy import fmi2

        ctypes_of = {"Real": fmi2.fmi2Real, "Integer": fmi2.fmi2Integer, "Boolean": fmi2.fmi2Boolean}
        return self._build_exchanges(causality, ctypes_of, fmi2.fmi2ValueReference, "fmi2", only)

    def _build_exchanges(
        self, causality: Causality, ctypes_of: dict, vr_type, prefix: str, only: frozenset[str] | None = None
    ) -> list[_Exchange]:
        """The calls that move the variables of ``causality`` (those named in ``only``, where given),
        one per FMI type."""
        by: dict[str, tuple[list[int], list[tuple[str, int, int]], list[int]]] = {}
        for v in self.of(causality):
            if only is not None and v.name not in only:
                continue
            t = self._TYPE[v.fmi_type]  # type: ignore[index]  # an FMU's variables all carry their FMI type
            refs, slices, n = by.setdefault(t, ([], [], [0]))
            refs += self._refs(v)
            slices.append((v.name, n[0], n[0] + v.size))
            n[0] += v.size
        out = []
        for t, (refs, slices, n) in by.items():
            out.append(
                _Exchange(
                    t,
                    getattr(self._fmu, f"{prefix}Get{t}"),
                    getattr(self._fmu, f"{prefix}Set{t}"),
                    ctypes_of[t],
                    vr_type,
                    refs,
                    slices,
                    n[0],
                    prefix == "fmi3",
                )
            )
        return out

    def connect_inputs(self, fed: frozenset[str]) -> None:
        self.fed = fed

    def _set(self, t: float, exchanges: list[_Exchange] | None = None) -> None:
        """The inputs connections feed, from their buffers: only those, so an input the FMU was given
        once (or left at its start) is never set again (FMPy's way; a model may take a set input as
        its state, crane-fmu's do). ``exchanges``: others instead."""
        for ex in self._ins if exchanges is None else exchanges:
            for name, a, b in ex.slices:
                x = self.inputs[name]
                ex.view[a:b] = (x != 0) if ex.boolean else np.rint(x) if ex.integer else x
            self._call(f"{self._fmi}Set{ex.type}", ex.set_fn, *ex.args(self._fmu.component), t=t)

    def _get(self, t: float) -> None:
        for ex in self._outs:
            self._call(f"{self._fmi}Get{ex.type}", ex.get_fn, *ex.args(self._fmu.component), t=t)
            for name, a, b in ex.slices:
                self.outputs[name][:] = ex.view[a:b]
            if not (ex.integer or ex.boolean) and not np.isfinite(ex.view).all():
                bad = [name for name, a, b in ex.slices if not np.isfinite(ex.view[a:b]).all()]
                raise ComponentFailure(self.name, t, f"FMU {self.label}: non-finite output {', '.join(bad)}")
        if self.text_outputs:
            self._get_text(t)

    def _get_text(self, t: float) -> None:
        names = list(self.text_outputs)
        vals = self._call("get String", self._fmu.getString, [self._by_name[n].valueReference for n in names], t=t)
        self.text_outputs.update(
            (n, v.decode(errors="replace") if isinstance(v, bytes) else v) for n, v in zip(names, vals)
        )

    def _set_value(self, sv, v: Any, t: float) -> None:
        setter = {
            "Real": self._fmu.setReal,
            "Integer": self._fmu.setInteger,
            "Enumeration": self._fmu.setInteger,
            "Boolean": self._fmu.setBoolean,
            "String": self._fmu.setString,
        }[sv.type]
        self._call(f"set {sv.name}", setter, [sv.valueReference], [v], t=t)

    # --- life cycle --------------------------------------------------------------------------------
    def _instantiate(self, start_time: float) -> None:
        from fmpy.fmi2 import FMU2Slave, defaultCallbacks, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE

        fmu = self._new_slave(FMU2Slave, start_time)
        cb = fmi2CallbackFunctions()
        cb.logger = self._logger_ref = fmi2CallbackLoggerTYPE(self._logger)
        cb.allocateMemory = defaultCallbacks.allocateMemory
        cb.freeMemory = defaultCallbacks.freeMemory
        self._callbacks = cb
        self._call("fmi2Instantiate", fmu.instantiate, False, cb, True, t=start_time)
        self._call("fmi2SetupExperiment", fmu.setupExperiment, None, start_time, t=start_time)
        for sv, v in self.parameters:
            self._set_value(sv, v, start_time)
        self._call("fmi2EnterInitializationMode", fmu.enterInitializationMode, t=start_time)

    def setup(self, start_time: float) -> None:
        """Instantiate, set the parameters, enter initialization mode (once)."""
        self._instantiate(start_time)
        for sv, v in self.input_values:  # inputs are set in initialization mode
            if sv.name in self.text_variables:
                self._set_value(sv, v, start_time)
        # an input no connection feeds but given a value (here, or a description's input_starts in its
        # buffer): set once
        held = frozenset(
            v.name
            for v in self.of("input")
            if self.fed is not None
            and v.name not in self.fed
            and not np.array_equal(self.inputs[v.name], v.start_array())
        )
        if held:
            self._set(start_time, self._exchanges("input", held))
        self._ins = self._exchanges("input", self.fed)
        self._outs = self._exchanges("output")
        self._get(start_time)

    def initialize(self, t0: float) -> None:
        """Inputs in, outputs out, inside initialization mode (repeatable: no state advances)."""
        self._set(t0)
        self._get(t0)

    def exit_initialization(self, t0: float) -> None:
        self._call(f"{self._fmi}ExitInitializationMode", self._fmu.exitInitializationMode, t=t0)
        self._stepping = True
        self._get(t0)

    def _step_call(self, t: float, h: float) -> None:
        from fmpy.fmi1 import FMICallException
        from fmpy.fmi2 import fmi2LastSuccessfulTime, fmi2Terminated

        errors = self._errors
        try:
            self._call("fmi2DoStep", self._fmu.fmi2DoStep, self._fmu.component, t, h, 1, t=t)
        except FMICallException:  # fmi2Discard: ended (fmi2Terminated), or a step it cannot take
            terminated = False
            if self._errors == errors:  # a Discard that logged an error is a failure, whatever the status says
                try:
                    terminated = self._fmu.getBooleanStatus(fmi2Terminated)
                except Exception:
                    pass
            log = "; ".join(self._log)
            if not terminated:
                raise ComponentFailure(
                    self.name,
                    t,
                    f"FMU {self.label}: fmi2DoStep returned Discard: "
                    f"{log or 'no log message'} (it could not take the step of {h:g} s)",
                ) from None
            try:
                t_end = float(self._fmu.getRealStatus(fmi2LastSuccessfulTime))
            except Exception:
                t_end = t
            self._read_final(t_end)
            raise SimulationTerminated(self.name, t_end, log) from None

    def _read_final(self, t: float) -> None:
        """The outputs where the FMU ended the simulation (as FMPy records them), if it still gives them."""
        try:
            self._get(t)
        except ComponentFailure:
            pass

    def do_step(self, t: float, h: float) -> None:
        self._set(t)
        self._step_call(t, h)
        self._get(t + h)

    def terminate(self) -> None:
        fmu = self._fmu
        if fmu is not None:
            if self._stepping:  # fmi2Terminate is only allowed after initialization (FMI 2.0, 4.2.4)
                try:
                    self._call(f"{self._fmi}Terminate", fmu.terminate, t=self._t)
                except ComponentFailure:
                    pass
            try:
                self._call(f"{self._fmi}FreeInstance", fmu.freeInstance, t=self._t)
            except ComponentFailure:
                pass
            self._fmu = None
        self._done = True
        if self._gated:
            self._gated = False
            GATE.release()


class Fmu3Component(FmuComponent):
    """One FMI 3.0 co-simulation FMU instance (FMPy's ``FMU3Slave``): arrays are one variable each;
    structural parameters are set in configuration mode, the others before initialization mode
    (FMI 3.0 has no setupExperiment); every Float, Int, Boolean and Enumeration type moves."""

    _fmi = "fmi3"
    _TYPE = {
        **{t: t for t in ("Float32", "Float64", "Boolean")},
        **{f"{u}Int{b}": f"{u}Int{b}" for u in ("", "U") for b in (8, 16, 32, 64)},
        "Enumeration": "Int64",
    }

    def _logger3(self, env, status, category, message):  # FMI 3.0's callback has no instance name
        self._logger(env, None, status, category, message)

    def _refs(self, v: Variable) -> list[int]:
        sv = self._by_name.get(v.name)
        return [sv.valueReference] if sv is not None and sv.dimensions else super()._refs(v)

    def _exchanges(self, causality: Causality, only: frozenset[str] | None = None) -> list[_Exchange]:
        from fmpy import fmi3

        ctypes_of = {t: getattr(fmi3, f"fmi3{t}") for t in set(self._TYPE.values())}
        return self._build_exchanges(causality, ctypes_of, fmi3.fmi3ValueReference, "fmi3", only)

    def _get_text(self, t: float) -> None:
        for name in self.text_outputs:
            sv = self._by_name[name]
            get = self._fmu.getString if sv.type == "String" else self._fmu.getBinary
            self.text_outputs[name] = self._call(f"get {name}", get, [sv.valueReference], t=t)[0]

    def _set_value(self, sv, v: Any, t: float) -> None:
        setter = getattr(self._fmu, f"set{self._TYPE.get(sv.type, sv.type)}")
        vals = v if isinstance(v, list) else [v]
        self._call(f"set {sv.name}", setter, [sv.valueReference], vals, t=t)

    def _instantiate(self, start_time: float) -> None:
        from fmpy.fmi3 import FMU3Slave

        fmu = self._new_slave(FMU3Slave, start_time)
        self._instantiate_call(fmu, start_time)
        structural = [(sv, v) for sv, v in self.parameters if sv.causality == "structuralParameter"]
        if structural:
            self._call("fmi3EnterConfigurationMode", fmu.enterConfigurationMode, t=start_time)
            for sv, v in structural:
                self._set_value(sv, v, start_time)
            self._call("fmi3ExitConfigurationMode", fmu.exitConfigurationMode, t=start_time)
        for sv, v in self.parameters:
            if sv.causality != "structuralParameter":
                self._set_value(sv, v, start_time)
        self._call("fmi3EnterInitializationMode", fmu.enterInitializationMode, None, start_time, None, t=start_time)

    def _instantiate_call(self, fmu, start_time: float) -> None:
        self._call(
            "fmi3InstantiateCoSimulation", fmu.instantiate, False, True, False, False, self._logger3, t=start_time
        )

    def _step_call(self, t: float, h: float) -> None:
        _, terminate, _, last = self._call("fmi3DoStep", self._fmu.doStep, t, h, True, t=t)
        if terminate:
            self._read_final(float(last))
            raise SimulationTerminated(self.name, float(last), "; ".join(self._log))
