"""numba's on-disk cache of our kernels follows edits in other files (cosim/kernel_cache.py)."""

from __future__ import annotations

import ast
import importlib.machinery
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import controllers
import cosim
from cosim import kernel_cache

PACKAGES = (Path(cosim.__file__).parent, Path(controllers.__file__).parent)

# a cached kernel (probe_caller.paper_error, written into a copy of the tree by _copy_packages) whose
# callee (probe_callee.matvec_into) lives in another file
CALL = (
    "import numpy as np; from controllers.probe_caller import paper_error; "
    "print(paper_error(np.ones(6), np.eye(6), np.full(6, 2.0))[0])"
)
PROBE_CALLEE = """from cosim.kernel_cache import njit


@njit(cache=True)
def matvec_into(A, x, y):
    for k in range(A.shape[0]):
        acc = 0.0
        for j in range(A.shape[1]):
            acc += A[k, j] * x[j]
        y[k] = acc
    return y
"""
PROBE_CALLER = """import numpy as np

from cosim.kernel_cache import njit

from .probe_callee import matvec_into


@njit(cache=True)
def paper_error(eps, M, eps_dot):
    r = matvec_into(M, eps_dot, np.empty(M.shape[0]))
    for k in range(r.shape[0]):
        r[k] = eps[k] + r[k]
    return r
"""


def _copy_packages(into: Path) -> None:
    for pkg in PACKAGES:
        shutil.copytree(pkg, into / pkg.name, ignore=shutil.ignore_patterns("__pycache__", "*.so", "*.nb[ic]"))
    (into / "controllers" / "probe_callee.py").write_text(PROBE_CALLEE)
    (into / "controllers" / "probe_caller.py").write_text(PROBE_CALLER)


