"""The installed distributions' plugin entry points, read once for the two libraries that look for them.

numba (its ``numba_extensions`` group, at the first kernel a process loads) and pydantic (its
``pydantic`` group, at the first model class it builds) each go through every installed distribution
and parse its ``entry_points.txt`` with ``importlib.metadata``: about 10 ms each of every run's
start-up for 111 distributions, in an environment where neither group has an entry. Here the
distributions are listed once, each file read once, and only a file that has a section of one of
:data:`GROUPS` is parsed; each library is then given, in place of its ``importlib.metadata``, an
object that answers its one call from that scan (:class:`ScannedMetadata`): numba's
``entry_points()`` (the first distribution of each normalized name, as ``importlib.metadata`` keeps
them) and pydantic's ``distributions()`` (those with a ``pydantic`` section, in their order; pydantic
keeps its own filtering by group and name). An extension or a plugin is found and loaded by each
library's own code, as before; tests/test_entry_points.py installs one of each and holds both to it.

The scan is of ``sys.path`` as it is at the first of the two calls (the first model class, in
``cosim run``: after every path is set).
"""

from __future__ import annotations

import functools
import importlib.metadata as metadata
from typing import Any

__all__ = ["GROUPS", "ScannedMetadata", "for_numba", "for_pydantic", "scanned"]

#: the groups the scan keeps: numba's extensions, pydantic's plugins
GROUPS = ("numba_extensions", "pydantic")


@functools.lru_cache(maxsize=1)
def scanned() -> tuple[tuple[metadata.Distribution, tuple[metadata.EntryPoint, ...]], ...]:
    """Every installed distribution, in ``importlib.metadata.distributions()``'s order, with its entry
    points of :data:`GROUPS` (empty for most: a file without a section header of theirs is not parsed)."""
    headers = tuple(f"[{group}]" for group in GROUPS)
    found = []
    for dist in metadata.distributions():
        text = dist.read_text("entry_points.txt")
        eps: tuple[metadata.EntryPoint, ...] = ()
        if text and any(h in text for h in headers):  # a section is a line "[group]"
            eps = tuple(ep for ep in dist.entry_points if ep.group in GROUPS)
        found.append((dist, eps))
    return tuple(found)


class ScannedMetadata:
    """What numba's and pydantic's plugin loaders call of ``importlib.metadata``, answered from
    :func:`scanned`; anything else is ``importlib.metadata``'s own."""

    def entry_points(self, **params: Any) -> metadata.EntryPoints:
        """``importlib.metadata.entry_points(**params)`` restricted to :data:`GROUPS`: the entry points
        of the first distribution of each normalized name (``importlib.metadata``'s own rule)."""
        seen: set[str] = set()
        eps: list[metadata.EntryPoint] = []
        for dist, found in scanned():
            name = dist._normalized_name  # type: ignore[attr-defined]  # importlib.metadata's own key for this
            if name in seen:
                continue
            seen.add(name)
            eps.extend(found)
        return metadata.EntryPoints(eps).select(**params) if params else metadata.EntryPoints(eps)

    def distributions(self) -> list[metadata.Distribution]:
        """The distributions that have an entry point of :data:`GROUPS`, in their order (the others
        have none of those groups to give)."""
        return [dist for dist, found in scanned() if found]

    def __getattr__(self, name: str) -> Any:
        return getattr(metadata, name)


def for_numba() -> None:
    """numba's extensions (``numba.core.entrypoints.init_all``) found from the scan (idempotent)."""
    from numba.core import entrypoints

    entrypoints.importlib_metadata = ScannedMetadata()  # type: ignore[assignment]  # what init_all calls


def for_pydantic() -> None:
    """pydantic's plugins (``pydantic.plugin._loader.get_plugins``) found from the scan (idempotent).
    Called before a module of ours defines its first model class."""
    from pydantic.plugin import _loader

    _loader.importlib_metadata = ScannedMetadata()  # type: ignore[assignment]  # what get_plugins calls
