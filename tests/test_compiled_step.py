"""The compiled step (cosim/vehicle/pinstep/) against the Python path it stands in for.

It is built by the README's install wherever a C++ compiler is (so CI's fresh install holds it
built); its law terms and ABA are the bits of the bindings' on every shipped airframe; the batch
RK4 is held to the one-body reference in tests/test_fast_paths.py; a run writes the same messages
with it and without it (``COSIM_COMPILED=0``), and says which path it took.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys

import numpy as np
import pinocchio as pin
import pytest
from mcap.reader import make_reader

import robots
from cosim.vehicle import compiled
from cosim.vehicle.dynamics import InertiaOverride, VehicleDynamics
from cosim.vehicle.plant import PlantBatch, PlantParams

from .conftest import random_states

needs_built = pytest.mark.skipif(not compiled.AVAILABLE, reason=f"the compiled step is {compiled.path()}")
AIRFRAMES = ["paper_uav", "cf2x", "quad_x", "hex_tilted"]


def test_the_install_built_it_where_a_compiler_is(tmp_path):
    """A C++ compiler on the machine and the step not built means the install lost it quietly."""
    if os.environ.get("COSIM_COMPILED") == "0":
        pytest.skip("turned off by COSIM_COMPILED=0")
    if not (shutil.which("c++") or shutil.which("g++")):
        pytest.skip("no C++ compiler here: the Python path is the one to run")
    assert compiled.AVAILABLE, compiled.path()
    assert compiled.path().startswith("compiled step")
    # and so does a process that imports the installed package, not this tree (the cosim command's)
    code = "from cosim.vehicle import compiled; print(compiled.path())"
    r = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0 and r.stdout.startswith("compiled step"), (r.stdout, r.stderr)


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
    assert compiled.models([chain]) is None
    assert PlantBatch(chain, [PlantParams()], np.zeros((1, 6)), np.zeros((1, 6)))._cpp is None


@needs_built
def test_wrong_arrays_are_refused_by_name():
    dyn = VehicleDynamics(robots.path("paper_uav"))
    pb = PlantBatch(dyn, [PlantParams(), PlantParams()], np.zeros((2, 6)), np.zeros((2, 6)))
    args = [pb.q, pb.v, pb.tau_q, pb.extra_q, pb.D_lin, pb.D_quad, pb.scale, pb._base, 1e-3, 1]
    outs = [np.empty((6, 2), order="F") for _ in range(3)]
    pb._cpp.rk4(*args, *outs)  # as given: fine
    bad = list(args)
    bad[2] = np.ascontiguousarray(pb.tau_q)  # C order: the C++ side would read it transposed
    with pytest.raises(ValueError, match="tau: must be a Fortran-ordered"):
        pb._cpp.rk4(*bad, *outs)
    with pytest.raises(ValueError, match="base must be"):
        pb._cpp.rk4(*args[:7], np.zeros((3, 6)), 1e-3, 1, *outs)
    with pytest.raises(TypeError):  # float32 is not converted (a copy would lose the writes)
        pb._cpp.rk4(*args, outs[0].astype(np.float32), outs[1], outs[2])
    frozen = np.empty((6, 2), order="F")
    frozen.flags.writeable = False
    with pytest.raises(ValueError, match="v_out: is read-only"):
        pb._cpp.rk4(*args, outs[0], frozen, outs[2])
    with pytest.raises(ValueError, match="v: wrong shape"):  # n is q's: the others must have it
        pb._cpp.rk4(np.zeros((6, 3), order="F"), *args[1:], *outs)
    with pytest.raises(IndexError, match="no model 3"):
        pb._cpp.aba(3, np.zeros(6), np.zeros(6), np.zeros(6))


def _messages(path):
    with open(path, "rb") as f:
        return [(c.topic, m.log_time, m.data) for _, c, m in make_reader(f).iter_messages(log_time_order=True)]


@needs_built
@pytest.mark.parametrize("scenario", ["paper", "mixed"])
def test_a_run_writes_the_same_messages_on_either_path(tmp_path, scenario):
    """The paper platoon (batched plants and controllers) and the mixed one (a plant alone, FMUs
    among the components): every message the same bytes with and without the compiled step."""
    out = {}
    for flag in ("1", "0"):
        log = tmp_path / f"{scenario}-{flag}.mcap"
        r = subprocess.run(
            [sys.executable, "-m", "cosim.platoon.cli", "run", scenario, "--set", "run.t_stop=0.4", "-o", str(log)],
            env={**os.environ, "COSIM_COMPILED": flag},
            cwd=tmp_path,
            capture_output=True,
            text=True,
            timeout=600,
        )
        assert r.returncode == 0, r.stderr
        header = next(line for line in r.stdout.splitlines() if line.startswith("scenario "))
        assert f"dynamics {'compiled' if flag == '1' else 'python'}" in header, header
        out[flag] = _messages(log)
    assert len(out["1"]) > 100
    assert out["1"] == out["0"]


@needs_built
def test_the_extension_loaded_was_built_from_the_sources_beside_it(tmp_path):
    """The loader refuses an extension built from other C++ sources than the tree's (a stale install
    under a source tree, as ``python -m pytest`` at the repository root imports): the hash it was
    built with is the tree's, and one changed byte changes it."""
    tree = compiled.HERE / "pinstep"
    ours = compiled._source_hash(tree)
    if ours is None:
        pytest.skip("an installed package without its C++ sources: nothing to compare")
    assert compiled._module is not None and compiled._module.source_hash == ours
    for f in tree.glob("*.[ch]pp"):
        (tmp_path / f.name).write_bytes(f.read_bytes())
    f = next(tmp_path.glob("aba.cpp"))
    f.write_bytes(f.read_bytes() + b"\n")
    assert compiled._source_hash(tmp_path) != ours