def _call(root: Path, numba_locators: str | None = None) -> str:
    env = {**os.environ, "PYTHONPATH": str(root)}
    env.pop("NUMBA_CACHE_DIR", None)
    env.pop("NUMBA_CACHE_LOCATOR_CLASSES", None)
    if numba_locators is not None:  # numba's own locators only (its NUMBA_CACHE_LOCATOR_CLASSES)
        env["NUMBA_CACHE_LOCATOR_CLASSES"] = numba_locators
    env.pop("NUMBA_DISABLE_JIT", None)
    out = subprocess.run([sys.executable, "-c", CALL], cwd=root, env=env, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    return out.stdout.strip()


def _edit_matvec(root: Path) -> None:
    ordered = root / "controllers" / "probe_callee.py"
    text = ordered.read_text()
    assert "        y[k] = acc\n" in text
    ordered.write_text(text.replace("        y[k] = acc\n", "        y[k] = 2.0 * acc\n", 1))


def test_an_edited_callee_in_another_file_recompiles_its_caller(tmp_path):
    _copy_packages(tmp_path)
    assert _call(tmp_path) == "3.0"  # eps + M eps' = 1 + 2
    cached = list((tmp_path / "controllers" / "__pycache__").glob("probe_caller.paper_error-*.nbi"))
    assert cached, "the first process cached paper_error in the source's __pycache__"
    _edit_matvec(tmp_path)
    assert _call(tmp_path) == "5.0"  # 1 + 2 * 2: the caller was compiled again with the new callee
    assert _call(tmp_path) == "5.0"  # and cached again


def test_numba_alone_would_load_the_stale_caller(tmp_path):
    """What the family's stamp prevents: with numba's own locator, which keys a cached function on
    its own file, the second process loads ``paper_error`` with the old ``matvec`` in it
    (numba/numba#1833)."""
    _copy_packages(tmp_path)
    assert _call(tmp_path, "InTreeCacheLocator") == "3.0"
    _edit_matvec(tmp_path)
    assert _call(tmp_path, "InTreeCacheLocator") == "3.0"  # stale
    assert _call(tmp_path) == "5.0"  # ours: fresh


def test_every_kernel_module_takes_njit_from_the_cache_module():
    """A module of ours compiling with numba's own ``njit`` would be cached by numba's locator alone."""
    offenders = []
    for pkg in PACKAGES:
        for f in pkg.rglob("*.py"):
            if f == Path(kernel_cache.__file__):
                continue
            tree = ast.parse(f.read_text(), str(f))
            for node in ast.walk(tree):
                if isinstance(node, ast.ImportFrom) and node.module == "numba":
                    if any(a.name in ("njit", "jit") for a in node.names):
                        offenders.append(str(f.relative_to(pkg.parent)))
                if isinstance(node, ast.Attribute) and node.attr in ("njit", "jit"):
                    if isinstance(node.value, ast.Name) and node.value.id == "numba":
                        offenders.append(str(f.relative_to(pkg.parent)))
    assert not offenders, offenders


def test_the_stamp_follows_content_not_file_times(tmp_path):
    """A reinstall of the same sources (new modification times) keeps the stamp; an edit of any file
    of either package changes it."""
    _copy_packages(tmp_path)
    roots = (tmp_path / "cosim", tmp_path / "controllers")
    before = kernel_cache.family_stamp(roots)
    for f in (tmp_path / "cosim" / "vehicle" / "dynamics.py", tmp_path / "controllers" / "funnel.py"):
        os.utime(f, ns=(0, 0))
    assert kernel_cache.family_stamp.__wrapped__(roots) == before
    dynamics = tmp_path / "cosim" / "vehicle" / "dynamics.py"
    dynamics.write_text(dynamics.read_text() + "\n# an edit\n")
    assert kernel_cache.family_stamp.__wrapped__(roots) != before


def test_the_locator_is_ours_for_our_files_only():
    assert kernel_cache._ours(controllers.__file__)
    import numpy

    assert not kernel_cache._ours(numpy.__file__)


def _python(code: str, cwd: Path) -> list[str]:
    env = {k: v for k, v in os.environ.items() if not k.startswith("NUMBA_")}
    out = subprocess.run([sys.executable, "-c", code], cwd=cwd, env=env, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    return out.stdout.split()


ROOT = Path(cosim.__file__).resolve().parents[1]


#: numba's modules a run that loads its kernels from the cache does not import: SciPy's linalg and
#: numba's arraymath and linalg (numba's compiler's, where it asks about BLAS), the modules of numba's
#: helpers compiled into our kernels (their environments made without them, _ModulesOfEnvironments)
NOT_IMPORTED = (
    "scipy.linalg",
    "numba.np.arraymath",
    "numba.np.linalg",
    "numba.np.arrayobj",
    "numba.np.npyimpl",
    "numba.cpython.listobj",
    "numba.cpython.unicode",
)


def test_a_run_starts_without_scipys_linalg_and_numbas_lowering_modules(tmp_path):
    """numba's compiler asks whether a BLAS is there; a run, which loads its kernels and compiles
    none, neither asks (``numba.np.arraymath``, which asks at its import, is not imported) nor imports
    SciPy's ``linalg`` (0.13 s of start-up); no kernel of a run needs it. Nor does it import the
    modules of numba's helpers compiled into its kernels (``numba.np.arrayobj`` and the rest: 20-50
    ms). (In fresh processes: a compilation in the test suite's would have refreshed numba's target.
    The first run compiles what its kernels' cache lacks, and still imports no SciPy; the second loads
    every kernel.)"""
    log = tmp_path / "run.mcap"
    code = (
        "import sys; from cosim.platoon.cli import main; "
        f"code = main(['run', '--set', 'run.t_stop=0.05', '-o', {str(log)!r}, '--quiet', '--force']); "
        f"print(code, *(m in sys.modules for m in {NOT_IMPORTED!r}))"
    )
    assert _python(code, ROOT)[:2] == ["0", "False"]
    assert _python(code, ROOT) == ["0"] + ["False"] * len(NOT_IMPORTED)
    assert log.stat().st_size > 0


def test_the_blas_flag_is_numbas_own_and_blas_kernels_still_work():
    """The flag numba sets itself (its ``arraymath`` imported first, without ours) is the flag it has
    after our module's first compilation, which imported ``arraymath`` (not its import); a kernel on
    BLAS still compiles and runs, and imports SciPy's modules then."""
    numbas = _python("import numba.np.arraymath as a; print(a._HAVE_BLAS)", ROOT)
    code = (
        "import sys; import numpy as np; from cosim.kernel_cache import njit; "
        "print('numba.np.arraymath' in sys.modules); "
        "assert njit(lambda x: x + 1)(1) == 2; "  # a compilation: numba's first refresh imports arraymath
        "import numba.np.arraymath as a; print(a._HAVE_BLAS, 'scipy.linalg' in sys.modules); "
        "f = njit(lambda x, y: np.dot(x, y)); x = np.arange(9.0).reshape(3, 3); "
        "print(bool(np.array_equal(f(x, x), x @ x)), 'scipy.linalg' in sys.modules)"
    )
    assert _python(code, ROOT) == ["False", numbas[0], "False", "True", "True"]


def test_the_blas_question_is_answered_from_scipys_folder(tmp_path):
    with pytest.raises(ImportError):
        kernel_cache._blas_file_found([str(tmp_path)])  # no linalg folder
    (tmp_path / "linalg").mkdir()
    (tmp_path / "linalg" / "cython_blas.pxd").write_text("")  # the Cython header alone is not the module
    with pytest.raises(ImportError):
        kernel_cache._blas_file_found([str(tmp_path)])
    (tmp_path / "linalg" / f"cython_blas{importlib.machinery.EXTENSION_SUFFIXES[0]}").write_bytes(b"")
    kernel_cache._blas_file_found([str(tmp_path)])
    kernel_cache._blas_file_found()  # the installed SciPy has it


# a run, counting numba's refreshes of its CPU target (the preparation of a compilation), then a kernel
# compiled in the same process after the run's kernels were loaded without one
REFRESH_COUNT = (
    "import json, sys; import numpy as np; import numba.core.base as base; calls = []; "
    "refresh = base.BaseContext.refresh; "
    "base.BaseContext.refresh = lambda self: (calls.append(1), refresh(self))[1]; "
    "from cosim import kernel_cache; from numba.core import caching; "
    "caching.Cache.load_overload = {load}; "
    "from cosim.platoon.cli import main; "
    "code = main(['run', '--set', 'run.t_stop=0.2', '-o', sys.argv[1], '--force', '--quiet', "
    "'--metrics-json', sys.argv[2]]); "
    "during = len(calls); f = kernel_cache.njit(lambda x: np.sin(x) * np.arange(x.size)); x = np.linspace(0, 1, 7); "
    "print(code, during, bool(np.array_equal(f(x), np.sin(x) * np.arange(7))), len(calls) > during)"
)


def _metrics(path: Path) -> dict:
    import json

    wall = ("wall", "real_time", "setup_time", "started_perf_counter")  # wall-clock keys
    return {k: v for k, v in json.loads(path.read_text()).items() if not any(w in k for w in wall)}


def test_a_run_loads_its_kernels_without_readying_numbas_compiler(tmp_path):
    """Loading a cached kernel of ours skips numba's refresh of its CPU target (every lowering registry
    imported and installed, the typing context refreshed: about 0.1 s of start-up); the run's results
    are those of numba's own loading, and a kernel compiled afterwards in the same process still
    refreshes first and runs right."""
    env = {k: v for k, v in os.environ.items() if not k.startswith("NUMBA_")}

    def run(load: str, tag: str) -> list[str]:
        code = REFRESH_COUNT.format(load=load)
        args = [sys.executable, "-c", code, str(tmp_path / f"{tag}.mcap"), str(tmp_path / f"{tag}.json")]
        out = subprocess.run(args, cwd=ROOT, env=env, capture_output=True, text=True, timeout=600)
        assert out.returncode == 0, out.stderr
        return out.stdout.split()

    run("kernel_cache._load_overload", "warm")  # compiles whatever is not cached yet
    assert run("kernel_cache._load_overload", "ours") == ["0", "0", "True", "True"]
    numbas = run("kernel_cache._numba_load_overload", "numbas")
    assert numbas[0] == "0" and int(numbas[1]) > 0  # numba's own loading refreshes
    assert _metrics(tmp_path / "ours.json") == _metrics(tmp_path / "numbas.json")


def _tree_python(code: str, cwd: Path) -> list[str]:
    """``code`` run by this tree's packages in a fresh process in ``cwd`` (numba's variables unset)."""
    env = {k: v for k, v in os.environ.items() if not k.startswith("NUMBA_")}
    env["PYTHONPATH"] = str(ROOT)
    out = subprocess.run([sys.executable, "-c", code], cwd=cwd, env=env, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    return out.stdout.split()


def test_a_run_imports_neither_pyyaml_nor_scipy_nor_numpy_ma(tmp_path):
    """numba's import answers its questions without them (cosim/numba_import.py), and nothing else
    of a run imports them."""
    log = tmp_path / "run.mcap"
    code = (
        "import sys; from cosim.platoon.cli import main; "
        f"code = main(['run', '--set', 'run.t_stop=0.05', '-o', {str(log)!r}, '--quiet']); "
        "from numba.core.typing import typeof; import numpy as np; from cosim import numba_import; "
        "print(code, *(m in sys.modules for m in ('yaml', 'scipy', 'numpy.ma')), "
        "typeof.typeof_impl.dispatch(np.ndarray) is numba_import._typeof_ndarray)"
    )
    assert _tree_python(code, tmp_path) == ["0", "False", "False", "False", "True"]


def test_the_typeof_of_arrays_is_numbas_own():
    """The array ``typeof`` that asks about masked arrays only once ``numpy.ma`` is imported gives
    numba's own types, and numba's own errors for a masked array and an unsupported dtype."""
    import numpy as np
    from numba.core import errors
    from numba.core.typing.typeof import _typeof_ndarray as numbas

    from cosim.numba_import import _typeof_ndarray as ours

    read_only = np.zeros(4)
    read_only.flags.writeable = False
    arrays = [
        np.zeros(3),
        np.zeros((2, 3)),
        np.zeros((2, 3), order="F"),
        np.zeros((4, 4))[::2, 1:],
        np.arange(3),
        np.zeros(3, np.float32),
        np.zeros((2, 3), np.bool_)[:, 0],
        np.zeros((0, 5)),
        np.array([object()]),
        read_only,
    ]
    for a in arrays:
        assert ours(a, None) == numbas(a, None)
    for bad, error in ((np.ma.zeros(3), errors.NumbaTypeError), (np.zeros(2, np.longdouble), errors.NumbaValueError)):
        with pytest.raises(error) as theirs:
            numbas(bad, None)
        with pytest.raises(error) as mine:
            ours(bad, None)
        assert str(mine.value) == str(theirs.value)


def test_a_numba_config_file_is_read_as_numba_reads_it(tmp_path):
    """A ``.numba_config.yaml`` in the working folder at numba's import: numba imports PyYAML and reads
    it; one made later: read at numba's next reload of its configuration (before a compilation), with
    PyYAML imported then."""
    code = "import sys; import cosim.kernel_cache; from numba.core import config; "
    (tmp_path / ".numba_config.yaml").write_text("developer_mode: 1\n")
    assert _tree_python(code + "print(config.DEVELOPER_MODE, 'yaml' in sys.modules)", tmp_path) == ["1", "True"]
    later = tmp_path / "later"
    later.mkdir()
    code += (
        "before = (config.DEVELOPER_MODE, 'yaml' in sys.modules); "
        "open('.numba_config.yaml', 'w').write('developer_mode: 1\\n'); config.reload_config(); "
        "print(*before, config.DEVELOPER_MODE, 'yaml' in sys.modules)"
    )
    assert _tree_python(code, later) == ["0", "False", "1", "True"]


def test_numbas_llvm_lock_event_is_kept_not_registered(tmp_path):
    """numba's import hands its LLVM lock callbacks to cosim/numba_import.py, not to llvmlite: a
    compilation's LLVM calls broadcast no ``numba:llvm_lock`` event (numba's own recorder sees none),
    kernels still compile, and registering the kept pair brings numba's events back."""
    code = (
        "import cosim.kernel_cache; import numba; from numba.core import event; from llvmlite.binding import ffi; "
        "from cosim.numba_import import LLVM_LOCK_EVENT\n"
        "def count(x):\n"
        "    with event.install_recorder('numba:llvm_lock') as rec:\n"
        "        r = numba.njit(lambda y: y + x)(1.0)\n"
        "    return r, len(rec.buffer)\n"
        "r1, n1 = count(1.0); ffi.register_lock_callback(*LLVM_LOCK_EVENT); r2, n2 = count(2.0)\n"
        "print(callable(LLVM_LOCK_EVENT[0]), callable(LLVM_LOCK_EVENT[1]), r1, n1, r2, n2 > 100)"
    )
    assert _tree_python(code, tmp_path) == ["True", "True", "2.0", "0", "3.0", "True"]


def test_our_kernels_load_without_parsing_their_linking_bitcode(tmp_path):
    """A kernel of ours loaded from the cache: no bitcode parsed, numba's engine told the names the
    parsed bitcode defines, and a new compilation that calls the kernel links it (the bitcode parsed
    then) and gives its result."""
    code = (
        "import numpy as np, llvmlite.binding as llvm, numba; from cosim import kernel_cache; "
        "from controllers.funnel import L\n"
        "parsed = []; parse = llvm.parse_bitcode; llvm.parse_bitcode = lambda b: parsed.append(len(b)) or parse(b)\n"
        "r = L(0.25, 2.0, 1.0)\n"
        "(lib,) = [c.library for c in L.overloads.values()]\n"
        "pending = getattr(lib, '_linking_bitcode', None) is not None; loaded = L.stats.cache_hits.total()\n"
        "names = set(kernel_cache._defined_names(parse(lib._linking_bitcode))) if pending else set()\n"
        "known = names <= lib.codegen._engine._defined_symbols\n"
        "before = len(parsed)\n"
        "caller = numba.njit(lambda a: L(a, 2.0, 1.0))\n"
        "print(r, loaded, pending, len(names) > 10, known, before, caller(0.5), "
        "getattr(lib, '_linking_bitcode', None) is None, len(parsed) > before)"
    )
    _tree_python(code, tmp_path)  # a cache of ours saved before this change, or none: saved now
    assert _tree_python(code, tmp_path) == [
        "4.266666666666667",
        "1",
        "True",
        "True",
        "True",
        "0",
        "5.333333333333333",
        "True",
        "True",
    ]


def test_other_functions_keep_numbas_cache_format(tmp_path):
    """A cached function of another library, saved in a process that imported cosim: a process with
    numba alone loads it from the cache (numba's format, not ours)."""
    (tmp_path / "theirs.py").write_text("import numba\n\n@numba.njit(cache=True)\ndef f(x):\n    return x + 1.0\n")
    env = {k: v for k, v in os.environ.items() if not k.startswith("NUMBA_")}
    env["PYTHONPATH"] = os.pathsep.join([str(tmp_path), str(ROOT)])
    run = "import sys; {}from theirs import f; print(f(1.0), f.stats.cache_hits.total(), 'cosim' in sys.modules)"
    outs = []
    for first in ("import cosim.kernel_cache; ", ""):
        argv = [sys.executable, "-c", run.format(first)]
        out = subprocess.run(argv, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300)
        assert out.returncode == 0, out.stderr
        outs.append(out.stdout.split())
    assert outs == [["2.0", "0", "True"], ["2.0", "1", "False"]]


RUNTIME = (
    "import numpy as np, numba; from numba.core.runtime import nrtdynmod, rtsys; from cosim import kernel_cache\n"
    "compiled = []\n"
    "import numba.core.codegen as cg; fin = cg.CPUCodeLibrary.finalize\n"
    "cg.CPUCodeLibrary.finalize = lambda self: (compiled.append(self.name), fin(self))[1]\n"
    "f = numba.njit(lambda n: (np.ones(n) + np.arange(n)).sum())\n"
    "r = f(5)\n"
    "stats = rtsys.get_allocation_stats()\n"
    "print(r, 'nrt' in compiled, stats.alloc == stats.free > 0, stats.mi_alloc == stats.mi_free,"
    " rtsys.library.get_pointer_to_function('nrt_unresolved_abort') != 0)"
)


def test_numbas_runtime_loads_from_the_cache_and_runs_as_compiled(tmp_path):
    """numba's runtime functions (reference counts, atomics) are compiled once into our cache folder,
    then loaded from it: a process that loads them compiles no runtime library, and a kernel compiled
    there (linking them) allocates and frees as in the process that compiled them. A cache file of
    another key (another numba or CPU, a changed module), or a foreign file, is not loaded."""
    cache = tmp_path / "cache"
    env = {k: v for k, v in os.environ.items() if not k.startswith("NUMBA_")}
    env.update(PYTHONPATH=str(ROOT), NUMBA_CACHE_DIR=str(cache), NUMBA_NRT_STATS="1")

    def run() -> list[str]:
        out = subprocess.run(
            [sys.executable, "-c", RUNTIME], cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300
        )
        assert out.returncode == 0, out.stderr
        return out.stdout.split()

    assert run() == ["15.0", "True", "True", "True", "True"]  # compiled, and saved
    (saved,) = cache.rglob("numba_runtime-*.bin")
    assert run() == ["15.0", "False", "True", "True", "True"]  # loaded
    data = saved.read_bytes()
    key = data.splitlines()[1].decode()
    assert kernel_cache._read_runtime(saved, key) is not None
    assert kernel_cache._read_runtime(saved, "0" * 64) is None  # another key
    saved.write_bytes(data[:-5])
    assert kernel_cache._read_runtime(saved, key) is None  # a short file
    assert run() == ["15.0", "True", "True", "True", "True"]  # compiled again, and saved whole
    assert kernel_cache._read_runtime(saved, key) is not None


def test_a_cache_folder_is_checked_once_a_process(monkeypatch):
    """numba's locators make and remove a temporary file in the cache folder for every kernel they
    locate (71 at a run's imports, 17 ms); ours check a folder once a process."""
    import tempfile

    made = []
    real = tempfile.TemporaryFile

    def counting(*a, **k):
        made.append(k.get("dir"))
        return real(*a, **k)

    monkeypatch.setattr(tempfile, "TemporaryFile", counting)
    monkeypatch.setattr(kernel_cache, "_WRITABLE", set())
    folder = kernel_cache._runtime_cache_folder()  # (a function of this package's cache module)
    for _ in range(3):
        assert kernel_cache._InTree.from_function(kernel_cache.install, kernel_cache.__file__) is not None
    assert folder is not None and len(made) == 1 and kernel_cache._WRITABLE == {made[0]}
    assert kernel_cache._InTree.from_function(test_installed_versions_are_importlibs, __file__) is None  # not ours


def test_installed_versions_are_importlibs():
    from importlib.metadata import version

    from cosim.distribution import installed_version

    for name in ("numpy", "scipy", "pin", "numba", "pydantic", "mcap", "uav-platoon-cosim"):
        assert installed_version(name) == version(name), name
    assert installed_version("no-such-distribution-here") is None


def test_a_kernels_cache_is_made_at_its_first_use():
    """numba's FunctionCache of a kernel of ours is made where the kernel first compiles or loads (not
    where it is decorated: 72 at a run's imports); the kernel saves to it and loads from it as before
    (a second process loads what the first compiled or loaded)."""
    code = (
        "import controllers.funnel as f; before = type(f.rho._cache).__name__; "
        "r = f.rho(0.5, 1.0, 0.1, 2.0); "
        "print(before, type(f.rho._cache).__name__, sum(f.rho.stats.cache_hits.values()), "
        "f.rho.stats.cache_path == f.rho._cache.cache_path, len(r))"
    )
    _python(code, ROOT)  # compiles it where the cache lacks it (a source tree just edited)
    assert _python(code, ROOT) == ["_CacheOnUse", "FunctionCache", "1", "True", "3"]
