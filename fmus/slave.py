"""FMI 2.0 co-simulation slave (pythonfmu) around any declared component class.

A slave is a thin adapter generated from the component class's own declarations: every
:class:`~cosim.core.variables.Param` becomes an FMU parameter (vectors as ``name[1]..name[n]``),
every declared input and output an FMU variable; the slave builds the very same class from the
parameter values and forwards ``do_step``. So an FMU and a native run compute the same numbers
with the same code, and nothing about a component is written here.

Pitfalls handled here (pythonfmu runs every FMU in the host's one Python interpreter):

* all state lives on the instance (components, buffers); no module-level state;
* a bundled ``cosim`` that differs from one already imported in the process is refused with a clear
  message instead of silently running other code (:func:`_check_bundle`);
* an exception in ``do_step`` is caught, logged through the FMU logger with its traceback summary,
  and ``do_step`` returns ``False`` (fmi2Error for the master), never a crash of the host.

Outputs are valid in initialization mode: setting a parameter rebuilds the component, setting an
input re-runs ``initialize`` lazily at the next output read, as masters such as OSP libcosim
iterate ``set``/``get`` there before ``exitInitializationMode``.
"""

from __future__ import annotations

import functools
import hashlib
import json
import sys
import traceback
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability
from pythonfmu.enums import Fmi2Initial, Fmi2Status
from pythonfmu.variables import Boolean, Integer, Real, String

from cosim.core.component import Component
from cosim.core.variables import Param

BUNDLE_FILE = "cosim_bundle.json"
BUNDLED_PACKAGES = ("cosim", "controllers", "robots", "fmus")
_FMI_TYPE = {"real": Real, "integer": Integer, "boolean": Boolean, "string": String}


def source_hash(root: Path) -> str:
    """Hash of the bundled packages' sources (``cosim``, ``controllers``, ``robots``, ``fmus``)."""
    h = hashlib.sha256()
    for pkg in BUNDLED_PACKAGES:
        for f in sorted((root / pkg).rglob("*")):
            if (
                f.is_file()
                and f.suffix in (".py", ".urdf", ".toml", ".json", ".c", ".cpp", ".hpp", ".xml")
                and "__pycache__" not in f.parts
            ):
                h.update(str(f.relative_to(root)).encode())
                h.update(f.read_bytes())
    return h.hexdigest()


@functools.lru_cache(maxsize=4)
def _loaded_hash(here: Path) -> str:
    """:func:`source_hash` of the tree this process imported ``cosim`` from, once per process: every FMU
    instance of a run asks (11 in the paper's FMU run), and the modules a process
    has imported do not change under it."""
    return source_hash(here)


def _check_bundle(resources: str | None) -> None:
    """Make the bundled packages importable; refuse a different ``cosim`` already loaded in the process."""
    if not resources:
        return
    res = Path(resources)
    stamp = res / BUNDLE_FILE
    if not stamp.is_file():
        return
    bundled = json.loads(stamp.read_text())["hash"]
    loaded = sys.modules.get("cosim")
    file = getattr(loaded, "__file__", None)
    if file:
        here = Path(file).resolve().parent.parent
        if here != res.resolve() and _loaded_hash(here) != bundled:
            raise ImportError(
                f"this FMU bundles uav-platoon-cosim sources {bundled[:12]} but the process already imported "
                f"different ones from {here}: FMUs from different builds cannot share one Python process "
                "(rebuild them with `cosim build-fmus`)"
            )
    if str(res) not in sys.path:
        sys.path.insert(0, str(res))