@needs_built
@pytest.mark.parametrize("substeps", [1, 3])
def test_the_plant_batchs_one_call_step_is_its_pieces_bits(substeps):
    """A plant batch's step as one compiled call (the held inputs, the disturbance at the stage times,
    the C++ RK4 through its C entry, the checks, the outputs) writes the bits its pieces write, an
    actuator fault included, and stops on the same body with the same message."""
    from cosim.platoon.components.plant import PlantComponent
    from cosim.vehicle.errors import EulerSingularityError

    n, rng = 4, np.random.default_rng(5)
    eta0 = rng.normal(size=(n, 6)) * [1, 1, 1, 0.1, 0.1, 0.1]

    def group(fused: bool, theta1: float | None = None):
        members = []
        for i in range(n):
            e = eta0[i].copy()
            if i == 1 and theta1 is not None:
                e[4] = theta1
            fault = {"fault_axis": 2, "fault_scale": 0.3, "fault_start": 0.002, "fault_stop": 0.006} if i == 2 else {}
            members.append(PlantComponent(f"plant_{i}", {"eta0": tuple(e), "substeps": substeps, **fault}))
        width = {k: sum(v.size for v in members[0].of(k)) for k in ("input", "output")}
        inputs, outputs = np.zeros((n, width["input"])), np.zeros((n, width["output"]))
        g = PlantComponent.make_batch(members, inputs, outputs)
        g.setup(0.0)
        assert g.one_call is not None
        if not fused:
            g.one_call = None
        return g, inputs, outputs

    (a, ia, oa), (b, ib, ob) = group(True), group(False)
    for k in range(10):
        ia[:] = ib[:] = rng.normal(size=ia.shape) * 5.0 + 10.0
        a.step(k * 1e-3, 1e-3)
        b.step(k * 1e-3, 1e-3)
        assert oa.tobytes() == ob.tobytes(), k
        for x in ("q", "v", "a", "tau_q", "extra_q", "base_now"):
            assert getattr(a.pb, x).tobytes() == getattr(b.pb, x).tobytes(), (k, x)
    near = np.pi / 2 - 0.049  # inside the 0.05 rad margin after one step
    raised = []
    for fused in (True, False):
        g, inp, _ = group(fused, theta1=near)
        with pytest.raises(EulerSingularityError) as e:
            g.step(0.0, 1e-3)
        raised.append((str(e.value), g.current.name))
    assert raised[0] == raised[1] and raised[0][1] == "plant_1"


@needs_built
def test_the_paper_platoons_batches_step_in_one_call_each():
    """With the compiled step built, the paper platoon's plant and controller batches each take one
    compiled call a step (tests/test_fast_paths.py holds a batched run to the per-component one, link
    losses and latency included, and the run above to the Python path)."""
    from cosim.core.orchestrator import Orchestrator
    from cosim.platoon.components.controller import ControllerGroup
    from cosim.platoon.components.plant import PlantGroup
    from cosim.platoon.running.assembly import build_platoon, describe
    from cosim.platoon.scenario.model import load_scenario

    pl = build_platoon(describe(load_scenario("paper", ["run.t_stop=0.01"])))
    orch = Orchestrator(pl.system, 1e-3, 0.0, 0.01, observers=[])
    assert orch.run().status == "ok"
    groups = {type(g): g for g in orch._sampled + orch._continuous}
    assert groups[ControllerGroup].compiled_part() is not None and len(groups[ControllerGroup].members) == 5
    assert groups[PlantGroup].one_call is not None and len(groups[PlantGroup].members) == 5
