"""numba imported without what its import loads for questions a run does not ask.

Importing numba imports PyYAML, to read a ``.numba_config.yaml`` of the working folder should there
be one (numba looks for it again before every compilation), SciPy, only to check that its version
is 1.0 or later, and at the first ``typeof`` of an array ``numpy.ma``, only to refuse masked arrays:
about 20 ms of every command's start-up (``-X importtime``: PyYAML 14 ms, SciPy's package 9 ms,
``numpy.ma`` 11 ms), in processes that read no such file, pin SciPy 1.17 (pyproject.toml) and pass
no masked array.

Importing this module imports numba (once, first in the process: where numba is already imported it
does nothing) with the answers found without those imports, so that numba behaves as it would have:

* PyYAML is refused to numba's import, and numba's configuration then reads the file, where one is,
  through :class:`_YamlOnUse`, which imports PyYAML at its first use (where PyYAML is not installed,
  numba's own warning, as before);
* SciPy is refused to the version check, which then passes, as it would for the pinned SciPy
  (``scipy.__version__`` is checked here from its metadata's headers, without importing it:
  :func:`cosim.distribution.installed_version`);
* numba's ``typeof`` of an array asks whether it is a masked array only where ``numpy.ma`` has been
  imported: a masked array cannot exist before.

One more thing numba's import sets up costs every process time: it times the lock it holds around
each call into LLVM, by an event broadcast on the lock's every acquire and release, only for the
``llvm_lock`` timer of a compilation's metadata (``Dispatcher.get_metadata``), which cosim never
reads. Loading a run's kernels makes about 5000 such calls: the events took 21 ms of each start-up.
numba's two callbacks are kept in :data:`LLVM_LOCK_EVENT`, not registered with llvmlite
(``llvmlite.binding.ffi.register_lock_callback(*LLVM_LOCK_EVENT)`` restores numba's timer).
numba's extensions are found from the one scan of the installed distributions' entry points that
pydantic's plugins are found from too (:mod:`cosim.entry_points`).

numba is pinned (pyproject.toml); tests/test_kernel_cache.py holds each answer to numba's own.
"""

from __future__ import annotations

import importlib.util
import os
import sys
from typing import Any

import numpy as np

from . import entry_points
from .distribution import installed_version

__all__ = ["CONFIG", "LLVM_LOCK_EVENT", "import_numba"]

#: the file numba reads its configuration from, in the working folder (``numba.core.config._config_fname``)
CONFIG = ".numba_config.yaml"

#: numba's callbacks on the LLVM lock (acquire, release), which its import registers with llvmlite and
#: :func:`import_numba` keeps here instead; None before numba's import or where numba registers none
LLVM_LOCK_EVENT: tuple[Any, Any] | None = None


class _YamlOnUse:
    """What numba's configuration calls of PyYAML (``safe_load``), PyYAML imported at its first use."""

    def safe_load(self, stream: Any) -> Any:
        import yaml  # type: ignore[import-untyped]  # (no stubs pinned: one call)

        return yaml.safe_load(stream)


def _scipy_version_ok() -> bool:
    """Whether the installed SciPy (if any) passes numba's check (1.0 or later), from its metadata."""
    found = installed_version("scipy")
    try:
        return found is not None and int(found.split(".")[0]) >= 1
    except ValueError:
        return False


def _typeof_ndarray(val: Any, c: Any) -> Any:
    """numba's ``typeof`` of an array (``numba.core.typing.typeof._typeof_ndarray``), its masked-array
    check made only where ``numpy.ma`` is imported."""
    from numba.core import errors, types
    from numba.np import numpy_support

    ma = sys.modules.get("numpy.ma")
    if ma is not None and isinstance(val, ma.MaskedArray):
        raise errors.NumbaTypeError("Unsupported array type: numpy.ma.MaskedArray.")
    try:
        dtype = numpy_support.from_dtype(val.dtype)
    except errors.NumbaNotImplementedError:
        raise errors.NumbaValueError(f"Unsupported array dtype: {val.dtype}") from None
    layout = numpy_support.map_layout(val)
    readonly = not val.flags.writeable
    return types.Array(dtype, val.ndim, layout, readonly=readonly)


def _keep_lock_event(acquire: Any, release: Any) -> None:
    """What numba's import calls to register its LLVM lock event: the pair kept in :data:`LLVM_LOCK_EVENT`."""
    global LLVM_LOCK_EVENT
    LLVM_LOCK_EVENT = (acquire, release)


def import_numba() -> None:
    """Import numba as the module says (idempotent; nothing to do where numba is imported already)."""
    if "numba" in sys.modules:
        return
    refused = []
    if "yaml" not in sys.modules and importlib.util.find_spec("yaml") is not None and not os.path.isfile(CONFIG):
        refused.append("yaml")  # (a file there now: numba reads it at its import, with PyYAML)
    if "scipy" not in sys.modules and _scipy_version_ok():
        refused.append("scipy")
    for name in refused:
        sys.modules[name] = None  # type: ignore[assignment]  # refused: `import name` raises ImportError
    from llvmlite.binding import ffi

    register = ffi.register_lock_callback
    ffi.register_lock_callback = _keep_lock_event
    try:
        import numba  # noqa: F401
        from numba.core import config
        from numba.core.typing import typeof
    finally:
        ffi.register_lock_callback = register
        for name in refused:
            if sys.modules.get(name, 0) is None:
                del sys.modules[name]
    if "yaml" in refused:
        config._HAVE_YAML = True  # numba's flag: PyYAML is installed
        config.yaml = _YamlOnUse()
    typeof.typeof_impl.register(np.ndarray)(_typeof_ndarray)
    entry_points.for_numba()


import_numba()
