"""``cosim check``, ``cosim scenarios``, ``cosim vehicles``: what is there and whether it is valid."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .codes import EXIT_BAD_INPUT, EXIT_OK


def describe_vehicle(path: Path) -> list[str]:
    """What ``cosim vehicles PATH`` says of one URDF: mass properties, rotors and their limits, the
    allocation's rank, the hover thrust fraction, and what was imported, locked or ignored."""
    import numpy as np

    from ...vehicle.allocation import allocation_matrix
    from ...vehicle.dynamics import VehicleDynamics

    dyn = VehicleDynamics(path)
    a = dyn.airframe
    lines = [
        f"{path}: {a.name}",
        f"  mass {dyn.mass:.6g} kg, centre of mass {np.round(dyn.com, 6).tolist()} m (root link frame)",
        f"  inertia about the centre of mass [kg m^2]: {np.round(dyn.inertia_com, 9).tolist()}",
    ]
    if a.rotors:
        A = allocation_matrix(a.rotors)
        rank = int(np.linalg.matrix_rank(A))
        lift = sum(float(r.thrust_max * r.axis[2]) for r in a.rotors)
        lines.append(
            f"  {len(a.rotors)} rotors, allocation rank {rank} of 6"
            + (" (fully actuated)" if rank == 6 else " (under-actuated: thrust along the body axis)")
        )
        for r in a.rotors:
            lines.append(
                f"    {r.link}: at {np.round(r.position, 4).tolist()} m, axis {np.round(r.axis, 3).tolist()}, "
                f"spin {'+' if r.direction > 0 else '-'}, thrust <= {r.thrust_max:.4g} N, "
                f"k_f {r.thrust_coefficient:.4g} N s^2/rad^2, k_m {r.torque_coefficient:.4g} m"
            )
        weight = dyn.mass * 9.81
        lines.append(
            f"  hover thrust fraction {weight / lift:.3f} (weight {weight:.4g} N, upward thrust <= {lift:.4g} N)"
            if lift > 0
            else "  no rotor thrusts upward: it cannot hover"
        )
    else:
        lines.append("  no rotors (generalized actuation only)")
    lines += [f"  note: {n}" for n in a.notes] + [f"  warning: {w}" for w in a.warnings]
    return lines


def write_vehicle_files(urdfs: list[Path], folder: Path) -> int:
    """Each URDF's vehicle file (what the native plant FMU reads of it) as ``folder/<stem>.txt``."""
    from ...core.outputs import write_atomic
    from ...vehicle.dynamics import VehicleDynamics
    from ..components.plant import vehicle_file

    folder.mkdir(parents=True, exist_ok=True)
    for urdf in urdfs:
        dest = folder / f"{urdf.stem}.txt"
        print(write_atomic(dest, vehicle_file(VehicleDynamics(urdf))))
    return EXIT_OK


def cmd_vehicles(args: argparse.Namespace) -> int:
    import robots

    from ...vehicle.dynamics import VehicleDynamics

    if args.fmu_data:
        urdfs = [Path(p) for p in args.urdf] or [robots.path(n) for n in robots.available()]
        return write_vehicle_files(urdfs, Path(args.fmu_data))
    if args.urdf:
        for p in args.urdf:
            print("\n".join(describe_vehicle(Path(p))))
        return EXIT_OK
    for name in robots.available():
        dyn = VehicleDynamics(robots.path(name))
        print(
            f"{name:12s} mass {dyn.mass:6.3f} kg  inertia diag {dyn.inertia_com.diagonal().round(5).tolist()}"
            f"  rotors {len(dyn.airframe.rotors)}"
        )
    return EXIT_OK


def cmd_scenarios(args: argparse.Namespace) -> int:
    from ..scenario.model import load_scenario, shipped_scenarios

    for name, path in sorted(shipped_scenarios().items()):
        sc = load_scenario(path)
        print(f"{name:16s} {sc.run.description}")
    return EXIT_OK


def checked_scenario(args: argparse.Namespace):
    """The scenario of ``args`` with its load-time checks run: ``(scenario, None)`` or ``(None, exit code)``."""
    from ..scenario.checks import check_scenario, scenario_warnings, vehicle_warnings
    from ..scenario.model import load_scenario

    sc = load_scenario(args.scenario, args.set, args.preset)
    problems = check_scenario(sc)
    for p in problems:
        print(p, file=sys.stderr)
    if not problems:
        for w in vehicle_warnings(sc) + scenario_warnings(sc):
            print(f"{sc.source}: warning: {w}", file=sys.stderr)
    return (None, EXIT_BAD_INPUT) if problems else (sc, None)


def cmd_check(args: argparse.Namespace) -> int:
    if args.scenario and str(args.scenario).endswith(".ssp"):
        return check_ssp(Path(args.scenario), args.set or [])
    if args.scenario and str(args.scenario).endswith(".fmu"):
        return check_fmu(Path(args.scenario), args.set or [])
    sc, code = checked_scenario(args)
    if sc is None:
        return code
    print(
        f"{sc.source}: ok ({sc.platoon.count} UAVs, preset {sc.preset}, {sc.run.t_stop - sc.run.t_start:g} s "
        f"at h = {sc.run.h:g} s)"
    )
    return EXIT_OK


def check_ssp(path: Path, overrides: list[str]) -> int:
    """An SSP package as a run would read it, with the same ``--set`` (its SSD, parameters, FMUs, and
    the scenario an exported package carries, against its system); nothing is instantiated."""
    from ...core.ssp_read import read_ssp
    from ..running.run import embedded_scenario, package_notes
    from .run import experiment_overrides

    pkg = read_ssp(path, experiment_overrides(overrides, "an SSP package")[0])
    try:
        desc = pkg.description
        sc = embedded_scenario(path, pkg.resources, desc)
        for line in package_notes(pkg):
            print(f"{path}: note: {line}", file=sys.stderr)
    finally:
        pkg.cleanup()
    what = f"a platoon of {sc.platoon.count} UAVs, " if sc is not None else ""
    print(
        f"{path}: ok ({what}{len(desc.components)} components, {len(desc.connections)} connections, "
        f"{desc.t_stop - desc.t_start:g} s at h = {desc.h:g} s)"
    )
    return EXIT_OK


def check_fmu(path: Path, overrides: list[str]) -> int:
    """One FMU as ``cosim run MODEL.fmu`` would run it, with the same ``--set`` (its archive, model
    description, parameter and input values, experiment); nothing is instantiated."""
    from ...core.fmu_me import ModelExchange
    from ...core.fmu_run import fmu_experiment, fmu_system
    from .run import experiment_overrides, integration_overrides

    items, integration = integration_overrides(overrides)
    experiment, params = experiment_overrides(items, "an FMU run", parameters=True)
    _, fmu = fmu_system(path, params, integration=integration)
    t0, t1, h = fmu_experiment(path, fmu.md, experiment)
    counts = f"{len(fmu.of('input'))} inputs, {len(fmu.of('output'))} outputs"
    how = f"model exchange, {fmu.solver} x {fmu.substeps} a step" if isinstance(fmu, ModelExchange) else "co-simulation"
    print(
        f"{path}: ok (FMI {fmu.md.fmiVersion} {how}, {counts}, {len(fmu.parameters)} parameters set, "
        f"{t1 - t0:g} s at h = {h:g} s)"
    )
    return EXIT_OK
