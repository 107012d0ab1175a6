"""Benchmark: the city-scale reference day, every slot certified -- cost as the fleet grows.

Each configuration is the reference city of :mod:`ridecharge.city`
(``city_scenario(n_evs=M, case=...)``: 10 x 10 grid, PV facilities within
one hop of every area, 0.39 PV stations and 24.8 requests per EV-day, the
paper's trip lengths and rules, sunny, seed 0), simulated 06:00-24:15 in a
fresh subprocess so that its peak resident memory
(``resource.getrusage(...).ru_maxrss``, the whole process) is its own.
Every solved slot carries the Nikaido–Isoda certificate (inside the
simulation) and the Fukushima merit (:func:`ridecharge.slot.slot_merit`,
timed apart): no sampling. Scenario generation and imports are outside the
timed path. Wall and CPU time are both reported (the machine is shared).

The growth fit is the least-squares slope of log(day CPU seconds, simulation
+ merit) against log(M) over the BAU sweep.

Usage::

    python benchmarks/bench_scale.py                 # all configurations, table only
    python benchmarks/bench_scale.py --write         # + RESULTS.md section and PNG
    python benchmarks/bench_scale.py --configs 10000:bau --json
    python benchmarks/bench_scale.py --configs 10000:bau 10000:case1 --baseline 38b2892 --write

``--write`` replaces (or appends) the "## City scale" section of
``benchmarks/RESULTS.md`` and saves ``benchmarks/scale_growth.png``.
"""

from __future__ import annotations

import argparse
import itertools
import json
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
from _common import write_section

HERE = Path(__file__).resolve().parent
PLOT = HERE / "scale_growth.png"
SECTION = "## City scale"
DEFAULT_CONFIGS = (
    (100, "bau"), (300, "bau"), (1_000, "bau"), (3_000, "bau"), (10_000, "bau"),
    (1_000, "case1"), (10_000, "case1"),
)  # fmt: skip
#: Seconds per simulated day at 10 000 EVs, every slot certified (issue 15).
TARGET_SECONDS = 60.0


def worker(n_evs: int, case: str) -> dict:
    """Run one configuration in this process and return its measurements."""
    import resource

    from ridecharge.city import city_scenario

    start = time.perf_counter()
    problem = city_scenario(n_evs=n_evs, case=case)
    setup = time.perf_counter() - start
    run = problem.run(merit=True)
    slot_s = run.slot_seconds
    merits = run.merits
    metrics = run.result.metrics
    it = run.iterations
    slots = run.result.slots
    return {
        "n_evs": n_evs,
        "case": case,
        "requests_per_day": problem.config.requests_per_day,
        "facilities": len(problem.scenario.stations.areas),
        "setup_s": setup,
        "sim_s": run.seconds,
        "sim_cpu_s": run.cpu_seconds,
        "merit_s": run.merit_seconds,
        "merit_cpu_s": run.merit_cpu_seconds,
        "day_s": run.seconds + run.merit_seconds,
        "day_cpu_s": run.cpu_seconds + run.merit_cpu_seconds,
        "slots": int(slot_s.size),
        "slot_mean_ms": 1e3 * float(slot_s.mean()) if slot_s.size else float("nan"),
        "merit_mean_ms": 1e3 * float(merits["seconds"].mean()) if len(merits) else float("nan"),
        "merit_max_ms": 1e3 * float(merits["seconds"].max()) if len(merits) else float("nan"),
        "merits": len(merits),
        "merit_zero": int(merits["merit_zero"].to_numpy(dtype=bool).sum()),
        "merit_bounded": int(merits["merit_bounded"].to_numpy(dtype=bool).sum()),
        "ni_certified": int(slots["certified"].sum()),
        "merit_abs_max": float(np.abs(merits["merit"]).max()) if len(merits) else float("nan"),
        "peak_rss_mib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
        "qos": metrics.qos,
        "pl_total": metrics.pl_total,
        "stranded": run.stranded(problem.network),
        "nit_mean": it.get("nit_mean", float("nan")),
        "nit_max": it.get("nit_max", 0),
        "n_evs_max": it.get("n_evs_max", 0),
        "n_charges_max": it.get("n_charges_max", 0),
        "n_rides_max": it.get("n_rides_max", 0),
    }


#: Thread-count variables of the BLAS/OpenMP libraries numpy and scipy may load.
BLAS_THREAD_VARIABLES = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")


