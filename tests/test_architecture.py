"""The joins: one declaration per component, one system description per scenario, three layers.

- every FMU's parameters (names, kinds, defaults, units, bounds, descriptions) are the component
  class's declaration, generated, not copied;
- the native, FMU and SSP builds of a scenario are the same system description;
- the core imports nothing of the vehicle or platoon layers, and no import cycle exists;
- checking a scenario with an ``[[fmu]]`` writes nothing.
"""

from __future__ import annotations

import ast
import os
import subprocess
import sys
from pathlib import Path

import pytest
from fmpy import read_model_description

from cosim.core.fmu import FmuComponent
from cosim.core.ssp_read import read_ssp
from cosim.core.system import ComponentSpec
from cosim.core.variables import choices_in
from cosim.platoon.components import KINDS
from cosim.platoon.components.fmu_catalogue import BUILD_DIR, catalogue, ensure_fmus
from cosim.platoon.interop.ssp_export import export_ssp
from cosim.platoon.running.assembly import build_platoon
from cosim.platoon.scenario.description import describe
from cosim.platoon.scenario.model import load_scenario

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def fmus():
    return ensure_fmus((5,), BUILD_DIR)


def _start(sv):
    conv = {"Real": float, "Integer": int, "Boolean": lambda s: str(s).lower() in ("true", "1"), "String": str}
    return conv[sv.type](sv.start)


@pytest.mark.parametrize("spec", catalogue((5,)), ids=lambda s: s.model_identifier)
def test_fmu_parameters_are_the_declaration(fmus, spec):
    md = read_model_description(str(fmus[spec.model_identifier]), validate=False)
    fmu_params = {sv.name: sv for sv in md.modelVariables if sv.causality == "parameter"}
    expected = set()
    kind_type = {"real": "Real", "integer": "Integer", "boolean": "Boolean", "string": "String"}
    for p in spec.component.params:
        for j, scalar in enumerate(p.scalar_names()):
            expected.add(scalar)
            sv = fmu_params[scalar]
            default = p.default[j] if p.size > 1 else p.default
            # a choice is an FMI Integer, its index, with the choices listed in its description
            assert sv.type == kind_type[p.fmi_kind], scalar
            assert _start(sv) == p.to_fmi(default), (scalar, sv.start, default)
            assert (sv.unit or "") == p.unit_of(j), scalar
            assert sv.description == p.fmi_description(), scalar
            if p.choices is not None:
                assert choices_in(sv.description) == p.choices and p.choices[_start(sv)] == default, scalar
            if sv.type in ("Real", "Integer"):
                lo, hi = p.fmi_bounds()
                assert (None if sv.min is None else float(sv.min)) == lo, scalar
                assert (None if sv.max is None else float(sv.max)) == hi, scalar
    assert set(fmu_params) == expected  # nothing the class does not declare
    # the variables too: every declared input and output, with its unit
    svs = {sv.name: sv for sv in md.modelVariables}
    for v in spec.component.declare(**dict(spec.structure)):
        for j, scalar in enumerate(v.scalar_names()):
            assert svs[scalar].causality == v.causality and (svs[scalar].unit or "") == v.unit_of(j), scalar


def _grouped(comp: FmuComponent) -> dict:
    """An FMU component's scalar parameter values regrouped by declared name."""
    from cosim.core.ssp_read import _group_parameters

    def value(sv, v):  # a choice is set as its index (Param.fmi_kind): compare the choice itself
        choices = choices_in(sv.description) if sv.type == "Integer" else None
        return choices[v] if choices is not None else v

    return _group_parameters({sv.name: value(sv, v) for sv, v in comp.parameters})


