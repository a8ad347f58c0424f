"""The ``cosim`` command line."""

from __future__ import annotations

import argparse
import sys

from . import __version__


def _cmd_vehicles(args: argparse.Namespace) -> int:
    import robots

    from .dynamics import VehicleDynamics

    for name in robots.available():
        dyn = VehicleDynamics(robots.path(name))
        rotors = len(dyn.airframe.rotors)
        print(f"{name:12s} mass {dyn.mass:6.3f} kg  inertia diag {list(map(float, dyn.inertia_com.diagonal().round(5)))}"
              f"  rotors {rotors}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="cosim", description=__doc__)
    p.add_argument("--version", action="version", version=f"cosim {__version__}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND")
    v = sub.add_parser("vehicles", help="list the shipped vehicle URDFs with their mass and inertia")
    v.set_defaults(func=_cmd_vehicles)
    return p


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 0
    return int(args.func(args))


if __name__ == "__main__":
    sys.exit(main())
