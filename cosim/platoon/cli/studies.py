"""``cosim sweep`` and ``cosim bench``: many runs, and what one costs."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ... import __version__
from ..errors import ScenarioError
from .codes import EXIT_OK


def cmd_sweep(args: argparse.Namespace) -> int:
    import time

    from ..studies.sweep import BATCH, load_sweep, plot_sweep, run_sweep, spread

    if args.workers is not None and not 0 <= args.workers <= 256:
        raise ScenarioError(f"--workers {args.workers}: allowed 0 (serial, no Dask) to 256")
    if args.batch is not None and not 1 <= args.batch <= 1000:
        raise ScenarioError(f"--batch {args.batch}: allowed 1 (each run alone) to 1000")
    sweep = load_sweep(args.sweep)
    out = Path(args.output or Path("runs") / f"sweep-{sweep.spec.sweep.name}")
    if args.limit is not None:
        if args.limit < 1:
            raise ScenarioError(f"--limit {args.limit}: give at least 1 run")
        sweep.runs = spread(sweep.runs, args.limit)
    if args.dry_run:
        for r in sweep.runs:
            values = ", ".join(f"{k} = {v}" for k, v in r.values.items())
            print(f"{r.run_id}  {values}" + (f"  (bad input: {r.error})" if r.error else ""))
        print(f"{sweep.spec.sweep.name}: {len(sweep.runs)} runs (dry run: nothing ran)")
        return EXIT_OK
    bad = sum(r.error is not None for r in sweep.runs)
    print(f"{sweep.spec.sweep.name}: {len(sweep.runs)} runs ({bad} refused as bad input), results in {out}")
    t0 = time.perf_counter()
    rows = run_sweep(
        sweep,
        out,
        scheduler=args.scheduler,
        workers=2 if args.workers is None else args.workers,
        logs=args.logs,
        progress=not args.quiet and sys.stderr.isatty(),
        batch=BATCH if args.batch is None else args.batch,
    )
    wall = time.perf_counter() - t0
    plots = plot_sweep(rows, sweep.varied, out)
    counts = {s: sum(r.get("status") == s for r in rows) for s in ("ok", "failed", "bad-input")}
    print(
        f"{counts['ok']} ok, {counts['failed']} failed, {counts['bad-input']} bad input; the claim holds in "
        f"{sum(bool(r.get('claim')) for r in rows)} of {len(rows)}; {wall:.1f} s"
    )
    print(f"table: {out / 'results.csv'}; figures: {', '.join(str(p) for p in plots)}")
    return EXIT_OK


def cmd_bench(args: argparse.Namespace) -> int:
    from ..studies.bench import main as bench

    print(f"cosim bench{' --quick' if args.quick else ''} ({__version__})")
    return bench(args.quick, args.json)
