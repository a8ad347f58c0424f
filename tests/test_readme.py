"""The README quickstart and .ci/run agree."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def _quickstart_commands() -> list[str]:
    text = (ROOT / "README.md").read_text()
    section = text.split("## Quickstart", 1)[1].split("\n## ", 1)[0]
    return [block.strip() for block in re.findall(r"```bash\n(.*?)```", section, re.S)]


def test_quickstart_has_two_commands():
    cmds = _quickstart_commands()
    assert len(cmds) == 2
    assert all("\n" not in c for c in cmds)
    assert cmds[0].startswith("python3.11 -m venv .venv") and "pip install ." in cmds[0]
    assert cmds[0].endswith("cosim run")  # the paper scenario, no arguments
    assert "pytest" in cmds[1]


def test_ci_runs_readme_commands_verbatim():
    ci_lines = (ROOT / ".ci" / "run").read_text().splitlines()
    main_job, tests = _quickstart_commands()
    assert tests in ci_lines and main_job in ci_lines


def test_installed_package_runs_outside_the_source_tree(tmp_path):
    """Every subpackage and data file is installed: the CLI works from a folder without the sources."""
    import os
    import subprocess
    import sys

    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}  # CI: the non-editable install
    res = subprocess.run(
        [sys.executable, "-m", "cosim.platoon.cli", "run", "--set", "run.t_stop=0.05", "-o", "r.mcap", "--quiet"],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
    )
    assert res.returncode == 0, res.stderr
    assert (tmp_path / "r.mcap").stat().st_size > 0
    res = subprocess.run(
        [sys.executable, "-m", "cosim.platoon.cli", "check", "gust"],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
    )
    assert res.returncode == 0, res.stderr
    assert sorted(tmp_path.iterdir()) == [tmp_path / "r.layout.json", tmp_path / "r.mcap"]  # a check writes nothing
    res = subprocess.run(
        [sys.executable, "-m", "cosim.platoon.cli", "build-fmus"], cwd=tmp_path, env=env, capture_output=True, text=True
    )
    assert res.returncode == 0, res.stderr  # builds the FMUs from the installed copy
    assert (tmp_path / "build" / "fmus" / "Gust.fmu").is_file()
    assert (tmp_path / "build" / "fmus" / "UavPlant.fmu").is_file()
