"""The plugin entry points numba and pydantic look for, from one scan (cosim/entry_points.py): a numba
extension and a pydantic plugin installed beside the project are found and loaded as numba and
pydantic find them, and the scan's answers are importlib.metadata's."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import cosim

ROOT = Path(cosim.__file__).resolve().parents[1]

PLUGIN = """
import json, os
CALLS = []

def init():  # numba calls its extensions' `init` once
    CALLS.append("numba")
    with open(os.environ["PLUGIN_LOG"], "a") as f:
        f.write(json.dumps(["numba_init"]) + "\\n")


class Plugin:  # pydantic's plugin protocol: told of every schema validator made
    def new_schema_validator(self, schema, schema_type, schema_type_path, schema_kind, config, plugin_settings):
        with open(os.environ["PLUGIN_LOG"], "a") as f:
            f.write(json.dumps(["pydantic", getattr(schema_type, "__name__", str(schema_type))]) + "\\n")
        return None, None, None


plugin = Plugin()
"""


def _dist(folder: Path, name: str, entry_points: str, module: str | None = None) -> None:
    info = folder / f"{name}-1.0.dist-info"
    info.mkdir(parents=True)
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {name}\nVersion: 1.0\n")
    (info / "entry_points.txt").write_text(entry_points)
    if module is not None:
        (folder / f"{name}.py").write_text(module)


def _run(code: str, path: list[Path], log: Path) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if not k.startswith("NUMBA_")}
    env["PYTHONPATH"] = os.pathsep.join([*map(str, path), str(ROOT)])
    env["PLUGIN_LOG"] = str(log)
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, env=env, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    return out


def test_a_numba_extension_and_a_pydantic_plugin_are_found_and_loaded(tmp_path):
    site = tmp_path / "site"
    eps = "[numba_extensions]\ninit = cosim_test_plugin:init\n\n[pydantic]\ntest = cosim_test_plugin:plugin\n"
    _dist(site, "cosim_test_plugin", eps, PLUGIN)
    log = tmp_path / "plugin.log"
    code = (
        "import numpy as np\n"
        "from cosim.platoon.scenario.model import load_scenario\n"  # pydantic's models: its plugins
        "from cosim.kernel_cache import njit\n"
        "assert njit(lambda x: x + 1)(1) == 2\n"  # numba's first dispatch: its extensions
        "assert njit(lambda x: x + 2)(1) == 3\n"
        "from numba.core import entrypoints\n"
        "from pydantic.plugin import _loader\n"
        "import cosim.entry_points as E\n"
        "print(type(entrypoints.importlib_metadata).__name__, type(_loader.importlib_metadata).__name__)\n"
        "print(sorted(_loader._plugins))\n"
    )
    out = _run(code, [site], log).stdout.split("\n")
    assert out[0] == "ScannedMetadata ScannedMetadata"  # both found it through the one scan
    assert out[1] == "['cosim_test_plugin:plugin']"
    calls = [json.loads(line) for line in log.read_text().splitlines()]
    assert calls.count(["numba_init"]) == 1  # once, as numba calls it
    told = {c[1] for c in calls if c[0] == "pydantic"}
    assert {"Scenario", "RunSection", "PlatoonSection"} <= told  # pydantic told the plugin of our models


def test_the_scans_answers_are_importlib_metadatas(tmp_path):
    """Two folders on the path with a distribution of the same name (importlib.metadata keeps the
    first for entry_points(), and pydantic goes through both), a third distribution, and one whose
    file names the groups only in another section's value."""
    a, b = tmp_path / "a", tmp_path / "b"
    _dist(a, "dup_pkg", "[numba_extensions]\ninit = first:init\n\n[pydantic]\np = first:plugin\n")
    _dist(b, "dup_pkg", "[numba_extensions]\ninit = second:init\n\n[pydantic]\np = second:plugin\n")
    _dist(b, "other_pkg", "[numba_extensions]\ninit = other:init\nnot_init = other:x\n")
    _dist(b, "quiet_pkg", "[console_scripts]\nq = quiet:main [pydantic]\n")
    code = (
        "import importlib.metadata as im, json\n"
        "from cosim.entry_points import ScannedMetadata\n"
        "sm = ScannedMetadata()\n"
        "numba = lambda m: [(e.name, e.value)\n"
        "    for e in m.entry_points().select(group='numba_extensions', name='init')]\n"
        "pyd = lambda m: [(e.name, e.value)\n"
        "    for d in m.distributions() for e in d.entry_points if e.group == 'pydantic']\n"
        "print(json.dumps([numba(sm), numba(im), pyd(sm), pyd(im)]))\n"
    )
    ours_numba, their_numba, ours_pyd, their_pyd = json.loads(_run(code, [a, b], tmp_path / "log").stdout)
    assert ours_numba == their_numba == [["init", "first:init"], ["init", "other:init"]]
    assert ours_pyd == their_pyd == [["p", "first:plugin"], ["p", "second:plugin"]]
