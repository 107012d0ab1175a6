"""Benchmark: the competing-operators slot game's cost as K and the fleet grow (issue 15).

For ``K`` in ``--operators`` (default 1, 2, 4, 8) and ``m`` EVs per operator
in ``--evs`` (default 25, 50, 100, 200), ``--instances`` seeded random
slots (:func:`ridecharge.compete.random_compete_instance`: per operator
``m`` EVs and ``m / 10`` ride requests, 12 charge requests at 4 stations
shared by all, hop costs 0..2, ride pairs feasible with probability 0.3,
charge pairs 0.2, ``L_s ~ U(0, 2)``, free chargers ``U{0..q_s}``) are
solved by :func:`ridecharge.compete.solve_compete_slot` with

- ``solve``: both schemes (Gauss–Seidel and Jacobi), the exact gains, every
  operator's LP with HiGHS (prices) and the variational equilibrium's joint
  LP (``certificate="fast"``);
- ``verify``: the same plus :func:`gnep.verify` on the full game and on the
  operators' sub-game (``certificate="verify"``, what the day runs).

Times are medians over the instances [ms]; the exponents are least-squares
slopes of ``log time`` against ``log (K m)`` (all EVs) at fixed ``K``, and
against ``log K`` at fixed ``m``. The ratio column divides by the
paper-sized single-operator slot (``K = 1, m = 100``) measured in the same
process, so runs on a shared machine can be compared.

Usage::

    python benchmarks/bench_compete.py                 # print the table
    python benchmarks/bench_compete.py --write         # also RESULTS.md and the PNG
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

import numpy as np
from _common import command_block, machine, write_section

from ridecharge.compete import random_compete_instance, solve_compete_slot

SECTION = "## Competing operators: slot cost as K and the fleet grow"
PNG = Path(__file__).resolve().parent / "compete_growth.png"
READING = ("Reading: at small sizes the time is mostly fixed per-call cost (K + 1 HiGHS LPs per "
           "slot, two `gnep.verify` calls, Python set-up of the games) and noise of the shared "
           "machine, so the curves are not monotone there; at the large end `verify` grows about "
           "linearly in the number of EVs (exponents near 1) and `solve` sublinearly. A day "
           "solves about 1 000 slots.")


def _instance(seed: int, k: int, m: int) -> object:
    return random_compete_instance(
        seed, n_operators=k, n_evs=m, n_rides=max(1, m // 10), n_charges=12, n_stations=4,
        ride_density=0.3, charge_density=0.2)


def time_config(k: int, m: int, count: int) -> dict[str, float]:
    """Median times [ms] of ``solve`` and ``verify`` over ``count`` instances."""
    solve, verify, pairs, certified = [], [], [], 0
    for seed in range(count):
        inst = _instance(seed, k, m)
        pairs.append(sum(int(op.feasible.sum()) for op in inst.operators))  # type: ignore[attr-defined]
        t = time.perf_counter()
        solve_compete_slot(inst, certificate="fast")  # type: ignore[arg-type]
        solve.append(time.perf_counter() - t)
        t = time.perf_counter()
        res = solve_compete_slot(inst, certificate="verify")  # type: ignore[arg-type]
        verify.append(time.perf_counter() - t)
        certified += int(res.certified)
    return {"K": k, "m": m, "evs": k * m, "pairs": float(np.median(pairs)),
            "solve_ms": 1e3 * statistics.median(solve),
            "verify_ms": 1e3 * statistics.median(verify), "certified": certified / count}


def slope(x: list[float], y: list[float]) -> float:
    """Least-squares slope of ``log y`` on ``log x``."""
    return float(np.polyfit(np.log(x), np.log(y), 1)[0])


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--operators", type=int, nargs="+", default=[1, 2, 4, 8])
    parser.add_argument("--evs", type=int, nargs="+", default=[25, 50, 100, 200])
    parser.add_argument("--instances", type=int, default=5)
    parser.add_argument("--write", action="store_true")
    args = parser.parse_args(argv)
    load = os.getloadavg()[0]
    base = time_config(1, 100, args.instances)
    rows = [time_config(k, m, args.instances) for k in args.operators for m in args.evs]
    fits_m = {k: (slope([r["evs"] for r in rows if r["K"] == k],
                        [r["solve_ms"] for r in rows if r["K"] == k]),
                  slope([r["evs"] for r in rows if r["K"] == k],
                        [r["verify_ms"] for r in rows if r["K"] == k]))
              for k in args.operators}
    fits_k = {m: (slope([r["K"] for r in rows if r["m"] == m],
                        [r["solve_ms"] for r in rows if r["m"] == m]),
                  slope([r["K"] for r in rows if r["m"] == m],
                        [r["verify_ms"] for r in rows if r["m"] == m]))
              for m in args.evs}
    lines = ["| K | EVs per operator | all EVs | feasible pairs | solve [ms] | solve / base | "
             "verify [ms] | verify / base | certified |",
             "|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for r in rows:
        lines.append(
            f"| {r['K']} | {r['m']} | {r['evs']} | {r['pairs']:.0f} | {r['solve_ms']:.1f} | "
            f"{r['solve_ms'] / base['solve_ms']:.2f} | {r['verify_ms']:.1f} | "
            f"{r['verify_ms'] / base['verify_ms']:.2f} | {100 * r['certified']:.0f}% |")
    fit_lines = ["| fixed | exponent of solve | exponent of verify |", "|---|---:|---:|"]
    for k, (a, b) in fits_m.items():
        fit_lines.append(f"| K = {k}, against all EVs K m | {a:.2f} | {b:.2f} |")
    for m, (a, b) in fits_k.items():
        fit_lines.append(f"| m = {m}, against K | {a:.2f} | {b:.2f} |")
    print("\n".join(lines))
    print("\n".join(fit_lines))
    if args.write:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, axes = plt.subplots(1, 2, figsize=(10, 4), sharey=True)
        for ax, key, title in ((axes[0], "solve_ms", "solve (both schemes, LP prices, VE LP)"),
                               (axes[1], "verify_ms", "solve + gnep.verify on both games")):
            for k in args.operators:
                sub = [r for r in rows if r["K"] == k]
                ax.loglog([r["evs"] for r in sub], [r[key] for r in sub], "o-",
                          label=f"K = {k} (slope {fits_m[k][0 if key == 'solve_ms' else 1]:.2f})")
            ax.set_xlabel("EVs of all operators (K m)")
            ax.set_title(title, fontsize=10)
            ax.grid(True, which="both", alpha=0.3)
            ax.legend(fontsize=8)
        axes[0].set_ylabel("median time per slot [ms]")
        fig.tight_layout()
        tmp = PNG.with_name(f".{PNG.name}.tmp.png")
        fig.savefig(tmp, dpi=110)
        os.replace(tmp, PNG)
        command = "python benchmarks/bench_compete.py " + " ".join(
            ["--operators", *map(str, args.operators), "--evs", *map(str, args.evs),
             "--instances", str(args.instances), "--write"])
        text = "\n".join([
            *command_block(SECTION, command),
            f"Machine: {machine()}; load average at start {load:.2f}. Baseline (K = 1, "
            f"m = 100, same process): solve {base['solve_ms']:.1f} ms, verify "
            f"{base['verify_ms']:.1f} ms.",
            "",
            "Random slots of `random_compete_instance` (per operator m EVs, m/10 rides; 12 "
            "charge requests at 4 stations shared by all; free chargers U{0..q_s}). `solve`: "
            "`solve_compete_slot(certificate=\"fast\")` (Gauss–Seidel and Jacobi, exact "
            "gains, every operator's HiGHS LP for the prices, the VE's joint LP); `verify`: "
            "the same with `gnep.verify` on the full game and on the operators' sub-game. "
            "Medians over the instances; ratios against the baseline.",
            "",
            *lines, "", "Fitted exponents (least squares on log-log):", "", *fit_lines, "",
            READING, "",
            f"Plot: `benchmarks/{PNG.name}`.", ""])
        write_section(SECTION, text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
