"""numba's on-disk cache of our compiled kernels, kept fresh across files.

numba keys a cached function on its own source file only: a kernel whose callee, or a constant it
reads, changed in another file loads its old machine code without a word (numba/numba#1833, and the
caveat in numba's documentation on ``cache=True``). The monitor's kernels are made of the funnel's
equations in ``controllers/funnel.py``, and the compiled run of steps of every part's step in other
files: an edited equation ran stale in every run of a source tree.

Every kernel module imports :data:`njit` from here instead of from numba. Importing this module puts
a cache locator ahead of numba's own for the files of our two packages (``cosim``, ``controllers``):
the same cache folders as numba's (``NUMBA_CACHE_DIR``, else the source's ``__pycache__``, else the
user's cache folder), with a source stamp that also covers every ``.py`` file of both packages
(:func:`family_stamp`, a hash of their contents). An edit anywhere in them recompiles each kernel
once, at its next use; an installed package, whose files do not change, loads its kernels as
before, and so does a reinstall of the same sources. Functions of other libraries keep numba's own
locators.

Importing it also spares numba SciPy's ``linalg`` package where numba first readies its compiler
(:func:`arraymath_without_scipy`, at the first refresh of its CPU target: 0.13 s, for a question numba
asks once), a process that only loads kernels never doing so; it loads our cached kernels without first
readying numba's compiler (:func:`load_without_refresh`), which a process that only loads them never
uses; without parsing the LLVM bitcode each cached kernel carries for other kernels to link
(:func:`linking_bitcode_on_use`), which a process that compiles nothing never reads; and without
importing the numba modules whose helpers are compiled into our kernels, for environments whose
globals their nopython code never reads (:func:`environments_without_imports`).
"""

from __future__ import annotations

import functools
import hashlib
import importlib
import importlib.machinery
import importlib.util
import os
import struct
import sys
import types
from pathlib import Path
from typing import Any, Callable

from . import numba_import  # noqa: F401  # first: numba imported without PyYAML and SciPy

# isort: split
import numba
from llvmlite import binding as llvm
from numba.core import caching, codegen, cpu, environment
from numba.core.runtime import nrtdynmod

__all__ = [
    "PACKAGES",
    "arraymath_on_refresh",
    "arraymath_without_scipy",
    "environments_without_imports",
    "family_stamp",
    "linking_bitcode_on_use",
    "load_without_refresh",
    "njit",
    "runtime_from_cache",
]


class _CacheOnUse:
    """A dispatcher's on-disk cache (numba's ``FunctionCache``), made where the dispatcher first uses
    it: its first compilation or load, or a question about it. numba makes it when it decorates the
    function, finding the function's cache folder and index file: 72 kernels at a run's imports, about
    16 ms, for the 14 a run loads. The dispatcher's ``enable_caching`` (numba's) then replaces this."""

    __slots__ = ("_dispatcher",)

    def __init__(self, dispatcher: Any):
        self._dispatcher = dispatcher

    def __getattr__(self, name: str) -> Any:
        dispatcher = self._dispatcher
        dispatcher.enable_caching()  # dispatcher._cache: numba's FunctionCache from here on
        return getattr(dispatcher._cache, name)


_numba_njit: Any = numba.njit  # (its stubs' overloads take no *args)


def njit(*args: Any, cache: bool = False, **options: Any) -> Any:
    """numba's ``njit``, the kernel's on-disk cache (``cache=True``) made at its first use
    (:class:`_CacheOnUse`); with signatures (compiled at once) or a function given, numba's own."""
    if not cache or args:
        return _numba_njit(*args, cache=cache, **options)

    def decorate(py_func: Callable[..., Any]) -> Any:
        dispatcher = _numba_njit(**options)(py_func)
        dispatcher._cache = _CacheOnUse(dispatcher)
        return dispatcher

    return decorate


#: the package folders whose sources make the stamp: ours, cosim/ and controllers/ beside it
PACKAGES = (Path(__file__).resolve().parent, Path(__file__).resolve().parents[1] / "controllers")


