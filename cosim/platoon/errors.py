"""Errors of the platoon application."""

from __future__ import annotations

from ..errors import CosimError


class ScenarioError(CosimError, ValueError):
    """A scenario file or value that is not allowed (names the file, the key and what is allowed)."""