def worker_env(blas_threads: int | None) -> dict[str, str]:
    """The worker's environment: BLAS threads capped (``None``: inherited unchanged).

    On this 2-core machine shared by several jobs, a multithreaded BLAS call
    (a ``ddot`` of 10^5 entries in a certificate) waits for busy cores and
    spins: milliseconds per call, counted as CPU time. One thread is the
    default of the benchmark; ``--blas-threads 0`` keeps the library default.
    """
    env = dict(os.environ)
    if blas_threads:
        env.update(dict.fromkeys(BLAS_THREAD_VARIABLES, str(blas_threads)))
    return env


def run_config(n_evs: int, case: str, args: argparse.Namespace) -> dict:
    """One configuration in a fresh subprocess (own peak memory)."""
    cmd = [sys.executable, str(Path(__file__).resolve()), "--worker", f"{n_evs}:{case}"]
    out = subprocess.run(cmd, capture_output=True, text=True, timeout=args.timeout, check=True,
                         env=worker_env(args.blas_threads))
    return json.loads(out.stdout.strip().splitlines()[-1])


#: (EVs, requests, feasible share) of slot shapes seen at 10k EVs before the reduction.
ASSIGNMENT_SHAPES = ((150, 2300, 0.04), (2000, 300, 0.1), (10000, 74, 0.11),
                     (5000, 640, 0.04), (6000, 2700, 0.0015))


def assignment_rows(repeats: int = 3) -> list[dict]:
    """Dense vs sparse lexicographic assignment on random slots of scale-like shapes."""
    from ridecharge.assignment import assignment_cost, choose_assignment_method, solve_assignment

    rng = np.random.default_rng(0)
    rows = []
    for m, n, density in ASSIGNMENT_SHAPES:
        feasible = rng.random((m, n)) < density
        cost = rng.integers(0, 3, size=(m, n)) - rng.uniform(0.0, 0.1, size=(m, n))
        row = {"m": m, "n": n, "density": density, "auto": choose_assignment_method(feasible)}
        values = {}
        for method in ("dense", "sparse"):
            times = []
            for _ in range(repeats):
                start = time.perf_counter()
                request_ev = solve_assignment(cost, feasible, method=method)
                times.append(time.perf_counter() - start)
            row[f"{method}_ms"] = 1e3 * float(np.median(times))
            values[method] = assignment_cost(cost, request_ev)
        row["same_value"] = (values["dense"][0] == values["sparse"][0]
                             and abs(values["dense"][1] - values["sparse"][1]) < 1e-6)
        rows.append(row)
    return rows


def fit_exponent(x: list[float], y: list[float]) -> float:
    """Least-squares slope of log y against log x (nan with fewer than 2 points)."""
    if len(x) < 2:
        return float("nan")
    return float(np.polyfit(np.log(x), np.log(y), 1)[0])


def growth(rows: list[dict]) -> dict[str, float]:
    """Fitted exponents of the BAU day against M: CPU and wall, total and parts."""
    bau = sorted((r for r in rows if r["case"] == "bau"), key=lambda r: r["n_evs"])
    m = [r["n_evs"] for r in bau]
    return {key: fit_exponent(m, [r[key] for r in bau])
            for key in ("day_cpu_s", "day_s", "sim_cpu_s", "merit_cpu_s")}


def local_slopes(rows: list[dict]) -> list[tuple[int, int, float]]:
    """Slopes of log(day CPU) against log(M) between consecutive BAU fleet sizes."""
    bau = sorted((r for r in rows if r["case"] == "bau"), key=lambda r: r["n_evs"])
    return [(a["n_evs"], b["n_evs"],
             fit_exponent([a["n_evs"], b["n_evs"]], [a["day_cpu_s"], b["day_cpu_s"]]))
            for a, b in itertools.pairwise(bau)]