@pytest.mark.parametrize("name", ["paper", "gust"])
def test_native_fmu_and_ssp_builds_are_one_description(fmus, tmp_path, name):
    sc = load_scenario(name, ["run.t_stop=0.5"])
    desc = describe(sc)
    assert [c.name for c in desc.components][:4] == ["reference", "network", "controller_1", "plant_1"]
    native = build_platoon(desc, "native")
    fmu = build_platoon(desc, "fmu")
    try:
        for spec in desc.components:
            n, f = native.system.components[spec.name], fmu.system.components[spec.name]
            assert type(n) is (FmuComponent if spec.kind == "fmu" else KINDS[spec.kind]), spec.name
            assert isinstance(f, FmuComponent)
            if spec.kind != "fmu":
                assert n.p == dict(spec.parameters), spec.name  # the native component runs these values
            assert _grouped(f) == {
                k: (tuple(float(x) for x in v) if isinstance(v, tuple) else v) for k, v in spec.parameters.items()
            }, spec.name
            assert n.sampled == f.sampled == (spec.sampled or KINDS.get(spec.kind, FmuComponent).sampled)
        assert native.system.connections == fmu.system.connections == list(desc.connections)
    finally:
        for c in list(native.system.components.values()) + list(fmu.system.components.values()):
            c.terminate()
    pkg = read_ssp(export_ssp(sc, tmp_path / f"{name}.ssp"))
    try:
        back = pkg.description

        def norm(c: ComponentSpec) -> ComponentSpec:  # a foreign FMU's file is the package's copy
            return (
                c
                if c.kind != "fmu"
                else ComponentSpec(c.name, c.kind, c.parameters, c.structure, Path(c.source).name, c.sampled)
            )

        assert [norm(c) for c in back.components] == [
            norm(
                ComponentSpec(
                    c.name,
                    c.kind,
                    c.parameters,
                    c.structure,
                    c.source.split(":")[-1] + ".fmu" if c.source and c.source.startswith("builtin:") else c.source,
                    c.sampled,
                )
            )
            for c in desc.components
        ]
        assert back.connections == desc.connections
        assert (back.t_start, back.t_stop, back.h, back.master, back.name) == (
            desc.t_start,
            desc.t_stop,
            desc.h,
            desc.master,
            desc.name,
        )
    finally:
        pkg.cleanup()


