"""Helpers to write small scenario files for tests."""

from __future__ import annotations

import tomllib
from pathlib import Path

import tomli_w

from cosim.platoon.scenario.model import load_scenario, resolve_path


def paper_raw() -> dict:
    return tomllib.loads(resolve_path("paper").read_text())


def write_scenario(tmp_path: Path, changes: dict, name: str = "test.toml", base: dict | None = None) -> Path:
    """The paper scenario with ``changes`` ({"section": {"key": value}}) merged in, written to a file."""
    raw = paper_raw() if base is None else base
    for section, values in changes.items():
        if values is None:
            raw.pop(section, None)
            continue
        raw.setdefault(section, {})
        for k, v in values.items():
            if v is None:
                raw[section].pop(k, None)
            else:
                raw[section][k] = v
    path = tmp_path / name
    path.write_text(tomli_w.dumps(raw))
    return path


def scenario(tmp_path: Path, changes: dict, **kw):
    return load_scenario(write_scenario(tmp_path, changes), **kw)


def build(sc, backend: str = "native"):
    """The platoon of ``sc`` made live with ``backend`` (native classes or FMUs)."""
    from cosim.platoon.running.assembly import build_platoon
    from cosim.platoon.scenario.description import describe

    return build_platoon(describe(sc), backend)
