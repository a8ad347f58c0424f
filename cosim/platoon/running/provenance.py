"""What reproduces a run: the command line, the package version and git commit, the versions of
the libraries that compute it. Recorded in a log's metadata (never in its messages, which stay
byte-identical between repeated runs)."""

from __future__ import annotations

import hashlib
import platform
import shlex
import subprocess
import sys
from pathlib import Path

from ...distribution import installed_version

LIBRARIES = ("uav-platoon-cosim", "pin", "numpy", "scipy", "fmpy", "mcap")


def versions() -> dict[str, str]:
    out = {"python": platform.python_version()}
    for p in LIBRARIES:
        out[p] = installed_version(p) or "not installed"
    return out


def git_commit() -> str | None:
    """The commit of the source tree this package runs from (with ``+dirty``), or None."""
    root = Path(__file__).resolve().parents[3]
    if not (root / ".git").exists():
        return None
    try:
        sha = subprocess.run(
            ["git", "-C", str(root), "rev-parse", "HEAD"], capture_output=True, text=True, timeout=5
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "-C", str(root), "status", "--porcelain", "--untracked-files=no"],
            capture_output=True,
            text=True,
            timeout=5,
        ).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return None
    return (sha + ("+dirty" if dirty else "")) or None


def run_info(argv: list[str] | None = None) -> dict[str, str]:
    info = {"command_line": shlex.join(["cosim", *(sys.argv[1:] if argv is None else argv)])}
    commit = git_commit()
    if commit:
        info["git_commit"] = commit
    return info


def overrides_hash(overrides: list[str]) -> str:
    """A short hash of ``--set`` overrides (order kept: a later one wins)."""
    return hashlib.sha256("\n".join(overrides).encode()).hexdigest()[:8]
