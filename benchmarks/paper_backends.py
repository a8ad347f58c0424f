"""Wall time of the paper scenario, native and FMU backends side by side in one process.

    python benchmarks/paper_backends.py [--t-stop 30] [--repeat 1]

Start-up (building the system, loading URDFs and FMUs) is included in each wall time; the FMUs
are built beforehand (``cosim build-fmus``), not timed. Runs alternate native/fmu so machine noise
hits both alike; the ratio is per pair.
"""

from __future__ import annotations

import argparse
import time

from cosim.platoon.fmu_backend import ensure_fmus
from cosim.platoon.run import run_scenario
from cosim.platoon.scenario import load_scenario


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--t-stop", type=float, default=30.0)
    ap.add_argument("--repeat", type=int, default=1)
    args = ap.parse_args()
    ensure_fmus((5,))
    sc = load_scenario(overrides=[f"run.t_stop={args.t_stop}"])
    print(f"paper scenario, {args.t_stop:g} s simulated at h = {sc.run.h:g} s, no MCAP log")
    for r in range(args.repeat):
        walls = {}
        for backend in ("native", "fmu"):
            t0 = time.perf_counter()
            out = run_scenario(sc, backend=backend, log_path=None)
            walls[backend] = time.perf_counter() - t0
            assert out.result.status == "ok", out.result.failure
            print(f"  run {r + 1} {backend:6s}: wall {walls[backend]:7.2f} s, real-time factor "
                  f"{args.t_stop / walls[backend]:5.2f}, |delta|(end) {out.metrics['platoon']['delta_norm_end']:.6e}")
        print(f"  run {r + 1} fmu / native wall-time ratio: {walls['fmu'] / walls['native']:.2f}")


if __name__ == "__main__":
    main()