def plot(rows: list[dict], path: Path = PLOT) -> Path:
    """Log-log plot of the certified day's cost against the fleet size (BAU sweep)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    bau = sorted((r for r in rows if r["case"] == "bau"), key=lambda r: r["n_evs"])
    slopes = growth(rows)
    fig, ax = plt.subplots(figsize=(6.5, 4.2), constrained_layout=True)
    m = [r["n_evs"] for r in bau]
    for key, style, label in (
        ("day_cpu_s", "o-", "day CPU, simulation + merit"),
        ("day_s", "o--", "day wall, simulation + merit"),
        ("sim_cpu_s", "s:", "simulation CPU (NI certificate inside)"),
        ("merit_cpu_s", "^:", "merit CPU (every slot)"),
    ):
        ax.plot(m, [r[key] for r in bau], style, label=f"{label} (slope {slopes[key]:.2f})")
    ax.axhline(TARGET_SECONDS, color="grey", lw=0.8, ls=":")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("EVs M (requests 24.8 M per day)")
    ax.set_ylabel("seconds per simulated day")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)
    ax.set_title("Reference city (10 x 10 grid), BAU, every slot certified", fontsize=9)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def targets(rows: list[dict]) -> list[str]:
    """One line per 10 000-EV configuration: the 60 s target met or missed."""
    lines = []
    for row in rows:
        if row["n_evs"] != 10_000:
            continue
        cpu_ok = row["day_cpu_s"] <= TARGET_SECONDS
        wall_ok = row["day_s"] <= TARGET_SECONDS
        verdict = ("met (CPU and wall)" if cpu_ok and wall_ok else
                   "met in CPU, MISSED in wall time (shared machine's load)" if cpu_ok else
                   "MISSED")
        lines.append(
            f"- 10 000 EVs, {row['case']}: {row['day_cpu_s']:.1f} s CPU / {row['day_s']:.1f} s "
            f"wall per day (target <= {TARGET_SECONDS:.0f} s) -- {verdict}; "
            f"{row['ni_certified']} of {row['slots']} slots NI-certified, merit on "
            f"{row['merits']}, zero on {row['merit_zero']} (RSP block by the dual bound on "
            f"{row.get('merit_bounded', 0)})")
    return lines


def render(info: dict, rows: list[dict], argv: list[str],
           assignment: list[dict] | None = None) -> str:
    lines = [
        SECTION,
        "",
        "Reference city (`ridecharge.city.city_scenario`: 10 x 10 grid, PV facilities within "
        "one hop of every area, 0.39 PV stations and 24.8 requests per EV-day, the paper's "
        "trip lengths, radii and rules, sunny, seed 0), 06:00-24:15, one fresh subprocess "
        "per configuration. **Every** solved slot carries the Nikaido–Isoda certificate "
        "(inside the simulation) and the Fukushima merit (timed apart): no sampling. "
        "Sim = the simulated window, NI certificate included; merit = the merits of all "
        "slots; day = sim + merit. Both CPU time (this process) and wall time are given: "
        "the machine is shared and loaded. Peak = `ru_maxrss` of the whole process; max "
        "m / p / q = the largest slot game's EVs, rides and charge requests. The merit's "
        "RSP block is first bounded from above by assignment duals "
        "(`ridecharge.slot.dual`: Bellman-Ford potentials, a Lagrangian bound, no QP); the "
        "exact projection QP (Clarabel) runs only where that bound exceeds the block's "
        "tolerance, so a slot is never certified on a bound that does not prove it.",
        "",
        f"Command: `python benchmarks/bench_scale.py {' '.join(argv)}`".rstrip() + "  ",
        f"Machine: Python {info['python']}, numpy {info['numpy']}, scipy {info['scipy']}, "
        f"{info['cpus']} CPUs, 1-min load average at start {info['load']:.2f} and at the "
        f"end {info.get('load_end', float('nan')):.2f}; BLAS threads per worker: "
        f"{info.get('blas_threads') or 'library default'}.",
        "",
        "| M | case | R / day | facilities | day CPU [s] | day wall [s] | sim CPU [s] | "
        "merit CPU [s] | merit mean / max [ms] | slots | NI certified | merit zero | "
        "peak [MiB] | max m / p / q | QoS | PL |",
        "|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in rows:
        lines.append(
            f"| {r['n_evs']} | {r['case']} | {r['requests_per_day']} | {r['facilities']} | "
            f"{r['day_cpu_s']:.1f} | {r['day_s']:.1f} | {r['sim_cpu_s']:.1f} | "
            f"{r['merit_cpu_s']:.1f} | {r['merit_mean_ms']:.1f} / {r['merit_max_ms']:.0f} | "
            f"{r['slots']} | {r['ni_certified']} | {r['merit_zero']} / {r['merits']} | "
            f"{r['peak_rss_mib']:.0f} | {r['n_evs_max']} / {r['n_rides_max']} / "
            f"{r['n_charges_max']} | {100 * r['qos']:.1f} % | {100 * r['pl_total']:.1f} % |"
        )
    slopes = growth(rows)
    lines += [
        "",
        "Growth with the fleet (BAU sweep, least-squares slope on log-log): day CPU "
        f"{slopes['day_cpu_s']:.2f}, day wall {slopes['day_s']:.2f}, simulation CPU "
        f"{slopes['sim_cpu_s']:.2f}, merit CPU {slopes['merit_cpu_s']:.2f}. Between "
        "consecutive fleet sizes (day CPU): "
        + ", ".join(f"{a}-{b}: {k:.2f}" for a, b, k in local_slopes(rows))
        + " -- flat while fixed per-minute work dominates, then steeper than linear: the "
        "EVs and requests of a slot both grow with M, so its pairs grow like M^2.",
        "",
        "Targets (issue 15):", "", *targets(rows), "",
        "The former scale default (stations in 10 % of the areas, the paper's hop decay, "
        "so trips of 3.6 hops on the grid) served 41-56 % of the rides on R = 25 M; "
        "`docs/city.md` explains why and what the reference city changes.", "",
        f"![growth]({PLOT.name})", "",
    ]
    if assignment:
        lines += [
            "Lexicographic assignment alone, random slots of the shapes seen at 10k EVs "
            "before the slot reduction (median of 3, integer hop costs with small incentives, "
            "so ties abound):",
            "",
            "| m | n | feasible | dense [ms] | sparse [ms] | auto picks | same value |",
            "|---:|---:|---:|---:|---:|---|---|",
        ]
        for a in assignment:
            lines.append(f"| {a['m']} | {a['n']} | {100 * a['density']:.2f} % | "
                         f"{a['dense_ms']:.1f} | {a['sparse_ms']:.1f} | {a['auto']} | "
                         f"{'yes' if a['same_value'] else 'NO'} |")
        lines.append("")
    return "\n".join(lines)


BASELINE_SECTION = "## Certified city day, before and after (issue 15)"


def run_baseline_worker(commit: str, n_evs: int, case: str, args: argparse.Namespace,
                        tree: Path) -> dict:
    """The worker of ``commit``'s ``bench_scale.py`` (extracted to ``tree``), same environment."""
    env = worker_env(args.blas_threads)
    env["PYTHONPATH"] = str(tree)
    cmd = [sys.executable, str(tree / "benchmarks" / "bench_scale.py"), "--worker",
           f"{n_evs}:{case}"]
    out = subprocess.run(cmd, capture_output=True, text=True, timeout=args.timeout, check=True,
                         env=env, cwd=tree)
    return json.loads(out.stdout.strip().splitlines()[-1])