@functools.lru_cache(maxsize=None)
def family_stamp(roots: tuple[Path, ...] = PACKAGES) -> str:
    """The SHA-256 of every ``.py`` file under ``roots`` (path and content, in sorted order): what
    invalidates every kernel of the family when it changes. Content, as numba's own stamp of a file,
    so that a reinstall of the same sources keeps the caches. Computed once a process (about 3 ms
    for 0.7 MB)."""
    h = hashlib.sha256()
    for root in roots:
        for folder, dirs, files in os.walk(root):
            dirs[:] = sorted(d for d in dirs if d != "__pycache__")
            for f in sorted(files):
                if f.endswith(".py"):
                    path = os.path.join(folder, f)
                    h.update(os.path.relpath(path, root.parent).encode() + b"\0")
                    with open(path, "rb") as fh:
                        h.update(fh.read())
    return h.hexdigest()


@functools.lru_cache(maxsize=None)
def _ours(py_file: str) -> bool:
    """Whether ``py_file`` is under :data:`PACKAGES`; once a file a process (a kernel module holds
    several kernels, and resolving a path is a system call a folder)."""
    path = Path(py_file).resolve()
    return any(path.is_relative_to(root) for root in PACKAGES)


#: the cache folders found writable in this process (:meth:`_FamilyStamp.ensure_cache_path`)
_WRITABLE: set[str] = set()


class _FamilyStamp:
    """A numba source-file locator whose stamp adds :func:`family_stamp`, for our files only."""

    def ensure_cache_path(self) -> None:
        """numba's check that the cache folder exists and takes files, once a folder a process: numba
        makes the folder and creates and removes a temporary file in it for every kernel whose cache it
        makes (71 at a run's imports, 17 ms of them, before :class:`_CacheOnUse`). A folder that stops
        taking files later fails that kernel's save, which numba reports and survives as at any other
        failed save."""
        path = self.get_cache_path()  # type: ignore[attr-defined]  # numba's locator this mixes into
        if path not in _WRITABLE:
            super().ensure_cache_path()  # type: ignore[misc]  # numba's locator this mixes into
            _WRITABLE.add(path)

    def get_source_stamp(self) -> Any:
        return (super().get_source_stamp(), family_stamp())  # type: ignore[misc]  # numba's mixin is next

    @classmethod
    def from_function(cls, py_func: Callable[..., Any], py_file: str) -> Any:
        if not _ours(py_file):
            return None
        return super().from_function(py_func, py_file)  # type: ignore[misc]  # the numba locator this mixes into


class _UserProvided(_FamilyStamp, caching.UserProvidedCacheLocator):
    pass


class _InTree(_FamilyStamp, caching.InTreeCacheLocator):
    pass


class _UserWide(_FamilyStamp, caching.UserWideCacheLocator):
    pass


def install() -> None:
    """Put the family's locators first, in numba's own order (idempotent)."""
    classes = caching.CacheImpl._locator_classes
    if _UserProvided not in classes:
        classes[:0] = [_UserProvided, _InTree, _UserWide]


install()

_numba_load_overload = caching.Cache.load_overload


def _load_overload(self: caching.Cache, sig: Any, target_context: Any) -> Any:
    """numba's ``Cache.load_overload`` for a kernel of ours, without its ``target_context.refresh()``.

    numba refreshes its CPU target before it reads a cached kernel "to ensure it is initialized":
    that imports and installs every lowering registry it has (numpy's ufuncs, typed containers,
    random generators, ...) and refreshes its typing context, the preparation of a *compilation*
    (about 0.1 s of every run's start-up). Rebuilding a cached kernel needs none of it: the machine
    code is unserialized and linked against numba's runtime, which is what is initialized here
    (``rtsys.initialize``, itself idempotent). Every compilation still refreshes first
    (``CompilerBase.__init__``), as does a lowering lookup that misses (``BaseContext.get_function``),
    so a cache miss, or any other library's kernel, takes numba's own path. Functions of other
    libraries keep numba's own ``load_overload``."""
    if not isinstance(self._impl.locator, _FamilyStamp):
        return _numba_load_overload(self, sig, target_context)
    from numba.core.runtime import rtsys

    rtsys.initialize(target_context)
    global _loading_ours
    loading, _loading_ours = _loading_ours, True
    try:
        with self._guard_against_spurious_io_errors():
            return self._load_overload(sig, target_context)
    finally:
        _loading_ours = loading


