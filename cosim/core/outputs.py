"""Output files that are never half-written: each is written to ``<name>.<pid>.partial`` in its own
folder and renamed onto its name only when complete (``os.replace`` is atomic on one file system),
so a failed, killed or concurrent run never leaves a corrupt or half-replaced file. A run killed
with SIGKILL leaves its ``.partial`` log, whose finished chunks ``cosim recover`` saves."""

from __future__ import annotations

import os
from pathlib import Path


def partial_path(path: Path) -> Path:
    return path.with_name(f"{path.name}.{os.getpid()}.partial")


class AtomicFile:
    """``open()`` gives the partial file; ``commit()`` renames it onto ``path``; ``discard()`` removes it."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self.partial = partial_path(self.path)

    def open(self):
        self.path.parent.mkdir(parents=True, exist_ok=True)
        return open(self.partial, "wb")

    def commit(self) -> None:
        os.replace(self.partial, self.path)

    def discard(self) -> None:
        try:
            self.partial.unlink()
        except FileNotFoundError:
            pass


def write_atomic(path: str | Path, data: bytes | str) -> Path:
    """Write a whole small file (a layout, metrics) through a partial file and a rename."""
    f = AtomicFile(path)
    with f.open() as fh:
        fh.write(data.encode() if isinstance(data, str) else data)
    f.commit()
    return f.path