def compare_baseline(commit: str, args: argparse.Namespace) -> list[tuple[dict, dict]]:
    """Each configuration with ``commit``'s code, then this tree's, back to back."""
    import io
    import tarfile
    import tempfile

    pairs = []
    with tempfile.TemporaryDirectory(prefix="bench_scale_") as tmp:
        tree = Path(tmp)
        archive = subprocess.run(["git", "archive", "--format=tar", commit], cwd=HERE.parent,
                                 capture_output=True, check=True).stdout
        with tarfile.open(fileobj=io.BytesIO(archive)) as tar:
            tar.extractall(tree, filter="data")
        for m, case in args.configs:
            old = run_baseline_worker(commit, m, case, args, tree)
            new = run_config(m, case, args)
            pairs.append((old, new))
            print(f"M={m:6d} {case:5s} day CPU {old['day_cpu_s']:7.1f} -> {new['day_cpu_s']:6.1f} s"
                  f" (x{old['day_cpu_s'] / new['day_cpu_s']:.1f}), wall {old['day_s']:7.1f} -> "
                  f"{new['day_s']:6.1f} s; merit zero {old['merit_zero']} -> {new['merit_zero']}"
                  f" of {new['merits']}, NI {old['ni_certified']} -> {new['ni_certified']}",
                  flush=True)
    return pairs