#: a kernel of ours is being loaded (:func:`_load_overload`): its numba helpers' modules may wait
_loading_ours = False


class _ModulesOfEnvironments:
    """What ``numba.core.environment`` calls of ``importlib`` (``import_module``, in ``_rebuild_env``),
    a module of numba's own not imported where one of our kernels is loaded.

    A cached kernel carries the environments of the functions compiled into it, each made again at
    its load from the name of the function's module, which is imported for its ``__dict__``: the
    environment's globals. Numba's helpers compiled into our kernels (array allocation and copies of
    ``numba.np.arrayobj``, the list and literal helpers of ``numba.cpython.listobj`` and
    ``numba.misc.literal`` that the compiled runs use) name numba's modules, which a run imports for
    nothing else: ``numba.np.arrayobj`` alone registers every array operation of numba's, 20-50 ms of
    a start-up. Globals are read only by code numba compiled in object mode (``pylowering``: its
    global lookups); numba compiles its own helpers in nopython mode, which reads an environment's
    constants only. Where one of our kernels is loaded, a module of numba's own (``numba.*``) not yet
    imported is not imported: its environments get a module of that name (its ``__dict__``, not in
    ``sys.modules``) instead. Every other module is imported as numba imports it, and so are numba's
    anywhere else (any other library's kernels, a compilation, which imports them all first)."""

    def import_module(self, name: str, package: str | None = None) -> Any:
        if _loading_ours and name.startswith("numba.") and name not in sys.modules:
            return types.ModuleType(name)
        return importlib.import_module(name, package)

    def __getattr__(self, name: str) -> Any:
        return getattr(importlib, name)


def environments_without_imports() -> None:
    """Make numba make the environments of our kernels' numba helpers without importing their modules
    (:class:`_ModulesOfEnvironments`; idempotent). tests/test_kernel_cache.py holds a run that loads
    its kernels so to importing none of those modules and to numba's own results."""
    environment.importlib = _ModulesOfEnvironments()  # type: ignore[assignment]  # what _rebuild_env calls


environments_without_imports()


def load_without_refresh() -> None:
    """Make numba load our cached kernels through :func:`_load_overload` (idempotent). numba is pinned
    (pyproject.toml); tests/test_kernel_cache.py holds a run that loads every kernel this way to the
    results, and a compilation after such loads to working."""
    caching.Cache.load_overload = _load_overload  # type: ignore[method-assign]  # numba's method, replaced


load_without_refresh()

# --- the linking bitcode parsed at its first use ---------------------------------------------------

_numba_save_overload = caching.Cache.save_overload
_numba_serialize = codegen.CPUCodeLibrary.serialize_using_object_code
_numba_unserialize = codegen.CPUCodeLibrary.__dict__["_unserialize"].__func__  # the classmethod's function
_numba_module_for_linking = codegen.CPUCodeLibrary._get_module_for_linking
_saving_ours = False  # a kernel of ours is being saved (numba saves under its compiler lock)


def _defined_names(module: Any) -> tuple[str, ...]:
    """The names numba's ``JitEngine._load_defined_symbols`` takes from ``module``: its functions and
    global variables that are not declarations."""
    return tuple(
        gv.name for gsets in (module.functions, module.global_variables) for gv in gsets if not gv.is_declaration
    )


