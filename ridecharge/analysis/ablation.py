"""Ablation: which of the authors' implementation choices drives a published number.

The authors' code departs from the paper in the places listed in
:data:`ridecharge.scenario.AUTHORS_CODE` (SPEC; issues 7 and 12): a linear
PUC objective, two fixed Gauss--Seidel passes, a uniform fractional start, a
padded ``1e5`` RSP program, their sharing rule, charging one minute after
the fixed minutes at the station, their MILP's tie-breaking (modelled as a
seeded random order, ``tie_break="random"``), PL without the last charging
minute and a rounded surplus. This module runs the paper's preset, each
switch on its own and all switches together (:data:`VARIANTS`) on case 1
and case 2 (75 % willingness) of the embedded synthetic day over ``N``
seeds, and BAU with the switches that can change it
(:data:`CASE_VARIANTS`: the tie-breaking sensitivity of the paper's BAU
number), and tabulates per case and variant

- QoS and PL (paper definition) with Student-t confidence intervals
  (:func:`ridecharge.analysis.table.mean_ci`) and the paired difference to the paper's
  preset (common random numbers: replicate ``r`` of every variant sees the
  same seed, so the paired differences are much tighter than the levels);
- per-slot certificate statistics of the dispatched points: the share of
  slots certified as an equilibrium **of the paper's game** (squared PUC
  loss, lexicographic RSP; ``certified``), the share certified in the game
  **actually played** (``played_certified``: the variant's own objectives),
  the shares that cycled or hit the iteration cap (with ``fixed_passes``:
  whose last pass did not repeat the iterate), and the mean NI gap of the
  paper's game.

Runs go through :func:`ridecharge.analysis.sweep.run_sweep` (resumable results folder,
process pool) with :func:`ablation_run` as the run function.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import pandas as pd

from ridecharge.analysis.commands import (
    UsageError,
    add_sweep_options,
    check_sweep_options,
    command_line,
    failed_run_ids,
    parse_overrides,
    prepare_output,
    run_command,
    run_main,
    sweep_options,
    write_csv_atomic,
    write_text_atomic,
)
from ridecharge.analysis.stats import format_interval, mean_ci
from ridecharge.analysis.sweep import RunSpec, check_n_seeds, load_results, make_grid, run_sweep
from ridecharge.scenario import AUTHORS_CODE

__all__ = [
    "ABLATION_CASES",
    "CASE_VARIANTS",
    "SLOT_STAT_COLUMNS",
    "VARIANTS",
    "SlotStats",
    "ablation_command",
    "ablation_grid",
    "ablation_run",
    "add_ablation_arguments",
    "build_ablation",
    "main_ablation",
    "to_markdown",
]

#: Variants: name -> scenario overrides. "paper" is the paper's preset; one
#: entry per switch of :data:`~ridecharge.scenario.AUTHORS_CODE`; "authors_code"
#: turns all of them on.
VARIANTS: dict[str, dict[str, Any]] = {
    "paper": {},
    **{f"{key}={value}": {key: value} for key, value in AUTHORS_CODE.items()},
    "authors_code": dict(AUTHORS_CODE),
}
#: (case, willingness) pairs of the ablation: BAU (tie-breaking sensitivity),
#: case 1 and case 2 at 75 %.
ABLATION_CASES: tuple[tuple[str, float], ...] = (("bau", 1.0), ("case1", 1.0), ("case2", 0.75))
#: Variants run per case where not all of :data:`VARIANTS` apply: BAU has no
#: PUC, no charge requests and no sharing, so only the RSP's switches (its
#: program and its tie-breaking) and all switches together can change it.
CASE_VARIANTS: dict[str, tuple[str, ...]] = {
    "bau": ("paper", "rsp_variant=padded-1e5", "tie_break=random", "authors_code"),
}
#: Per-run slot statistics added by :func:`ablation_run`.
SLOT_STAT_COLUMNS: tuple[str, ...] = (
    "stat_slots", "stat_certified", "stat_played_certified", "stat_converged", "stat_cycle",
    "stat_maxiter", "stat_ni_gap_mean", "stat_ni_gap_max", "stat_played_gap_mean",
    "stat_nit_mean",
)  # fmt: skip


class SlotStats:
    """``on_slot`` collector of :func:`ridecharge.simulation.simulate`: per-slot certificates.

    Call it as ``on_slot(minute, instance, result)``; :meth:`to_dict` gives
    counts (slots, certified in the paper's game, certified in the played
    game, converged / cycle / maxiter status) and the mean and maximum NI gap
    of the paper's game, the mean played gap and the mean sweep count.
    """

    def __init__(self) -> None:
        self.status: list[str] = []
        self.certified: list[bool] = []
        self.played_certified: list[bool] = []
        self.gap: list[float] = []
        self.played_gap: list[float] = []
        self.nit: list[int] = []

    def __call__(self, minute: int, instance: Any, result: Any) -> None:
        self.status.append(result.status)
        self.certified.append(bool(result.certified))
        self.played_certified.append(bool(result.played_certified))
        self.gap.append(float(result.ni_gap))
        self.played_gap.append(float(result.played_ni_gap))
        self.nit.append(int(result.nit))

    def to_dict(self) -> dict[str, float]:
        """Counts and means (keys :data:`SLOT_STAT_COLUMNS`; nan means without slots)."""
        status = np.asarray(self.status, dtype=object)

        def mean(values: list[float]) -> float:
            x = np.asarray(values, dtype=float)
            x = x[np.isfinite(x)]
            return float(x.mean()) if x.size else math.nan

        gaps = np.asarray(self.gap, dtype=float)
        finite = gaps[np.isfinite(gaps)]
        return {
            "stat_slots": len(self.status),
            "stat_certified": int(sum(self.certified)),
            "stat_played_certified": int(sum(self.played_certified)),
            "stat_converged": int(np.count_nonzero(status == "converged")),
            "stat_cycle": int(np.count_nonzero(status == "cycle")),
            "stat_maxiter": int(np.count_nonzero(status == "maxiter")),
            "stat_ni_gap_mean": mean(self.gap),
            "stat_ni_gap_max": float(finite.max()) if finite.size else math.nan,
            "stat_played_gap_mean": mean(self.played_gap),
            "stat_nit_mean": mean([float(n) for n in self.nit]),
        }


def ablation_run(spec: RunSpec) -> dict[str, Any]:
    """Run function of the ablation sweep: the simulation's summary plus :class:`SlotStats`.

    Parameters
    ----------
    spec : RunSpec
        The run (embedded demand only).

    Returns
    -------
    dict
        The flattened :meth:`~ridecharge.simulation.SimulationResult.summary`
        (as :func:`ridecharge.analysis.sweep.simulate_run`) and the
        :data:`SLOT_STAT_COLUMNS`.
    """
    from ridecharge.analysis.sweep import flat_summary
    from ridecharge.simulation import simulate

    stats = SlotStats()
    result = simulate(spec.scenario(), on_slot=stats)
    return {**flat_summary(result.summary()), **stats.to_dict()}


def ablation_grid(
    n_seeds: int = 20,
    *,
    base_seed: int = 0,
    fleet_size: int = 100,
    fixed: Mapping[str, Any] | None = None,
    variants: Mapping[str, Mapping[str, Any]] | None = None,
    cases: Sequence[tuple[str, float]] = ABLATION_CASES,
    weather: str = "sunny",
) -> list[RunSpec]:
    """The ablation's runs: cases x variants x ``n_seeds`` replicates.

    A case listed in :data:`CASE_VARIANTS` runs only the variants named there.

    Parameters
    ----------
    n_seeds : int
        Replicates per cell (common random numbers across cells).
    base_seed : int
        Entropy of the per-run seeds.
    fleet_size : int
        Number of EVs.
    fixed : mapping, optional
        Overrides for every run (a variant's own overrides win).
    variants : mapping, optional
        Name -> overrides; default :data:`VARIANTS`.
    cases : sequence of (case, willingness)
        Default :data:`ABLATION_CASES`.
    weather : str
        PV preset (default sunny).

    Returns
    -------
    list of RunSpec

    Raises
    ------
    ValueError
        If ``n_seeds < 1``.
    """
    check_n_seeds(n_seeds)
    variants = VARIANTS if variants is None else variants
    specs: list[RunSpec] = []
    for case, willingness in cases:
        names = CASE_VARIANTS.get(case, tuple(variants))
        for name, overrides in variants.items():
            if name not in names:
                continue
            specs += make_grid(case, weather, willingness, fleet_size, seeds=n_seeds,
                               base_seed=base_seed, fixed={**(fixed or {}), **overrides})
    return specs


def _variant_of(overrides_json: str, variants: Mapping[str, Mapping[str, Any]],
                fixed: Mapping[str, Any]) -> str | None:
    got = json.loads(overrides_json)
    for name, overrides in variants.items():
        if got == json.loads(json.dumps({**fixed, **overrides})):
            return name
    return None


def build_ablation(
    results: pd.DataFrame,
    *,
    confidence: float = 0.95,
    variants: Mapping[str, Mapping[str, Any]] | None = None,
    fixed: Mapping[str, Any] | None = None,
) -> pd.DataFrame:
    """One row per (case, variant): QoS/PL with CIs, paired differences, slot statistics.

    Parameters
    ----------
    results : DataFrame
        Rows of :func:`ablation_run` (e.g. :func:`ridecharge.analysis.sweep.load_results`).
    confidence : float
        Level of the Student-t intervals.
    variants, fixed : mapping, optional
        As given to :func:`ablation_grid` (to recognise each row's variant).

    Returns
    -------
    DataFrame
        Columns ``case, willingness, variant, n, qos, qos_ci, pl, pl_ci,
        dqos, dqos_ci, dpl, dpl_ci`` (fractions; ``d*`` = variant minus paper
        on the same replicate), ``certified, played_certified, cycle,
        maxiter`` (shares of slots, pooled over seeds), ``ni_gap_mean``,
        ``nit_mean`` and ``slots`` (mean per run).
    """
    variants = VARIANTS if variants is None else variants
    fixed = dict(fixed or {})
    frame = results.copy()
    frame["variant"] = [_variant_of(o, variants, fixed) for o in frame["overrides"]]
    frame = frame[frame["variant"].notna()]
    rows = []
    order = list(variants)
    for (case, _), cell_all in frame.groupby(["case", "willingness"], sort=True):
        willingness = float(cell_all["willingness"].iloc[0])  # the group's key, as a float
        base = cell_all[cell_all["variant"] == "paper"].set_index("replicate")
        for name in order:
            cell = cell_all[cell_all["variant"] == name].set_index("replicate")
            if cell.empty:
                continue
            qos, pl = mean_ci(cell["qos"], confidence), mean_ci(cell["pl_total"], confidence)
            common = cell.index.intersection(base.index)
            dq = mean_ci(cell.loc[common, "qos"] - base.loc[common, "qos"], confidence)
            dp = mean_ci(cell.loc[common, "pl_total"] - base.loc[common, "pl_total"],
                         confidence)
            slots = float(cell["stat_slots"].sum())

            def share(column: str, cell: pd.DataFrame = cell, slots: float = slots) -> float:
                return float(cell[column].sum()) / slots if slots else math.nan

            rows.append({
                "case": case, "willingness": willingness, "variant": name,
                "n": len(cell),
                "qos": qos.mean, "qos_ci": qos.half_width, "pl": pl.mean, "pl_ci": pl.half_width,
                "dqos": dq.mean, "dqos_ci": dq.half_width, "dpl": dp.mean, "dpl_ci": dp.half_width,
                "certified": share("stat_certified"),
                "played_certified": share("stat_played_certified"),
                "cycle": share("stat_cycle"), "maxiter": share("stat_maxiter"),
                "ni_gap_mean": float(np.nanmean(cell["stat_ni_gap_mean"])),
                "nit_mean": float(np.nanmean(cell["stat_nit_mean"])),
                "slots": slots / len(cell),
            })  # fmt: skip
    return pd.DataFrame(rows)


def _pct(mean: float, half: float, digits: int = 1) -> str:
    """A share printed in % (``± half-width`` when there is one)."""
    return format_interval(mean, half, digits, scale=100.0, missing="n/a")


def to_markdown(table: pd.DataFrame, *, notes: Sequence[str] = ()) -> str:
    """The ablation table as Markdown (percentages; ``±`` = CI half-width).

    Parameters
    ----------
    table : DataFrame
        Output of :func:`build_ablation`.
    notes : sequence of str
        Lines appended below the table.
    """
    head = ("| case | variant | n | QoS % | PL % | ΔQoS pp | ΔPL pp | certified (paper game) % "
            "| certified (played game) % | cycle % | maxiter % | mean NI gap | mean sweeps |")
    lines = [head, "|" + "---|" * 13]
    for row in table.to_dict("records"):
        case = row["case"] if row["case"] != "case2" else \
            f"case2 ({100 * row['willingness']:.0f} %)"
        lines.append(
            f"| {case} | {row['variant']} | {row['n']} | {_pct(row['qos'], row['qos_ci'])} "
            f"| {_pct(row['pl'], row['pl_ci'])} | {_pct(row['dqos'], row['dqos_ci'], 2)} "
            f"| {_pct(row['dpl'], row['dpl_ci'], 2)} | {_pct(row['certified'], math.nan)} "
            f"| {_pct(row['played_certified'], math.nan)} | {_pct(row['cycle'], math.nan)} "
            f"| {_pct(row['maxiter'], math.nan)} | {row['ni_gap_mean']:.3g} "
            f"| {row['nit_mean']:.2f} |")
    text = "\n".join(lines) + "\n"
    if notes:
        text += "\n" + "\n".join(f"- {n}" for n in notes) + "\n"
    return text


# ---------------------------------------------------------------------- command
def add_ablation_arguments(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """Add the options of ``ridecharge ablation`` to ``parser`` and return it.

    Then ``parser.set_defaults(handler=ablation_command)``.
    """
    return add_sweep_options(
        parser, seeds_default=20, seeds_help="seeds per case and variant (default: 20)",
        out_default="runs/ablation",
        out_help="folder for ablation.md and ablation.csv (default: runs/ablation)",
        demand=False, scheduler=False, faults=True)


def ablation_command(args: argparse.Namespace) -> int:
    """Run (or resume) the ablation sweep and write ``ablation.md`` and ``ablation.csv``.

    Returns
    -------
    int
        0 if every run finished, 1 if some failed (the table is written from
        the others), 2 on bad input (a one-line message naming the option).
    """
    return run_command("ablation", _ablation_command, args)


def _ablation_command(args: argparse.Namespace) -> int:
    check_sweep_options(args, fleet_rule=(1, "give at least 1 EV"))
    fixed = parse_overrides(args.overrides)
    try:
        specs = ablation_grid(args.seeds, base_seed=args.base_seed, fleet_size=args.fleet,
                              fixed=fixed)
        for spec in specs[:: args.seeds]:
            spec.scenario()  # validate every override before starting the pool
    except ValueError as error:
        raise UsageError("--set", str(error)) from error
    out, results_dir = prepare_output(args.out, args.results)
    report = run_sweep(specs, results_dir, workers=args.workers, progress=not args.quiet,
                       run_fn=ablation_run, **sweep_options(args))
    frame = load_results(results_dir, run_ids=[s.run_id for s in specs])
    table = build_ablation(frame, confidence=args.confidence, fixed=fixed)
    command = command_line("ablation", [f"--seeds {args.seeds}", f"--base-seed {args.base_seed}",
                                        f"--fleet {args.fleet}"], args.overrides)
    failed = failed_run_ids(results_dir, specs)
    notes = [
        f"Command: `{command}`; embedded synthetic day, sunny, "
        f"{int(100 * args.confidence)} % Student-t intervals over seeds.",
        "Δ = variant minus paper on the same seed (common random numbers), in points.",
        "certified (paper game): NI gap of the dispatched point <= 1e-8 x scale in the paper's "
        "game (squared PUC loss, lexicographic RSP); (played game): the variant's objectives.",
    ]
    if failed:
        notes.append(f"{len(failed)} runs failed and are left out ({results_dir / 'failed'}).")
    md = write_text_atomic(out / "ablation.md", to_markdown(table, notes=notes))
    csv = write_csv_atomic(out / "ablation.csv", table)
    print(f"ran {report.completed} runs, skipped {report.skipped} finished, {len(failed)} "
          f"failed in {report.elapsed_s:.1f} s; wrote {md} and {csv}", file=sys.stderr)
    return 1 if failed else 0


def main_ablation(argv: Sequence[str] | None = None) -> int:
    """Stand-alone entry point: ``python -m ridecharge.analysis.ablation [options]``."""
    return run_main(argv, add_arguments=add_ablation_arguments, command=ablation_command,
                    prog="ridecharge ablation",
                    description="Switch the authors' implementation choices on one at a time.")


if __name__ == "__main__":
    sys.exit(main_ablation())
