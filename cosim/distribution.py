"""The version of an installed distribution, read from its metadata's headers.

``importlib.metadata.version`` parses a distribution's whole ``METADATA`` file with the standard
library's email parser, description included (SciPy's is 60 KB; a run's provenance reads a dozen).
The ``Version`` field is a header, before the first empty line, and is read from there; a file
without one is left to ``importlib.metadata``.
"""

from __future__ import annotations

import importlib.metadata


def installed_version(name: str) -> str | None:
    """The ``Version`` of installed distribution ``name`` (as ``importlib.metadata.version`` gives
    it), or None where it is not installed."""
    try:
        dist = importlib.metadata.distribution(name)
    except importlib.metadata.PackageNotFoundError:
        return None
    for line in (dist.read_text("METADATA") or dist.read_text("PKG-INFO") or "").splitlines():
        if not line:  # the end of the headers
            break
        if line.startswith("Version:"):
            return line[len("Version:") :].strip()
    return dist.version