def _save_overload(self: caching.Cache, sig: Any, data: Any) -> None:
    """numba's ``Cache.save_overload``; a kernel of ours is saved with the names its code defines."""
    global _saving_ours
    if not isinstance(self._impl.locator, _FamilyStamp):
        return _numba_save_overload(self, sig, data)
    _saving_ours = True
    try:
        return _numba_save_overload(self, sig, data)
    finally:
        _saving_ours = False


def _serialize_using_object_code(self: Any) -> tuple:
    """numba's ``(name, "object", (object code, linking bitcode))``; for a kernel of ours the names its
    code defines as a third member (:func:`_defined_names` of that bitcode's module)."""
    name, kind, data = _numba_serialize(self)
    if not _saving_ours:
        return name, kind, data
    return name, kind, (*data, _defined_names(self._get_module_for_linking()))


def _unserialize(cls: Any, codegen_: Any, state: tuple) -> Any:
    """numba's ``CPUCodeLibrary._unserialize``, the same steps for a kernel of ours saved with its
    names, but the linking bitcode kept unparsed (:func:`_module_for_linking` parses it) and the
    engine told the names from the cache instead of from the parsed module."""
    name, kind, data = state
    if kind != "object" or len(data) != 3:
        return _numba_unserialize(cls, codegen_, state)
    object_code, linking_bitcode, names = data
    self = codegen_.create_library(name)
    assert isinstance(self, cls)
    self.enable_object_caching()
    self._set_compiled_object(object_code)
    self._linking_bitcode = linking_bitcode
    self._finalize_final_module()
    self._codegen._engine._defined_symbols.update(names)
    return self


def _module_for_linking(self: Any) -> Any:
    """numba's ``_get_module_for_linking``, the bitcode of a library loaded by :func:`_unserialize`
    parsed first: what linking this kernel into another's compilation, or saving it again, reads."""
    pending = getattr(self, "_linking_bitcode", None)
    if pending is not None:
        self._shared_module = llvm.parse_bitcode(pending)
        self._linking_bitcode = None
    return _numba_module_for_linking(self)


def linking_bitcode_on_use() -> None:
    """Load our cached kernels without parsing the bitcode numba keeps for linking them into others.

    A cached kernel is its object code, which the process runs, and its LLVM bitcode, which numba
    parses at every load (``llvmlite.binding.parse_bitcode``) to list the names the code defines
    and to keep a module that a later compilation calling this kernel links in: 1.15 MB for a run's
    16 kernels, 52-54 ms of its start-up, and 11 ms more listing the names from the parsed module.
    A run compiles nothing, so our kernels are saved with those names beside the bitcode, and loaded
    with the names told to numba's engine and the bitcode parsed only where something asks for the
    module (:func:`_module_for_linking`). Caches of other libraries' functions keep numba's format
    and load by numba's own code; a cache of ours saved before (two members) loads as numba loads
    it. Idempotent; numba is pinned (pyproject.toml), and tests/test_kernel_cache.py holds the names
    to those of the parsed bitcode and a compilation linking a kernel loaded so to working."""
    caching.Cache.save_overload = _save_overload  # type: ignore[method-assign]  # numba's, replaced
    library = codegen.CPUCodeLibrary
    library.serialize_using_object_code = _serialize_using_object_code  # type: ignore[method-assign]  # numba's
    library._unserialize = classmethod(_unserialize)  # type: ignore[method-assign,assignment]  # numba's, replaced
    library._get_module_for_linking = _module_for_linking  # type: ignore[method-assign]  # numba's, replaced


linking_bitcode_on_use()


def _blas_file_found(scipy_folders: list[str] | None = None) -> None:
    """What ``import scipy.linalg.cython_blas`` answers numba's question with, without running SciPy's
    ``linalg`` package: raise ImportError unless SciPy's ``linalg`` folder has that extension module.
    ``scipy_folders``: SciPy's package folders (default: where the import system finds SciPy)."""
    if scipy_folders is None:
        spec = importlib.util.find_spec("scipy")  # SciPy's own package, found without importing it
        scipy_folders = list(spec.submodule_search_locations or []) if spec is not None else []
    for folder in scipy_folders:
        linalg = Path(folder) / "linalg"
        if any((linalg / f"cython_blas{suffix}").is_file() for suffix in importlib.machinery.EXTENSION_SUFFIXES):
            return
    raise ImportError("scipy.linalg.cython_blas not found")