class ComponentRunner:
    """What the FMI 2.0 and FMI 3.0 slaves share: the component built from the parameter values,
    its inputs and outputs in two flat arrays, and the lifecycle (build after parameter changes,
    re-initialize after input changes in initialization mode, step, report errors)."""

    component: ClassVar[type[Component]] = Component  # the class an FMU's script sets
    structure: ClassVar[dict[str, int]] = {}
    # given by the FMI slave class this is mixed into (pythonfmu's Fmi2Slave, pythonfmu3's Fmi3Slave)
    resources: str | None
    instance_name: str

    def _runner_init(self) -> list:
        _check_bundle(self.resources)
        comp = self.component
        self.description = (
            (comp.__doc__ or comp.__name__).strip().splitlines()[0]
            + " Needs a host Python 3.11 with numpy, pin (Pinocchio) and the packages listed in "
            "resources/cosim_bundle.json installed."
        )
        self._p: dict[str, Any] = {
            p.name: (list(p.default) if isinstance(p.default, tuple) else p.default) for p in comp.params
        }
        self._in: dict[str, np.ndarray] = {}
        self._out: dict[str, np.ndarray] = {}
        self._component: Component | None = None
        self._t0 = 0.0
        self._params_dirty = True
        self._inputs_dirty = True
        self._in_init = False
        self._error: str | None = None
        variables = comp.declare(**self.structure)
        # inputs and outputs live in two flat arrays (the component's own arrays become views of them,
        # so a step copies nothing); a get or set of inputs or outputs is one indexed access
        self._in_flat = np.concatenate([v.start_array() for v in variables if v.causality == "input"] or [np.zeros(0)])
        self._out_flat = np.concatenate(
            [v.start_array() for v in variables if v.causality == "output"] or [np.zeros(0)]
        )
        a = {"input": 0, "output": 0}
        self._offset: dict[str, int] = {}
        for v in variables:
            flat = self._in_flat if v.causality == "input" else self._out_flat
            (self._in if v.causality == "input" else self._out)[v.name] = flat[a[v.causality] : a[v.causality] + v.size]
            self._offset[v.name] = a[v.causality]
            a[v.causality] += v.size
        return variables

    # --- parameter access (vectors as one list; a choice as its index, Param.fmi_kind) -------------
    def _param_get(self, p: Param, j: int | None = None) -> Any:
        v = self._p[p.name]
        if p.choices is not None:
            return p.to_fmi(v) if v in p.choices else v
        if p.size > 1:
            return float(v[j]) if j is not None else [float(x) for x in v]
        return v

    def _param_set(self, p: Param, value: Any, j: int | None = None) -> None:
        if p.choices is not None:  # an index out of range stays a number: building the component names it
            self._p[p.name] = p.choices[value] if 0 <= value < len(p.choices) else value
        elif p.size > 1 and j is not None:
            self._p[p.name][j] = value
        elif p.size > 1:
            self._p[p.name] = [float(x) for x in value]
        else:
            self._p[p.name] = value
        self._params_dirty = True

    def _outputs_now(self) -> np.ndarray:
        if self._in_init:
            self._refresh()
        return self._out_flat

    # --- lifecycle ------------------------------------------------------------------------------
    def _values(self) -> dict[str, Any]:
        return {k: (tuple(v) if isinstance(v, list) else v) for k, v in self._p.items()}

    def _refresh(self) -> None:
        """(Re)build after parameter changes, re-initialize after input changes (initialization mode)."""
        try:
            if self._params_dirty or self._component is None:
                # a component kind's constructor is (name, parameters, **structure), not the base's (name, variables)
                make: Any = self.component
                c = self._component = make(self.instance_name, self._values(), **self.structure)
                for k in c.inputs:
                    c.inputs[k] = self._in[k]
                for k in c.outputs:
                    self._out[k][:] = c.outputs[k]
                    c.outputs[k] = self._out[k]
                c.rebind()
                c.setup(self._t0)
                self._params_dirty = False
                self._inputs_dirty = True
            if self._inputs_dirty:
                self._component.initialize(self._t0)  # its inputs and outputs are the slave's arrays
                self._inputs_dirty = False
            self._error = None
        except Exception as exc:  # reported at exitInitializationMode / doStep
            self._error = f"{type(exc).__name__}: {exc}"
            self._params_dirty = True

    #: the FMI version's error status (Fmi2Status.error, Fmi3Status.error) for the log
    ERROR: ClassVar[Any] = None

    def enter_initialization_mode(self):
        self._in_init = True

    def exit_initialization_mode(self):
        self._refresh()
        self._in_init = False
        if self._error:
            self.log(f"{self.instance_name}: initialization failed: {self._error}", self.ERROR)

    def _step(self, current_time: float, step_size: float) -> str | None:
        """One step; an error message, or None."""
        if self._error:
            return f"{self.instance_name}: not initialized: {self._error}"
        assert self._component is not None  # _error is set until _refresh builds it
        try:
            self._component.do_step(float(current_time), float(step_size))
            return None
        except Exception as exc:
            tb = traceback.extract_tb(exc.__traceback__)[-1]
            self._error = f"{type(exc).__name__}: {exc} ({Path(tb.filename).name}:{tb.lineno})"
            return f"{self.instance_name}: doStep at t = {current_time:.6f} s failed: {self._error}"

    def terminate(self):
        if self._component is not None:
            self._component.terminate()