# --- layers ----------------------------------------------------------------------------------------
def _modules() -> dict[str, Path]:
    out = {}
    for pkg in ("cosim", "controllers", "fmus", "robots"):
        for f in (ROOT / pkg).rglob("*.py"):
            parts = list(f.relative_to(ROOT).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            out[".".join(parts)] = f
    return out


def _imports(name: str, path: Path, known: set[str]) -> set[str]:
    """Our modules that ``name`` imports anywhere in its file (module level or inside functions)."""
    is_pkg = path.name == "__init__.py"
    base = name.split(".") if is_pkg else name.split(".")[:-1]
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        targets = []
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            mod = node.module or ""
            if node.level:
                mod = ".".join(base[: len(base) - node.level + 1] + ([mod] if mod else []))
            # ``from pkg import sub`` imports the module ``pkg.sub``; ``from pkg import name``, ``pkg``
            subs = [f"{mod}.{a.name}" for a in node.names]
            targets = [t for t in subs if t in known] or [mod]
            if len(targets) < len(subs) and mod not in targets:
                targets.append(mod)
        for t in targets:
            while t and t not in known:
                t = t.rpartition(".")[0]
            if t and t != name:
                found.add(t)
    return found


def _layer(mod: str) -> str:
    for prefix in ("cosim.core", "cosim.vehicle", "cosim.platoon"):
        if mod == prefix or mod.startswith(prefix + "."):
            return prefix
    return mod if mod in BASE else mod.split(".")[0]


#: the bottom of the house, which every layer may import and which imports nothing of ours but itself:
#: the root of our errors, the compiled core, installed versions
BASE = {"cosim.errors", "cosim.compiled_core", "cosim.distribution"}

#: what each layer may import of ours (docs/architecture.md, "Layers")
ALLOWED = {
    # of the core: DECLARATIONS alone; of the vehicle: NOMINAL alone
    "controllers": {"controllers", "cosim.core", "cosim.vehicle", "cosim"} | BASE,
    "robots": {"robots"},
    "cosim.errors": set(),
    "cosim.compiled_core": {"cosim.errors"},
    "cosim.distribution": set(),
    "cosim": {"cosim"} | BASE,
    "cosim.core": {"cosim.core"} | BASE,
    "cosim.vehicle": {"cosim.vehicle"} | BASE,
    "fmus": {"fmus", "cosim.core", "cosim"} | BASE,
    "cosim.platoon": {
        "cosim.platoon",
        "cosim.core",
        "cosim.vehicle",
        "cosim",
        *BASE,
        "controllers",
        "robots",
        "fmus",
    },
}


#: the law takes of the core only how parameters are declared and checked, and their error
DECLARATIONS = {"cosim.core", "cosim.core.variables", "cosim.core.errors"}
#: what the law needs of a vehicle: its nominal model
NOMINAL = {"cosim.vehicle.dynamics"}


def test_layers_import_one_way_and_without_cycles():
    mods = _modules()
    graph = {m: _imports(m, p, set(mods)) for m, p in mods.items()}
    bad = [f"{m} imports {t}" for m, ts in graph.items() for t in ts if _layer(t) not in ALLOWED[_layer(m)]]
    bad += [
        f"{m} imports {t}"
        for m, ts in graph.items()
        if _layer(m) == "controllers"
        for t in ts
        if (_layer(t) == "cosim.core" and t not in DECLARATIONS) or (_layer(t) == "cosim.vehicle" and t not in NOMINAL)
    ]
    assert bad == []
    # no cycle between modules (a package's __init__ counts as the module it is)
    state: dict[str, int] = {}
    cycle: list[str] = []

    def visit(m: str, stack: list[str]) -> bool:
        state[m] = 1
        for t in sorted(graph[m]):
            if state.get(t) == 1:
                cycle.extend(stack[stack.index(t) :] + [t] if t in stack else [m, t])
                return True
            if state.get(t) is None and visit(t, stack + [t]):
                return True
        state[m] = 2
        return False

    for m in sorted(graph):
        if state.get(m) is None and visit(m, [m]):
            break
    assert cycle == [], " -> ".join(cycle)


def test_layer_test_sees_a_violation(tmp_path):
    """The layer rule would catch a core module importing the platoon (the test can fail)."""
    f = tmp_path / "x.py"
    f.write_text("from ..platoon.scenario.model import Scenario\n")
    found = _imports("cosim.core.x", f, {"cosim.platoon.scenario.model", "cosim.platoon"})
    assert found == {"cosim.platoon.scenario.model"}
    assert _layer("cosim.platoon.scenario.model") not in ALLOWED["cosim.core"]


# --- a check writes nothing ------------------------------------------------------------------------
def _tree(root: Path) -> set[str]:
    return {str(p.relative_to(root)) for p in root.rglob("*")}


@pytest.mark.parametrize("target", ["gust", "file"])
def test_check_with_an_fmu_leaves_the_file_system_unchanged(fmus, tmp_path, target):
    work, tmp = tmp_path / "work", tmp_path / "tmp"
    work.mkdir()
    tmp.mkdir()
    scenario = "gust"
    if target == "file":  # an [[fmu]] given by path: it is opened (extracted to TMPDIR) and cleaned up
        import shutil

        import tomli_w

        raw = load_scenario("gust").model_dump(exclude={"source"}, exclude_none=True)
        shutil.copy(fmus["Gust"], work / "MyGust.fmu")
        raw["fmu"][0]["path"] = "MyGust.fmu"
        (work / "s.toml").write_text(tomli_w.dumps(raw))
        scenario = "s.toml"
    before_work, before_tmp = _tree(work), _tree(tmp)
    env = {**os.environ, "TMPDIR": str(tmp)}
    res = subprocess.run(
        [sys.executable, "-m", "cosim.platoon.cli", "check", scenario],
        cwd=work,
        env=env,
        capture_output=True,
        text=True,
    )
    assert res.returncode == 0, res.stderr
    assert _tree(work) == before_work and _tree(tmp) == before_tmp


def test_loading_a_scenario_builds_nothing(tmp_path):
    """Loading and checking a scenario with a builtin C FMU (gust) in a fresh process, in an empty
    folder: the FMU builder is not even imported and no build/ folder appears."""
    import subprocess
    import sys

    code = (
        "import sys\n"
        "from cosim.platoon.scenario.model import load_scenario\n"
        "sc = load_scenario('gust')\n"
        "assert sc.fmu and sc.fmu[0].path == 'builtin:Gust'\n"
        "print(sorted(m for m in sys.modules\n"
        "             if m.startswith(('fmus', 'cosim.platoon.components.fmu_catalogue', 'pythonfmu'))))"
    )
    r = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == "[]" and not (tmp_path / "build").exists()
