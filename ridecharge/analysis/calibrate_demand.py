"""Check the calibration of the embedded synthetic demand against the paper's BAU run.

Usage::

    python -m ridecharge.analysis.calibrate_demand [--case bau] [--seeds 20] [--end 1455]
        [--demand-seed 0 | --demand-from-seed] [--initial-soc uniform] [--workers 2]

Runs :func:`ridecharge.simulate` on :func:`ridecharge.paper_scenario` for
``--seeds`` run seeds (0, 1, ...) with the embedded synthetic day
(:func:`ridecharge.demand.synthetic_day`) and prints the mean quality of
service (QoS) with a Student-t 95 % confidence interval, the mean power loss
(PL), the mean number of missed rides per run and their histogram by clock
hour (mean per run), with the share missed between 17:00 and 21:00.

The paper's targets for the business-as-usual case (Results): QoS 94.5 %,
most missed rides between 18:00 and 20:00, and 450 missed rides over the
42-hour run (``--end 2880``: 06:00 of day 0 to 24:00 of day 1). By default
the demand day is the preset's ``demand_seed`` (0), as the paper's Monte Carlo
seeds share one TLC day; ``--demand-from-seed`` draws a new demand day per
run seed, which estimates the mean over demand days.

Runs go to a process pool of ``--workers`` processes (default 2).
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass

import numpy as np

from ridecharge.analysis.stats import mean_ci
from ridecharge.scenario import CASES, INITIAL_SOC, WEATHERS, paper_scenario
from ridecharge.simulation import simulate

#: Published BAU numbers (paper, Results).
PAPER_BAU_QOS = 0.945
PAPER_BAU_MISSED_42H = 450


@dataclass(frozen=True)
class RunOutcome:
    """Headline numbers of one run.

    Attributes
    ----------
    seed : int
        Run seed.
    qos : float
        Served / requested rides, in [0, 1].
    pl_total : float
        Power loss on totals (nan without PV stations in use).
    requests, missed : int
        Ride requests and missed rides.
    missed_by_hour : ndarray of int
        Missed rides by absolute clock hour (index ``h`` = minutes
        ``60 h .. 60 h + 59``), length 48.
    """

    seed: int
    qos: float
    pl_total: float
    requests: int
    missed: int
    missed_by_hour: np.ndarray


def run_one(
    seed: int,
    case: str = "bau",
    weather: str = "sunny",
    willingness: float = 1.0,
    end_minute: int = 1455,
    demand_seed: int | None = 0,
    initial_soc: str = "uniform",
) -> RunOutcome:
    """Simulate one paper-preset run with the embedded synthetic demand.

    Parameters
    ----------
    seed : int
        Run seed (initial SOC, bids, gates, bounds).
    case, weather, willingness
        As :func:`ridecharge.paper_scenario`.
    end_minute : int
        Window end, absolute minute [min] (1455 = 24:15 of day 0, 2880 = the
        42-hour run).
    demand_seed : int or None
        Seed of the synthetic day; ``None`` derives it from ``seed``.
    initial_soc : {"uniform", "full"}
        Initial SOC mode.

    Returns
    -------
    RunOutcome
    """
    options = {"seed": seed, "end_minute": end_minute, "initial_soc": initial_soc}
    if demand_seed is None:
        options["demand_from_seed"] = True
    else:
        options["demand_seed"] = demand_seed
    result = simulate(paper_scenario(case, weather, willingness, **options))
    rides = result.rides
    missed = rides.loc[~rides["served"].to_numpy(dtype=bool), "minute"].to_numpy(dtype=np.int64)
    return RunOutcome(
        seed=seed,
        qos=float(result.metrics.qos),
        pl_total=float(result.metrics.pl_total),
        requests=int(result.metrics.ride_requests),
        missed=int(result.metrics.rides_missed),
        missed_by_hour=np.bincount(missed // 60, minlength=48)[:48],
    )


def _call(args: tuple) -> RunOutcome:
    return run_one(*args)


def sweep(
    seeds: Sequence[int],
    *,
    case: str = "bau",
    weather: str = "sunny",
    willingness: float = 1.0,
    end_minute: int = 1455,
    demand_seed: int | None = 0,
    initial_soc: str = "uniform",
    workers: int = 2,
) -> list[RunOutcome]:
    """Run :func:`run_one` for every seed in a pool of ``workers`` processes."""
    jobs = [(s, case, weather, willingness, end_minute, demand_seed, initial_soc) for s in seeds]
    if workers <= 1:
        return [_call(job) for job in jobs]
    with ProcessPoolExecutor(max_workers=workers) as pool:
        return list(pool.map(_call, jobs))


def report(outcomes: Sequence[RunOutcome], end_minute: int, case: str = "bau") -> str:
    """Text summary: QoS mean and CI, PL, missed rides and their hourly histogram.

    The paper's BAU numbers are quoted next to the results when ``case`` is ``"bau"``.
    """
    bau = case == "bau"
    qos = np.array([o.qos for o in outcomes])
    pl = np.array([o.pl_total for o in outcomes])
    missed = np.array([o.missed for o in outcomes], dtype=float)
    by_hour = np.mean([o.missed_by_hour for o in outcomes], axis=0)
    ci = mean_ci(qos, bounds=(0.0, 1.0), what="calibrated QoS")
    mean, half = ci.mean, ci.half_width
    total = by_hour.sum()
    evening = sum(by_hour[h] for h in range(48) if 17 <= h % 24 < 21)
    lines = [
        f"runs: {len(outcomes)} (seeds {outcomes[0].seed}..{outcomes[-1].seed}), "
        f"requests per run: {np.mean([o.requests for o in outcomes]):.0f}",
        f"QoS: {100 * mean:.2f} % +- {100 * half:.2f} (95 % CI), "
        f"sd {100 * qos.std(ddof=1) if qos.size > 1 else math.nan:.2f}, "
        f"min {100 * qos.min():.2f}, max {100 * qos.max():.2f}"
        + (f"   [paper BAU: {100 * PAPER_BAU_QOS:.1f} %]" if bau else ""),
        f"PL (totals): {100 * np.nanmean(pl):.1f} %" if np.isfinite(pl).any() else "PL: n/a",
        f"missed rides per run: {missed.mean():.1f}"
        + (f"   [paper BAU, 42 h: {PAPER_BAU_MISSED_42H}]" if bau and end_minute > 1800 else ""),
        f"share missed 17:00-21:00: {evening / total:.2f}" if total else "no missed rides",
        "missed rides by hour (mean per run):",
    ]
    last = min(48, -(-end_minute // 60))
    for h in range(6, last):
        bar = "#" * round(by_hour[h])
        lines.append(f"  {'d2 ' if h >= 24 else ''}{h % 24:02d}h {by_hour[h]:6.1f} {bar}")
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    """Command-line entry point (see the module docstring)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--case", choices=CASES, default="bau")
    parser.add_argument("--weather", choices=WEATHERS, default="sunny")
    parser.add_argument("--willingness", type=float, default=1.0)
    parser.add_argument("--seeds", type=int, default=20, help="number of run seeds (0..n-1)")
    parser.add_argument(
        "--end", type=int, default=1455, help="window end, absolute minute (2880: the 42-hour run)"
    )
    group = parser.add_mutually_exclusive_group()
    group.add_argument("--demand-seed", type=int, default=0)
    group.add_argument(
        "--demand-from-seed", action="store_true", help="a new synthetic demand day per run seed"
    )
    parser.add_argument("--initial-soc", choices=INITIAL_SOC, default="uniform")
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args(argv)
    if args.seeds < 1:
        parser.error(f"--seeds must be >= 1, got {args.seeds}.")
    outcomes = sweep(
        range(args.seeds),
        case=args.case,
        weather=args.weather,
        willingness=args.willingness,
        end_minute=args.end,
        demand_seed=None if args.demand_from_seed else args.demand_seed,
        initial_soc=args.initial_soc,
        workers=args.workers,
    )
    print(
        f"case {args.case}, weather {args.weather}, willingness {args.willingness}, "
        f"end {args.end}, initial SOC {args.initial_soc}, demand "
        + ("from run seed" if args.demand_from_seed else f"seed {args.demand_seed}")
    )
    print(report(outcomes, args.end, args.case))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
