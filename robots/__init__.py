"""Vehicle variants as URDF files, shipped as package data.

Each file describes one airframe (a root link and links fixed to it, with inertials and box /
cylinder visuals, optionally rotor frames). ``cosim.vehicle.dynamics`` attaches the six generalized
coordinates ``eta = [x, y, z, phi, theta, psi]`` to it.

``cf2x.urdf`` and its mesh ``cf2.dae`` are the Bitcraze Crazyflie 2.x as gym-pybullet-drones
publishes them (utiasDSL/gym-pybullet-drones, commit 90b178a, ``gym_pybullet_drones/assets/``,
unchanged; MIT licence in ``LICENSE-gym-pybullet-drones``).
"""

from __future__ import annotations

from pathlib import Path

ROBOTS_DIR = Path(__file__).resolve().parent


def available() -> list[str]:
    """Names (file stems) of the shipped vehicle URDFs, sorted."""
    return sorted(p.stem for p in ROBOTS_DIR.glob("*.urdf"))


def path(name: str) -> Path:
    """Path of a shipped URDF by stem (``"paper_uav"``) or file name (``"paper_uav.urdf"``)."""
    stem = name[:-5] if name.endswith(".urdf") else name
    p = ROBOTS_DIR / f"{stem}.urdf"
    if not p.is_file():
        raise FileNotFoundError(f"no shipped vehicle {name!r}; available: {', '.join(available())}")
    return p
