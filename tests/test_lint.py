"""The repository's lint and format rules ([tool.ruff] in pyproject.toml: pycodestyle, pyflakes, import
order, 120 columns, ruff's formatter) hold on every Python file, and mypy ([tool.mypy]) on the packages:
run by the test command, so CI checks them."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _tool(name: str) -> str:
    """The test extra's ``name`` executable beside this interpreter (or on PATH)."""
    exe = shutil.which(name, path=str(Path(sys.executable).parent)) or shutil.which(name)
    if exe is None:
        pytest.skip(f"{name} is not installed (the test extra installs it: pip install '.[test]')")
    if not (ROOT / "pyproject.toml").is_file():
        pytest.skip("not run from a source checkout")
    return exe


def test_ruff_check_is_clean():
    r = subprocess.run(
        [_tool("ruff"), "check", "--no-cache", "--output-format", "concise", "."],
        cwd=ROOT,
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stdout + r.stderr


def test_ruff_format_is_clean():
    r = subprocess.run(
        [_tool("ruff"), "format", "--no-cache", "--check", "."], cwd=ROOT, capture_output=True, text=True
    )
    assert r.returncode == 0, "run `ruff format .`:\n" + r.stdout + r.stderr


def test_mypy_is_clean():
    """``cosim``, ``controllers`` and ``fmus`` type-check; every ``type: ignore`` left says why on its line."""
    r = subprocess.run([_tool("mypy")], cwd=ROOT, capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr
    for pkg in ("cosim", "controllers", "fmus"):
        for path in (ROOT / pkg).rglob("*.py"):
            for n, line in enumerate(path.read_text().splitlines(), 1):
                if "# type: ignore" in line:
                    why = line.split("# type: ignore", 1)[1].split("]", 1)[-1]
                    assert why.strip().startswith("#"), f"{path.relative_to(ROOT)}:{n}: an ignore without its reason"
