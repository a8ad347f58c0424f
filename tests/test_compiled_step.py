"""The compiled core (cosim/compiled_core/): built by the README's install (so CI's fresh install
holds it built) from the sources beside its loader; its law terms and ABA are the bits of Pinocchio's
bindings on every shipped airframe; bad arrays are refused by name. The plants' and the law's steps are
held to their oracles in tests/test_plant_core.py and tests/test_law_core.py."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pinocchio as pin
import pytest

import robots
from cosim import compiled_core as compiled
from cosim.vehicle.dynamics import InertiaOverride, VehicleDynamics

from .conftest import random_states

needs_built = pytest.mark.skipif(not compiled.AVAILABLE, reason=f"the compiled step is {compiled.path()}")
AIRFRAMES = ["paper_uav", "cf2x", "quad_x", "hex_tilted"]


def test_the_install_built_it(tmp_path):
    """The install builds the core (it stops without a compiler): this process and one that imports the
    installed package, not this tree (the cosim command's), both load it."""
    assert compiled.AVAILABLE, compiled.path()
    assert compiled.path().startswith("compiled core")
    # and so does a process that imports the installed package, not this tree (the cosim command's)
    code = "from cosim import compiled_core as compiled; print(compiled.path())"
    r = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0 and r.stdout.startswith("compiled core"), (r.stdout, r.stderr)


@needs_built
def test_law_terms_and_aba_are_the_bindings_bits_on_every_airframe():
    dyns = [VehicleDynamics(robots.path(a)) for a in AIRFRAMES]
    dyns.append(VehicleDynamics(robots.path("paper_uav"), InertiaOverride(1.3, (0.01, 0.0, 0.02))))
    cpp = compiled.models(dyns)
    n = len(dyns)
    for seed, (eta, eta_dot, tau) in enumerate(random_states(7, n=60)):
        own = np.empty((n, 3, 6))
        own[:, 0], own[:, 1], own[:, 2] = eta + 0.01 * np.arange(n)[:, None], eta_dot, np.nan
        M, C, G = np.empty((n, 6, 6)), np.empty((n, 6)), np.empty((n, 6))
        cpp.terms(own, M, C, G)
        for k, d in enumerate(dyns):
            Mr, Cr, Gr = d.terms(own[k, 0], own[k, 1])
            np.testing.assert_array_equal(M[k], Mr, AIRFRAMES[k % len(AIRFRAMES)])
            np.testing.assert_array_equal(C[k], Cr)
            np.testing.assert_array_equal(G[k], Gr)
            q, v = own[k, 0][[0, 1, 2, 5, 4, 3]], own[k, 1][[0, 1, 2, 5, 4, 3]]
            ref = pin.aba(d.model, d.data, q, v, tau, pin.Convention.WORLD)
            np.testing.assert_array_equal(cpp.aba(k, q, v, tau), ref)


@needs_built
def test_the_six_joint_chain_has_no_compiled_form():
    chain = VehicleDynamics(robots.path("paper_uav"), joints="chain")
    with pytest.raises(ValueError, match="joints='spherical', not 'chain'"):
        compiled.models([chain])


@needs_built
def test_wrong_arrays_are_refused_by_name():
    dyn = VehicleDynamics(robots.path("paper_uav"))
    models = compiled.models([dyn])
    cols = [np.zeros((6, 2), order="F") for _ in range(7)]
    args = [*cols, np.zeros((4, 6)), 1e-3, 1]
    outs = [np.empty((6, 2), order="F") for _ in range(3)]
    models.rk4(*args, *outs)  # as given: fine
    bad = list(args)
    bad[2] = np.ascontiguousarray(cols[2])  # C order: the C++ side would read it transposed
    with pytest.raises(ValueError, match="tau: must be a Fortran-ordered"):
        models.rk4(*bad, *outs)
    with pytest.raises(ValueError, match="base must be"):
        models.rk4(*args[:7], np.zeros((3, 6)), 1e-3, 1, *outs)
    with pytest.raises(TypeError):  # float32 is not converted (a copy would lose the writes)
        models.rk4(*args, outs[0].astype(np.float32), outs[1], outs[2])
    frozen = np.empty((6, 2), order="F")
    frozen.flags.writeable = False
    with pytest.raises(ValueError, match="v_out: is read-only"):
        models.rk4(*args, outs[0], frozen, outs[2])
    with pytest.raises(ValueError, match="v: wrong shape"):  # n is q's: the others must have it
        models.rk4(np.zeros((6, 3), order="F"), *args[1:], *outs)
    with pytest.raises(IndexError, match="no model 3"):
        models.aba(3, np.zeros(6), np.zeros(6), np.zeros(6))


@needs_built
def test_the_extension_loaded_was_built_from_the_sources_beside_it(tmp_path):
    """The loader refuses an extension built from other C++ sources than the tree's (a stale install
    under a source tree, as ``python -m pytest`` at the repository root imports): the hash it was
    built with is the tree's, and one changed byte changes it."""
    tree = compiled.HERE
    ours = compiled._source_hash(tree)
    if ours is None:
        pytest.skip("an installed package without its C++ sources: nothing to compare")
    assert compiled._loaded is not None and compiled._loaded.source_hash == ours
    for f in tree.glob("*.[ch]pp"):
        (tmp_path / f.name).write_bytes(f.read_bytes())
    f = next(tmp_path.glob("aba.cpp"))
    f.write_bytes(f.read_bytes() + b"\n")
    assert compiled._source_hash(tmp_path) != ours


@needs_built
def test_the_paper_platoons_batches_step_in_one_call_each():
    """With the compiled step built, the paper platoon's plant and controller batches each take one
    compiled call a step (tests/test_fast_paths.py holds a batched run to the per-component one, link
    losses and latency included, and the run above to the Python path)."""
    from cosim.core.orchestrator import Orchestrator
    from cosim.platoon.components.controller import ControllerGroup
    from cosim.platoon.components.plant import PlantGroup
    from cosim.platoon.running.assembly import build_platoon
    from cosim.platoon.scenario.description import describe
    from cosim.platoon.scenario.model import load_scenario

    pl = build_platoon(describe(load_scenario("paper", ["run.t_stop=0.01"])))
    orch = Orchestrator(pl.system, 1e-3, 0.0, 0.01, observers=[])
    assert orch.run().status == "ok"
    groups = {type(g): g for g in orch._sampled + orch._continuous}
    assert groups[ControllerGroup].compiled_part() is not None and len(groups[ControllerGroup].members) == 5
    assert groups[PlantGroup].compiled_part() is not None and len(groups[PlantGroup].members) == 5