def render_baseline(commit: str, info: dict, pairs: list[tuple[dict, dict]],
                    argv: list[str]) -> str:
    lines = [
        BASELINE_SECTION, "",
        f"The same configurations with the code of commit `{commit}` and with this tree, "
        "each in a fresh subprocess, run back to back (baseline first) with the same BLAS "
        "thread cap; the rest as in \"City scale\" (every slot NI-certified inside the "
        "simulation and its merit computed, no sampling). The ratio is baseline / new day "
        "CPU.", "",
        f"Command: `python benchmarks/bench_scale.py {' '.join(argv)}`".rstrip() + "  ",
        f"Machine: Python {info['python']}, numpy {info['numpy']}, scipy {info['scipy']}, "
        f"{info['cpus']} CPUs, 1-min load average {info['load']:.2f} at start, "
        f"{info.get('load_end', float('nan')):.2f} at the end; BLAS threads per worker: "
        f"{info.get('blas_threads') or 'library default'}.", "",
        "| M | case | code | day CPU [s] | day wall [s] | sim CPU [s] | merit CPU [s] | "
        "merit mean / max [ms] | NI certified | merit zero | QoS | PL |",
        "|---:|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for old, new in pairs:
        for label, r in ((commit, old), ("new", new)):
            lines.append(
                f"| {r['n_evs']} | {r['case']} | {label} | {r['day_cpu_s']:.1f} | "
                f"{r['day_s']:.1f} | {r['sim_cpu_s']:.1f} | {r['merit_cpu_s']:.1f} | "
                f"{r['merit_mean_ms']:.1f} / {r['merit_max_ms']:.0f} | {r['ni_certified']} / "
                f"{r['slots']} | {r['merit_zero']} / {r['merits']} | {100 * r['qos']:.1f} % | "
                f"{100 * r['pl_total']:.1f} % |")
    lines += ["", "Day CPU ratio (baseline / new): " + ", ".join(
        f"{o['n_evs']} {o['case']} x{o['day_cpu_s'] / n['day_cpu_s']:.1f}" for o, n in pairs)
        + ".", ""]
    return "\n".join(lines)


def _config(text: str) -> tuple[int, str]:
    m, _, case = text.partition(":")
    return int(m), case or "bau"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--configs", nargs="+", type=_config, default=list(DEFAULT_CONFIGS),
                        metavar="M:CASE", help="configurations as EVs:case (case default bau)")
    parser.add_argument("--timeout", type=float, default=900.0, help="per configuration [s]")
    parser.add_argument("--blas-threads", type=int, default=1, metavar="N",
                        help="BLAS/OpenMP threads of each worker (default 1; 0: library default)")
    parser.add_argument("--no-assignment", action="store_true",
                        help="skip the dense/sparse assignment table")
    parser.add_argument("--json", action="store_true", help="print JSON instead of a table")
    parser.add_argument("--write", action="store_true",
                        help="update benchmarks/RESULTS.md and the PNG")
    parser.add_argument("--baseline", metavar="COMMIT",
                        help="also run each configuration with COMMIT's code (git archive), "
                             "back to back; --write then updates its own section")
    parser.add_argument("--worker", type=_config, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.worker is not None:
        print(json.dumps(worker(*args.worker)))
        return 0
    import scipy

    info = {"python": platform.python_version(), "numpy": np.__version__,
            "scipy": scipy.__version__, "cpus": os.cpu_count(), "load": os.getloadavg()[0],
            "blas_threads": args.blas_threads}
    if args.baseline:
        pairs = compare_baseline(args.baseline, args)
        info["load_end"] = os.getloadavg()[0]
        if args.write:
            write_section(BASELINE_SECTION, render_baseline(
                args.baseline, info, pairs, sys.argv[1:] if argv is None else argv))
        return 0
    rows = []
    for m, case in args.configs:
        row = run_config(m, case, args)
        rows.append(row)
        print(f"M={m:6d} {case:5s} day CPU {row['day_cpu_s']:7.1f} s wall {row['day_s']:7.1f} s"
              f" (sim {row['sim_cpu_s']:.1f} + merit {row['merit_cpu_s']:.1f} CPU)  NI "
              f"{row['ni_certified']}/{row['slots']} merit zero {row['merit_zero']}/"
              f"{row['merits']}  QoS {100 * row['qos']:5.1f} % PL {100 * row['pl_total']:5.1f} %",
              flush=True)
    info["load_end"] = os.getloadavg()[0]
    assignment = [] if args.no_assignment else assignment_rows()
    for a in assignment:
        print(f"assignment {a['m']}x{a['n']} @ {100 * a['density']:.2f} %: dense "
              f"{a['dense_ms']:.1f} ms, sparse {a['sparse_ms']:.1f} ms, auto {a['auto']}, "
              f"same value {a['same_value']}")
    if args.write:
        plot(rows)
        write_section(SECTION, render(info, rows, sys.argv[1:] if argv is None else argv, assignment))
    if args.json:
        print(json.dumps({**info, "configs": rows}, indent=2))
    else:
        for name, value in growth(rows).items():
            print(f"exponent {name}: {value:.2f}")
        print("\n".join(targets(rows)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
