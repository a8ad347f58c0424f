"""Errors of the platoon application."""

from __future__ import annotations

from ..errors import CosimError


class ScenarioError(CosimError, ValueError):
    """A scenario file or value that is not allowed (names the file, the key and what is allowed)."""


class LogError(CosimError, ValueError):
    """A file that is not a readable MCAP log of a run (names the file and what is wrong)."""