class ComponentSlave(ComponentRunner, Fmi2Slave):
    """FMI 2.0 slave of a declared component class; a subclass sets ``component`` (and, for a
    class whose variables depend on it, ``structure``, e.g. ``{"n": 5}``). Vectors are scalars
    ``name[1]..name[n]``."""

    author = "uav-platoon-cosim"
    license = "BSD-3-Clause"
    ERROR = Fmi2Status.error

    def __init__(self, **kwargs):
        Fmi2Slave.__init__(self, **kwargs)
        variables = self._runner_init()
        for p in self.component.params:  # parameters first: their value references come first
            self._register_param(p)
        kinds = []
        for v in variables:
            for j, scalar in enumerate(v.scalar_names()):
                vr = self._register_vector_entry(v.name, v.causality, scalar, j, v.description)
                kinds.append((vr, 0 if v.causality == "output" else 1, self._offset[v.name] + j))
        n = len(self.vars)
        self._vr_kind = np.full(n, -1)
        self._vr_index = np.zeros(n, dtype=np.intp)
        for vr, kind, idx in kinds:
            self._vr_kind[vr], self._vr_index[vr] = kind, idx

    # --- registration ---------------------------------------------------------------------------
    def _register_param(self, p: Param) -> None:
        cls = _FMI_TYPE[p.fmi_kind]
        scalars: list[int | None] = [None] if p.choices is not None or p.size == 1 else list(range(p.size))
        names = [p.name] if scalars == [None] else p.scalar_names()
        for j, scalar in zip(scalars, names):
            start = p.fmi_starts()[0 if j is None else j]
            self.register_variable(
                cls(
                    scalar,
                    causality=Fmi2Causality.parameter,
                    variability=Fmi2Variability.fixed,
                    initial=Fmi2Initial.exact,
                    description=p.fmi_description(),
                    getter=lambda p=p, j=j: self._param_get(p, j),
                    setter=lambda value, p=p, j=j: self._param_set(p, value, j),
                    start=start,
                )
            )

    def _register_vector_entry(self, name: str, causality: str, scalar: str, j: int, description: str) -> int:
        if causality == "input":

            def set_(value, name=name, j=j):
                self._in[name][j] = value
                self._inputs_dirty = True

            var = Real(
                scalar,
                causality=Fmi2Causality.input,
                variability=Fmi2Variability.continuous,
                description=description,
                getter=lambda name=name, j=j: float(self._in[name][j]),
                setter=set_,
                start=float(self._in[name][j]),
            )
        else:
            var = Real(
                scalar,
                causality=Fmi2Causality.output,
                variability=Fmi2Variability.continuous,
                description=description,
                getter=lambda name=name, j=j: float(self._outputs_now()[self._offset[name] + j]),
            )
        self.register_variable(var)
        return var.value_reference

    # --- fast access: the generic per-variable loop of pythonfmu costs a Python call per scalar ----
    def get_real(self, vrs):
        v = np.asarray(vrs, dtype=np.intp)
        if v.size and (self._vr_kind[v] == 0).all():
            return self._outputs_now()[self._vr_index[v]].tolist()
        return super().get_real(vrs)

    def set_real(self, vrs, values):
        v = np.asarray(vrs, dtype=np.intp)
        if v.size and (self._vr_kind[v] == 1).all():
            self._in_flat[self._vr_index[v]] = values
            self._inputs_dirty = True
            return
        super().set_real(vrs, values)

    # --- lifecycle ------------------------------------------------------------------------------
    def setup_experiment(self, start_time, stop_time, tolerance):
        self._t0 = float(start_time)

    def do_step(self, current_time, step_size):
        error = self._step(current_time, step_size)
        if error:
            self.log(error, Fmi2Status.error)
        return error is None