def arraymath_without_scipy() -> None:
    """Import ``numba.np.arraymath`` with its one question about BLAS answered from the file system.

    At import, numba's ``arraymath`` sets ``_HAVE_BLAS`` (whether ``np.vdot``-like calls may use BLAS)
    by importing ``scipy.linalg.cython_blas``, which runs SciPy's whole ``linalg`` package and its
    array-API layer: 0.13 s of every run's start-up (``cosim run --set run.t_stop=0.01``, 1.22-1.27 s
    against 1.09-1.13 s measured with that import refused), for kernels none of which calls BLAS or
    LAPACK. numba's ``ensure_blas`` is swapped for :func:`_blas_file_found` during that one import
    (``arraymath``'s ``_check_blas`` is its only caller there), so ``_HAVE_BLAS`` is what numba would
    find; everything that does use BLAS or LAPACK (``np.dot``, ``np.linalg``) still calls numba's own
    ``ensure_blas``, which imports SciPy's modules when such a kernel is typed. Idempotent; nothing to
    do when ``arraymath`` is already imported. numba is pinned (pyproject.toml), and
    tests/test_kernel_cache.py holds the flag and a BLAS kernel to numba's own behaviour."""
    if "numba.np.arraymath" in sys.modules:
        return
    from numba.np import linalg

    ensure_blas = linalg.ensure_blas
    linalg.ensure_blas = lambda: _blas_file_found()
    try:
        import numba.np.arraymath  # noqa: F401  # its `from numba.np.linalg import ensure_blas` takes ours
    finally:
        linalg.ensure_blas = ensure_blas


_numba_load_additional_registries = cpu.CPUContext.load_additional_registries


def _load_additional_registries(self: cpu.CPUContext) -> None:
    """numba's ``CPUContext.load_additional_registries`` (its first ``refresh()``: a compilation, or a
    lowering lookup that misses), ``numba.np.arraymath`` imported by :func:`arraymath_without_scipy` first."""
    arraymath_without_scipy()
    _numba_load_additional_registries(self)


def arraymath_on_refresh() -> None:
    """Import ``numba.np.arraymath`` through :func:`arraymath_without_scipy` where numba's CPU target
    would import it, at its first refresh, and not at this module's import (idempotent). A run that
    loads its kernels from the cache never refreshes the target (:func:`load_without_refresh`), and
    never imports ``arraymath`` and the ``linalg`` it imports: 10-15 ms of every start-up. Where
    ``arraymath`` is imported some other way (``import numba.np.arraymath``), numba answers its BLAS
    question itself, importing SciPy's ``linalg``."""
    cpu.CPUContext.load_additional_registries = _load_additional_registries  # type: ignore[method-assign]  # numba's, wrapped


arraymath_on_refresh()

# --- numba's runtime functions from the cache -------------------------------------------------------

#: what a cached runtime file starts with (its format's version in it)
_RUNTIME_MAGIC = b"cosim-numba-runtime 1\n"
_RUNTIME_HEAD = struct.Struct("<III")  # lengths: object code, linking bitcode, names
_numba_compile_nrt_functions = nrtdynmod.compile_nrt_functions


def _runtime_cache_folder() -> Path | None:
    """Where this file's kernels would be cached (our locators, first in numba's list), or None where
    no folder takes files."""
    for cls in caching.CacheImpl._locator_classes:
        locator = cls.from_function(_runtime_cache_folder, __file__)  # type: ignore[attr-defined]  # numba's locators
        if locator is not None:
            return Path(locator.get_cache_path())
    return None


