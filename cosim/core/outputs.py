"""Output files that are never half-written: each is written to ``<name>.<pid>.partial`` in its own
folder and renamed onto its name only when complete (``os.replace`` is atomic on one file system),
so a failed, killed or concurrent run never leaves a corrupt or half-replaced file. A run killed
with SIGKILL leaves its ``.partial`` log, whose finished chunks ``cosim recover`` saves.

What the name already is decides how (as ``install`` and ``rsync --inplace`` do): a regular file or
nothing is replaced by the rename; a symlink is followed (the file it names is replaced, the link
stays); a path that exists and is not a regular file (a device such as ``/dev/null``, a FIFO, standard
output) is written in place, never renamed over; a folder is refused.
"""

from __future__ import annotations

import os
import stat
from contextlib import contextmanager
from pathlib import Path


def partial_path(path: Path) -> Path:
    return path.with_name(f"{path.name}.{os.getpid()}.partial")


def in_place(path: Path) -> bool:
    """``path`` exists (a symlink followed) and is not a regular file: written in place, not renamed onto."""
    try:
        mode = os.stat(path).st_mode
    except OSError:
        return False
    if stat.S_ISDIR(mode):
        raise IsADirectoryError(21, "is a folder; give a file name", str(path))
    return not stat.S_ISREG(mode)


class AtomicFile:
    """``open()`` gives the partial file; ``commit()`` renames it onto ``path``; ``discard()`` removes it.
    (In place, for a path that is not a regular file: ``open()`` opens the path itself, ``commit()`` and
    ``discard()`` do nothing.)"""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self.in_place = in_place(self.path)
        # a symlink to a regular file (or to nothing yet): the file it names, the link left as it is
        self.target = self.path if self.in_place or not self.path.is_symlink() else self.path.resolve()
        self.partial = self.target if self.in_place else partial_path(self.target)

    def open(self):
        if self.in_place:
            return open(self.target, "wb")
        self.target.parent.mkdir(parents=True, exist_ok=True)
        return open(self.partial, "wb")

    def commit(self) -> None:
        if not self.in_place:
            os.replace(self.partial, self.target)

    def discard(self) -> None:
        if self.in_place:
            return
        try:
            self.partial.unlink()
        except FileNotFoundError:
            pass

    @contextmanager
    def writing(self):
        """``with f.writing() as fh: ...``: open, write, commit; a failure discards the partial file and
        is raised again naming the output (a failed write or close names no file of its own)."""
        try:
            with self.open() as fh:
                yield fh
        except OSError as exc:
            self.discard()
            if exc.filename is None:
                raise OSError(exc.errno, exc.strerror, str(self.path)) from None
            raise
        except BaseException:
            self.discard()
            raise
        self.commit()


def write_atomic(path: str | Path, data: bytes | str) -> Path:
    """Write a whole small file (a layout, metrics) through a partial file and a rename (or in place, see
    the module's docstring); a failed write leaves no partial file and names the output."""
    f = AtomicFile(path)
    with f.writing() as fh:
        fh.write(data.encode() if isinstance(data, str) else data)
    return f.path


def save_figure(fig, path: str | Path, **savefig_kwargs) -> Path:
    """``fig.savefig`` into ``path`` through :class:`AtomicFile` (the format from its suffix): a failed
    write leaves no partial figure, replaces nothing that is not a regular file, and names ``path``."""
    path = Path(path)
    fmt = path.suffix.lstrip(".").lower() or "png"
    with AtomicFile(path).writing() as fh:
        fig.savefig(fh, format=fmt, **savefig_kwargs)
    return path
