"""Benchmark: the full Table 2 sweep (17 configurations x N seeds) on the process pool.

Target (issue 5): 17 x 100 runs in <= 10 min on a 2-core machine. Runs the
sweep into a fresh results folder (so nothing is resumed), builds the table,
and prints the wall time, the throughput and, when ``--seeds`` is below 100,
a clearly labelled linear extrapolation to 100 seeds.

Usage::

    python benchmarks/bench_table.py                 # 17 x 100 runs
    python benchmarks/bench_table.py --seeds 10      # smaller, extrapolated
    python benchmarks/bench_table.py --seeds 10 --out runs/bench_table  # keep table.md/csv
"""

from __future__ import annotations

import argparse
import os
import platform
import shutil
import sys
import tempfile
import time
from pathlib import Path

from ridecharge.analysis.sweep import load_results, run_sweep
from ridecharge.analysis.table import build_table, table_grid, to_csv, to_markdown

TARGET_S = 600.0
FULL_SEEDS = 100


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark; return 0 if every run finished."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=FULL_SEEDS, help="seeds per configuration")
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    parser.add_argument("--scheduler", default=None, help="Dask scheduler address or 'local'")
    parser.add_argument("--out", default=None,
                        help="keep the results folder and write table.md/table.csv here")
    args = parser.parse_args(argv)

    specs = table_grid(args.seeds)
    if args.out:
        out = Path(args.out)
        results = out / "results"
        if results.exists():
            shutil.rmtree(results)  # a benchmark must not resume
        out.mkdir(parents=True, exist_ok=True)
    else:
        out = Path(tempfile.mkdtemp(prefix="bench_table_"))
        results = out / "results"
    load_start = os.getloadavg()[0]
    try:
        start = time.perf_counter()
        report = run_sweep(specs, results, workers=args.workers, scheduler=args.scheduler,
                           progress=sys.stderr.isatty())
        wall = time.perf_counter() - start
        frame = load_results(results)
        table = build_table(frame)
        if args.out:
            (out / "table.md").write_text(to_markdown(table, notes=[
                f"Command: `python benchmarks/bench_table.py --seeds {args.seeds}"
                f" --out {args.out}`."]), encoding="utf-8")
            to_csv(table, out / "table.csv")
    finally:
        if not args.out:
            shutil.rmtree(out, ignore_errors=True)

    n = len(specs)
    per_run = frame["elapsed_s"].astype(float)
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, "
          f"Python {platform.python_version()}; backend {report.backend}, "
          f"workers {args.workers}; 1-min load average {load_start:.2f} at start, "
          f"{os.getloadavg()[0]:.2f} at end (other jobs inflate wall times)")
    print(f"Table 2 sweep: {n} runs (17 configurations x {args.seeds} seeds), "
          f"{report.completed} completed, {report.failed} failed")
    print(f"wall time: {wall:.1f} s  ({n / wall:.2f} runs/s; per-run simulate time "
          f"mean {per_run.mean():.2f} s, max {per_run.max():.2f} s)")
    by_case = frame.groupby("case")["elapsed_s"].mean()
    print("mean per-run time by case [s]: "
          + ", ".join(f"{k} {v:.2f}" for k, v in by_case.items()))
    if args.seeds != FULL_SEEDS:
        estimate = wall / n * 17 * FULL_SEEDS
        print(f"EXTRAPOLATED (linear in runs, not measured) to 17 x {FULL_SEEDS}: "
              f"{estimate:.0f} s = {estimate / 60:.1f} min (target {TARGET_S / 60:.0f} min)")
    else:
        print(f"target {TARGET_S / 60:.0f} min: {'met' if wall <= TARGET_S else 'NOT met'}")
    return 0 if report.ok else 1


if __name__ == "__main__":
    sys.exit(main())
