"""The dependencies are ranges, pinned for CI by constraints.txt: every requirement of pyproject.toml
(the runtime's and the test extra's) is a lower bound, or exact with the reason on its line; every one
has its version in constraints.txt, within its range."""

from __future__ import annotations

import re
import tomllib
from pathlib import Path

from packaging.requirements import Requirement
from packaging.utils import canonicalize_name

ROOT = Path(__file__).resolve().parents[1]


def _pins() -> dict[str, str]:
    pins = {}
    for line in (ROOT / "constraints.txt").read_text().splitlines():
        line = line.split("#")[0].strip()
        if line:
            name, version = line.split("==")
            pins[canonicalize_name(name)] = version
    return pins


def _requirement_lines() -> list[str]:
    """pyproject.toml's requirement lines, with their comments (tomllib drops those)."""
    text = (ROOT / "pyproject.toml").read_text()
    block = text.split("dependencies = [", 1)[1].split("]", 1)[0] + text.split("test = [", 1)[1].split("]", 1)[0]
    return [line.strip() for line in block.splitlines() if line.strip().startswith('"')]


def test_every_requirement_is_a_range_or_exact_for_a_stated_reason():
    for line in _requirement_lines():
        quoted = re.match(r'"([^"]+)"', line)
        assert quoted, line
        req = Requirement(quoted.group(1))
        ops = {s.operator for s in req.specifier}
        assert ops == {">="} or (ops == {"=="} and "# exact:" in line), line


def test_constraints_pin_every_requirement_within_its_range():
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    pins = _pins()
    for spec in project["dependencies"] + project["optional-dependencies"]["test"]:
        req = Requirement(spec)
        name = canonicalize_name(req.name)
        assert name in pins, f"{req.name} is not in constraints.txt"
        assert req.specifier.contains(pins[name], prereleases=True), (spec, pins[name])
