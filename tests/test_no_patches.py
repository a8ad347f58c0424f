"""Nothing of another library is patched: no module of the product assigns to an attribute of another
package's module, replaces an entry of ``sys.modules``, or reads a private attribute (``_name``) of
another package, and numba is gone from the product and its dependencies. Each allowance below names
why it is not a patch. (The byte patch of pythonfmu's export library, fmus/exit_fix.py, is the one
left: it goes with pythonfmu's FMUs, which the compiled FMUs replace.)"""

from __future__ import annotations

import ast
import importlib.metadata
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
OURS = {"cosim", "controllers", "robots", "fmus"}

#: what the scan lets through, each a public, documented interface
ALLOWED = {
    "os._exit",  # the documented exit without cleanup (a forked log process's end)
    "ASSIGN sys.stdout",  # the standard streams are the program's to redirect
}


def _product() -> list[Path]:
    files = [p for pkg in OURS for p in (ROOT / pkg).rglob("*.py")]
    return sorted(p for p in files if "__pycache__" not in p.parts)


def _imported(tree: ast.AST) -> set[str]:
    """The names a module binds to other packages' modules and objects."""
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for a in node.names:
                if a.name.split(".")[0] not in OURS:
                    names.add(a.asname or a.name.split(".")[0])
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            if node.module.split(".")[0] not in OURS:
                names.update(a.asname or a.name for a in node.names)
    return names


def _root(node: ast.expr) -> ast.expr:
    while isinstance(node, ast.Attribute):
        node = node.value
    return node


def findings(path: Path) -> list[str]:
    tree = ast.parse(path.read_text())
    theirs = _imported(tree)
    rel = path.relative_to(ROOT).as_posix()
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Attribute) and isinstance(_root(node), ast.Name) and _root(node).id in theirs:
            if node.attr.startswith("_") and not node.attr.startswith("__"):
                out.append(ast.unparse(node))
        if isinstance(node, (ast.Assign, ast.AugAssign, ast.AnnAssign)):
            for t in node.targets if isinstance(node, ast.Assign) else [node.target]:
                if isinstance(t, ast.Attribute) and isinstance(_root(t), ast.Name) and _root(t).id in theirs:
                    out.append("ASSIGN " + ast.unparse(t))
                if isinstance(t, ast.Subscript) and ast.unparse(t.value) == "sys.modules":
                    out.append(f"SYSMODULES {rel}")
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id in ("setattr", "delattr"):
            target = node.args[0] if node.args else None
            if isinstance(target, ast.expr) and isinstance(_root(target), ast.Name) and _root(target).id in theirs:
                out.append(f"{node.func.id.upper()} {ast.unparse(target)}")
    return [f for f in out if f not in ALLOWED]


def test_no_module_patches_or_reads_another_librarys_internals():
    found = {p.relative_to(ROOT).as_posix(): findings(p) for p in _product()}
    assert {k: v for k, v in found.items() if v} == {}


def test_the_scan_sees_a_patch():
    """The scan itself: each kind of patch it forbids, written out, is found."""
    import tempfile

    code = (
        "import numpy, sys\nfrom pydantic.plugin import _loader\n"
        "numpy.core = None\n_loader.importlib_metadata = object()\nx = numpy._NoValue\n"
        "sys.modules['yaml'] = None\nsetattr(numpy, 'pi', 3)\n"
    )
    with tempfile.TemporaryDirectory(dir=ROOT) as d:
        f = Path(d) / "patch.py"
        f.write_text(code)
        got = findings(f)
    assert "ASSIGN numpy.core" in got and "ASSIGN _loader.importlib_metadata" in got
    assert "numpy._NoValue" in got and "SETATTR numpy" in got and any(g.startswith("SYSMODULES") for g in got)


def test_numba_is_gone():
    requires = importlib.metadata.requires("uav-platoon-cosim") or []
    assert not any(r.split()[0].lower().startswith(("numba", "llvmlite")) for r in requires), requires
    assert not [p for p in _product() if "numba" in p.read_text()]