def _runtime_key(ctx: Any, ir_text: str) -> str:
    """What the runtime's machine code depends on: numba's and llvmlite's versions, the target
    (triple, CPU, its features: the codegen's ``magic_tuple``, as numba keys its own cache) and the
    module's LLVM IR itself."""
    import llvmlite
    import numba

    h = hashlib.sha256()
    for part in (numba.__version__, llvmlite.__version__, repr(ctx.codegen().magic_tuple()), ir_text):
        h.update(part.encode() + b"\0")
    return h.hexdigest()


def _read_runtime(path: Path, key: str) -> tuple[bytes, bytes, tuple[str, ...]] | None:
    """The object code, linking bitcode and defined names in ``path`` when it holds ``key``'s, else None
    (no file, another key, a short or foreign file: the runtime is then compiled as numba does)."""
    try:
        data = path.read_bytes()
    except OSError:
        return None
    head = _RUNTIME_MAGIC + key.encode() + b"\n"
    if not data.startswith(head) or len(data) < len(head) + _RUNTIME_HEAD.size:
        return None
    n_obj, n_bc, n_names = _RUNTIME_HEAD.unpack_from(data, len(head))
    at = len(head) + _RUNTIME_HEAD.size
    if len(data) != at + n_obj + n_bc + n_names:
        return None
    obj, bc = data[at : at + n_obj], data[at + n_obj : at + n_obj + n_bc]
    names = tuple(data[at + n_obj + n_bc :].decode("ascii").split("\n"))
    return obj, bc, names


def _write_runtime(path: Path, key: str, obj: bytes, bc: bytes, names: tuple[str, ...]) -> None:
    """``path`` written whole or not at all (a temporary file renamed over it); a folder that takes no
    file leaves the runtime uncached, as numba leaves a kernel it cannot save."""
    blob = "\n".join(names).encode("ascii")
    tmp = path.with_name(f"{path.name}.{os.getpid()}.tmp")
    try:
        with open(tmp, "wb") as f:
            f.write(_RUNTIME_MAGIC + key.encode() + b"\n" + _RUNTIME_HEAD.pack(len(obj), len(bc), len(blob)))
            f.write(obj + bc + blob)
        os.replace(tmp, path)
    except OSError:
        tmp.unlink(missing_ok=True)


def _compile_nrt_functions(ctx: Any) -> Any:
    """numba's ``compile_nrt_functions``: its runtime's LLVM functions (reference counts, atomics, the
    abort for unresolved symbols) made into a library, from the cache where its machine code is.

    numba compiles them, at the first load or compilation of every process, from an LLVM module it
    builds: optimisation passes and code generation, 20 ms of every run's start-up. The module is
    still built (1 ms), and its IR is part of the key (:func:`_runtime_key`), so the code loaded is
    that of the module numba would have compiled; the library is loaded as our kernels are
    (:func:`_unserialize`, its bitcode parsed where a compilation links it)."""
    ir_mod, library = nrtdynmod.create_nrt_module(ctx)
    folder = _runtime_cache_folder()
    key = _runtime_key(ctx, str(ir_mod))
    path = None if folder is None else folder / f"numba_runtime-{key[:16]}.bin"
    cached = None if path is None else _read_runtime(path, key)
    if cached is not None:
        return ctx.codegen().unserialize_library((library.name, "object", cached))
    library.enable_object_caching()
    library.add_ir_module(ir_mod)
    library.finalize()
    if path is not None:
        _write_runtime(
            path,
            key,
            library._get_compiled_object(),
            library._get_module_for_linking().as_bitcode(),
            _defined_names(library._get_module_for_linking()),
        )
    return library


def runtime_from_cache() -> None:
    """Make numba load its runtime's compiled functions through :func:`_compile_nrt_functions`
    (idempotent). numba is pinned (pyproject.toml); tests/test_kernel_cache.py holds a process that
    loads them to allocating, freeing and compiling as numba's own."""
    nrtdynmod.compile_nrt_functions = _compile_nrt_functions


runtime_from_cache()
