"""Table 2 of the paper: QoS and PL with 95 % Student-t confidence intervals over seeds.

The paper's Table 2 (``tab:metrics``) reports, as means over 100 Monte Carlo
seeds, the quality of service (QoS) and the power loss (PL) of case 1 and of
case 2 at 100/75/50/25 % willingness to ride-share, for three weathers, plus
the QoS of business as usual (BAU) and of a fossil-fuel fleet (in the text).
This module

- lists the 17 configurations (:data:`TABLE2_CONFIGS`) and turns them into
  a sweep (:func:`table_grid`, run with :func:`ridecharge.analysis.sweep.run_sweep`);
- summarizes the runs as mean +- Student-t half-width per configuration
  (:func:`ridecharge.analysis.stats.mean_ci`, re-exported here, and :func:`build_table`;
  the intervals' ends are clipped to [0, 100] %, and fewer than
  :data:`ridecharge.analysis.stats.MIN_SEEDS` seeds warn), next to the published values
  (:data:`PUBLISHED`), in Markdown and CSV (:func:`to_markdown`,
  :func:`to_csv`) and as a figure (:func:`plot_table`);
- provides the ``ridecharge table`` command (:func:`add_table_arguments`,
  :func:`table_command`, :func:`main_table`).

The published numbers were computed on the NYC TLC yellow-taxi trips of
2022-03-01; ours default to the embedded synthetic day, so they are a
reproduction of the method, not of the data -- every output says which is
which. BAU and fossil runs use the sunny PV profile (PV does not change their
QoS). All percentages are in [%].
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from ridecharge.analysis.commands import (
    UsageError,
    add_sweep_options,
    check_sweep_options,
    command_line,
    failed_run_ids,
    grid_error,
    parse_overrides,
    prepare_output,
    resolve_demand,
    run_command,
    run_main,
    save_png,
    sweep_options,
    write_csv_atomic,
    write_text_atomic,
)
from ridecharge.analysis.stats import (
    MeanCI,
    few_seeds_as_messages,
    format_interval,
    mean_ci,
    warn_few_seeds,
)
from ridecharge.analysis.sweep import RunSpec, check_n_seeds, load_results, make_grid, run_sweep

__all__ = [
    "PERCENT_RANGE",
    "PUBLISHED",
    "PUBLISHED_LABEL",
    "PUBLISHED_SOURCE",
    "TABLE2_CONFIGS",
    "MeanCI",
    "TableConfig",
    "add_table_arguments",
    "build_table",
    "main_table",
    "mean_ci",
    "plot_table",
    "table_command",
    "table_grid",
    "to_csv",
    "to_markdown",
]

#: Physical range of QoS and PL [%]: the ends of their intervals are clipped to it.
PERCENT_RANGE = (0.0, 100.0)
#: Label used everywhere the paper's numbers are shown.
PUBLISHED_LABEL = "published (real TLC data)"
#: Where :data:`PUBLISHED` comes from.
PUBLISHED_SOURCE = (
    "Perotti, Ospina, Bianchin, Simonetto, Dall'Anese, 'Renewable-Based Charging in Green "
    "Ride-Sharing', Table 2 (tab:metrics) and Results text (BAU 94.5 %, fossil fleet 99.8 %); "
    "means of 100 seeds on NYC TLC yellow-taxi trips of Tuesday 2022-03-01, 06:00-24:00, "
    "sub-sampled 1/8"
)


@dataclass(frozen=True)
class TableConfig:
    """One configuration (a row) of Table 2.

    Parameters
    ----------
    case : {"bau", "fossil", "case1", "case2"}
        Simulation case.
    weather : {"sunny", "cloudy_am", "cloudy_pm"}
        PV preset.
    willingness : float
        Share of riders willing to ride-share (0 outside case 2).
    """

    case: str
    weather: str
    willingness: float = 0.0

    @property
    def label(self) -> str:
        """Human-readable name, e.g. ``"case 2, sunny, 75 %"``."""
        names = {"bau": "BAU", "fossil": "fossil fleet", "case1": "case 1", "case2": "case 2"}
        weather = {"sunny": "sunny", "cloudy_am": "cloudy morning",
                   "cloudy_pm": "cloudy afternoon"}[self.weather]  # fmt: skip
        if self.case in ("bau", "fossil"):
            return names[self.case]
        if self.case == "case2":
            return f"{names[self.case]}, {weather}, {100 * self.willingness:g} %"
        return f"{names[self.case]}, {weather}"

    @property
    def key(self) -> tuple[str, str, float]:
        """(case, weather, willingness rounded to 1e-9) for matching result rows."""
        return self.case, self.weather, round(float(self.willingness), 9)


_WEATHER_ORDER = ("sunny", "cloudy_am", "cloudy_pm")

#: The 17 configurations of Table 2 in the paper's order: BAU, fossil, case 1
#: per weather, then case 2 per weather at 100, 75, 50, 25 % willingness.
TABLE2_CONFIGS: tuple[TableConfig, ...] = (
    TableConfig("bau", "sunny"),
    TableConfig("fossil", "sunny"),
    *(TableConfig("case1", w) for w in _WEATHER_ORDER),
    *(TableConfig("case2", w, share) for w in _WEATHER_ORDER for share in (1.0, 0.75, 0.5, 0.25)),
)

#: Published (QoS, PL) [%] per configuration key (PL None: not published).
#: Transcribed from the paper's Table 2 (``tab:metrics``); BAU from its
#: caption, the fossil fleet from the Results text (Fig. ``fig:fossil_fuel``).
PUBLISHED: dict[tuple[str, str, float], tuple[float, float | None]] = {
    ("bau", "sunny", 0.0): (94.5, None),
    ("fossil", "sunny", 0.0): (99.8, None),
    ("case1", "sunny", 0.0): (94.8, 36.7),
    ("case1", "cloudy_am", 0.0): (93.6, 19.8),
    ("case1", "cloudy_pm", 0.0): (93.9, 24.3),
    ("case2", "sunny", 1.0): (99.9, 45.0),
    ("case2", "sunny", 0.75): (98.9, 41.7),
    ("case2", "sunny", 0.5): (97.6, 39.6),
    ("case2", "sunny", 0.25): (95.7, 37.3),
    ("case2", "cloudy_am", 1.0): (100.0, 24.6),
    ("case2", "cloudy_am", 0.75): (99.6, 21.6),
    ("case2", "cloudy_am", 0.5): (97.3, 20.7),
    ("case2", "cloudy_am", 0.25): (94.6, 20.1),
    ("case2", "cloudy_pm", 1.0): (99.5, 28.1),
    ("case2", "cloudy_pm", 0.75): (98.1, 26.2),
    ("case2", "cloudy_pm", 0.5): (96.5, 25.2),
    ("case2", "cloudy_pm", 0.25): (94.6, 24.5),
}


# ------------------------------------------------------------------------ sweep
def table_grid(
    n_seeds: int = 100,
    *,
    base_seed: int = 0,
    fleet_size: int = 100,
    fixed: Mapping[str, Any] | None = None,
    demand: str | None = None,
    demand_date: str | None = None,
    configs: Sequence[TableConfig] = TABLE2_CONFIGS,
) -> list[RunSpec]:
    """The runs of Table 2: every configuration x ``n_seeds`` replicates.

    Parameters
    ----------
    n_seeds : int
        Replicates per configuration (paper: 100).
    base_seed : int
        Entropy of the per-run seeds (common random numbers across
        configurations; see :func:`ridecharge.analysis.sweep.derive_seed`).
    fleet_size : int
        Number of EVs (paper: 100).
    fixed : mapping, optional
        Scenario overrides applied to every run (``{"end_minute": 720}``).
    demand, demand_date : str, optional
        Demand file (CSV, or TLC parquet with its day 0) instead of the
        embedded synthetic day (see :class:`ridecharge.analysis.sweep.RunSpec`).
    configs : sequence of TableConfig
        Rows (default the 17 of the paper).

    Returns
    -------
    list of RunSpec
        ``len(configs) * n_seeds`` specs.

    Raises
    ------
    ValueError
        If ``n_seeds < 1``.
    FileNotFoundError
        If ``demand`` is not a file.
    gnep.exceptions.InvalidInputError
        If an override is invalid.
    """
    check_n_seeds(n_seeds)
    specs: list[RunSpec] = []
    for config in configs:
        specs += make_grid(config.case, config.weather, config.willingness, fleet_size,
                           seeds=n_seeds, base_seed=base_seed, fixed=fixed, demand=demand,
                           demand_date=demand_date)  # fmt: skip
    return specs


# ------------------------------------------------------------------------ table
def build_table(
    results: pd.DataFrame,
    *,
    confidence: float = 0.95,
    configs: Sequence[TableConfig] = TABLE2_CONFIGS,
) -> pd.DataFrame:
    """Summarize sweep results as Table 2 with the published values beside.

    Parameters
    ----------
    results : DataFrame
        Rows of :func:`ridecharge.analysis.sweep.load_results` (columns ``case``,
        ``weather``, ``willingness``, ``qos``, ``pl_total``), one sweep: runs
        of one configuration that differ in fleet size or overrides would be
        pooled.
    confidence : float
        Confidence level of the Student-t intervals.
    configs : sequence of TableConfig
        Rows, in order.

    Returns
    -------
    DataFrame
        One row per configuration: ``config`` (label), ``case``, ``weather``,
        ``willingness``, ``n_seeds``, then for ``qos`` and ``pl``: ``_mean``,
        ``_half_width``, ``_low``, ``_high`` [%] (the ends clipped to [0, 100] %) and
        ``_published`` [%]
        (nan where the paper gives none). A configuration without runs has
        ``n_seeds = 0`` and nan statistics.

    Raises
    ------
    KeyError
        If a needed column is missing.

    Warns
    -----
    ridecharge.analysis.stats.FewSeedsWarning
        If a configuration has fewer than :data:`ridecharge.analysis.stats.MIN_SEEDS` runs.
    """
    need = {"case", "weather", "willingness", "qos", "pl_total"}
    missing = sorted(need - set(results.columns))
    if missing:
        raise KeyError(f"results lack the columns {missing}; pass load_results(...) output.")
    keys = list(zip(results["case"], results["weather"],
                    np.round(results["willingness"].astype(float), 9), strict=True))  # fmt: skip
    groups: dict[tuple[str, str, float], list[int]] = {}
    for i, key in enumerate(keys):
        groups.setdefault(key, []).append(i)
    rows: list[dict[str, Any]] = []
    for config in configs:
        idx = groups.get(config.key, [])
        sub = results.iloc[idx]
        # one warning for the whole table (below), not one per cell
        qos = mean_ci(100.0 * sub["qos"].astype(float), confidence, bounds=PERCENT_RANGE,
                      min_seeds=0)
        pl = mean_ci(100.0 * sub["pl_total"].astype(float), confidence, bounds=PERCENT_RANGE,
                     min_seeds=0)
        pub_qos, pub_pl = PUBLISHED.get(config.key, (None, None))
        rows.append({
            "config": config.label, "case": config.case, "weather": config.weather,
            "willingness": config.willingness, "n_seeds": len(idx),
            "qos_mean": qos.mean, "qos_half_width": qos.half_width,
            "qos_low": qos.low, "qos_high": qos.high,
            "qos_published": math.nan if pub_qos is None else pub_qos,
            "pl_mean": pl.mean, "pl_half_width": pl.half_width,
            "pl_low": pl.low, "pl_high": pl.high,
            "pl_published": math.nan if pub_pl is None else pub_pl,
        })  # fmt: skip
    table = pd.DataFrame(rows)
    table.attrs["confidence"] = float(confidence)
    seeds = [row["n_seeds"] for row in rows if row["n_seeds"] > 0]
    if seeds:
        warn_few_seeds(min(seeds), "Table 2 (fewest seeds of a row)")
    return table


def _published_cell(value: float) -> str:
    return "—" if not math.isfinite(value) else f"{value:.1f}"


def to_markdown(table: pd.DataFrame, *, notes: Sequence[str] = ()) -> str:
    """Render :func:`build_table` output as a Markdown page.

    Parameters
    ----------
    table : DataFrame
        Output of :func:`build_table`.
    notes : sequence of str
        Extra lines for the header (command, demand, overrides, ...).

    Returns
    -------
    str
        A heading, notes on how ours and the published values were obtained,
        and one pipe table with ours (mean ± CI half-width) and the
        published values side by side [%].
    """
    level = 100 * float(table.attrs.get("confidence", 0.95))
    seeds = sorted({int(n) for n in table["n_seeds"] if n})
    seeds_text = ", ".join(map(str, seeds)) or "0"
    lines = [
        "# Table 2: quality of service (QoS) and power loss (PL)",
        "",
        f"- **Ours**: mean ± half-width of the {level:g} % Student-t confidence interval "
        f"over seeds (seeds per configuration: {seeds_text}); QoS = served / requested "
        "rides, PL = unused PV / PV on totals (paper definition), both in %.",
        f"- **{PUBLISHED_LABEL}**: {PUBLISHED_SOURCE}. The paper gives only the QoS of BAU "
        "and of the fossil fleet (—: not published).",
        *(f"- {note}" for note in notes),
        "",
        f"| Configuration | QoS ours [%] | QoS {PUBLISHED_LABEL} [%] "
        f"| PL ours [%] | PL {PUBLISHED_LABEL} [%] | seeds |",
        "|---|---:|---:|---:|---:|---:|",
    ]
    # Two decimals: with 100 seeds the half-widths are often below 0.1 points.
    for row in table.to_dict("records"):
        lines.append(
            f"| {row['config']} | {format_interval(row['qos_mean'], row['qos_half_width'], 2)} "
            f"| {_published_cell(row['qos_published'])} "
            f"| {format_interval(row['pl_mean'], row['pl_half_width'], 2)} "
            f"| {_published_cell(row['pl_published'])} | {row['n_seeds']} |"
        )
    return "\n".join(lines) + "\n"


def plot_table(table: pd.DataFrame, *, title: str = "") -> Figure:
    """Draw :func:`build_table` output: QoS (top) and PL (bottom) per configuration.

    Ours are dots with their confidence interval (the clipped ends ``_low`` /
    ``_high``, so a bar never passes 0 or 100 %); the published values are
    open diamonds (absent where the paper gives none).

    Parameters
    ----------
    table : DataFrame
        Output of :func:`build_table`.
    title : str
        Figure title.

    Returns
    -------
    matplotlib.figure.Figure
        On an Agg canvas (no ``pyplot`` state); save it with ``fig.savefig``.

    Raises
    ------
    KeyError
        If a column of :func:`build_table` is missing.
    """
    need = ["config", "qos_mean", "qos_low", "qos_high", "qos_published", "pl_mean", "pl_low",
            "pl_high", "pl_published"]
    missing = [c for c in need if c not in table.columns]
    if missing:
        raise KeyError(f"table lacks the columns {missing}; pass build_table(...) output.")
    fig = Figure(figsize=(max(6.0, 0.55 * len(table) + 2.0), 5.6), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(2, 1, sharex=True)
    x = np.arange(len(table))
    for ax, metric, name in ((axes[0], "qos", "QoS [%]"), (axes[1], "pl", "PL [%]")):
        mean = table[f"{metric}_mean"].to_numpy(float)
        yerr = np.nan_to_num(np.vstack([mean - table[f"{metric}_low"].to_numpy(float),
                                        table[f"{metric}_high"].to_numpy(float) - mean]))
        ax.errorbar(x, mean, yerr=yerr, fmt="o", ms=5, capsize=3, color="C0",
                    label="ours (mean, CI)")
        ax.plot(x, table[f"{metric}_published"].to_numpy(float), "D", ms=6, mfc="none",
                color="C3", label=PUBLISHED_LABEL)
        ax.set_ylabel(name)
        ax.grid(True, axis="y", alpha=0.3)
    axes[0].legend(fontsize="small", loc="lower right")
    axes[1].set_xticks(x, list(table["config"]), rotation=35, ha="right", fontsize="small")
    if title:
        fig.suptitle(title)
    return fig


def to_csv(table: pd.DataFrame, path: str | Path) -> Path:
    """Write :func:`build_table` output as CSV (atomically) and return the path.

    The published columns are named ``*_published`` and the file starts with
    no comment lines, so it loads with :func:`pandas.read_csv` as is.

    Parameters
    ----------
    table : DataFrame
        Output of :func:`build_table`.
    path : str or Path
        Target file.

    Returns
    -------
    Path
    """
    return write_csv_atomic(Path(path), table)


# ---------------------------------------------------------------------- command
def add_table_arguments(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """Add the options of ``ridecharge table`` to ``parser`` and return it.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        Usually ``subparsers.add_parser("table", ...)``; then set
        ``parser.set_defaults(handler=table_command)``.

    Returns
    -------
    argparse.ArgumentParser
    """
    def keep_series(parser: argparse.ArgumentParser) -> None:
        parser.add_argument("--keep-series", action="store_true",
                            help="also store each run's per-minute series (RESULTS/series/)")

    return add_sweep_options(
        parser, seeds_default=100, faults=True,
        seeds_help="seeds (Monte Carlo replicates) per configuration (default: 100)",
        out_default="runs/table2", out_help="folder for table.md and table.csv "
                                            "(default: runs/table2)",
        set_help="scenario override for every run, VALUE parsed as JSON "
                 "(e.g. --set end_minute=720 --set fast_charging=true); repeatable",
        after={"--retry-failed": keep_series})  # fmt: skip


def table_command(args: argparse.Namespace) -> int:
    """Run (or resume) the Table 2 sweep and write ``table.md``, ``table.csv`` and ``table.png``.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed options of :func:`add_table_arguments`.

    Returns
    -------
    int
        0 if every run finished, 1 if some failed (the table is written from
        the finished ones; rerun with ``--retry-failed``), 2 on bad input (a
        one-line message naming the option on stderr).
    """
    return run_command("table", _table_command, args)


def _table_command(args: argparse.Namespace) -> int:
    from gnep.exceptions import InvalidInputError

    check_sweep_options(args, fleet_rule=(0, "the fleet size is >= 0"))
    overrides = parse_overrides(args.overrides)
    demand = resolve_demand(args.demand)
    try:
        specs = table_grid(args.seeds, base_seed=args.base_seed, fleet_size=args.fleet,
                           fixed=overrides, demand=demand, demand_date=args.date)  # fmt: skip
    except (InvalidInputError, ValueError) as error:
        raise grid_error(error) from error
    out, results_dir = prepare_output(args.out, args.results)
    try:
        report = run_sweep(specs, results_dir, workers=args.workers, scheduler=args.scheduler,
                           retry_failed=args.retry_failed, progress=not args.quiet,
                           keep_series=args.keep_series, **sweep_options(args))  # fmt: skip
    except ImportError as error:
        raise UsageError("--scheduler", str(error)) from error
    frame = load_results(results_dir, run_ids=[s.run_id for s in specs])
    with few_seeds_as_messages("ridecharge table"):
        table = build_table(frame, confidence=args.confidence)
    command = command_line("table", [
        f"--seeds {args.seeds}", f"--base-seed {args.base_seed}", f"--fleet {args.fleet}",
        *([f"--demand {demand}"] if demand else []), *([f"--date {args.date}"] if args.date
                                                       else [])], args.overrides)  # fmt: skip
    if demand is None:
        demand_note = ("the embedded synthetic day (`ridecharge.demand.synthetic_day`, "
                       f"demand_seed {overrides.get('demand_seed', 0)}), not the TLC trips")
    else:
        demand_note = f"`{Path(demand).name}`" + (f", day 0 {args.date}" if args.date else "")
    notes = [
        f"Command: `{command}`.",
        f"Demand (ours): {demand_note}.",
        "Scenario overrides: " + (json.dumps(overrides) if overrides else "none") + ".",
    ]
    failed_ids = failed_run_ids(results_dir, specs)
    if failed_ids:
        notes.append(f"{len(failed_ids)} runs failed and are left out "
                     f"(details in {results_dir / 'failed'}).")  # fmt: skip
    md = write_text_atomic(out / "table.md", to_markdown(table, notes=notes))
    csv = to_csv(table, out / "table.csv")
    png = save_png(plot_table(table, title="Table 2: ours vs published"), out / "table.png")
    print(f"ran {report.completed} runs, skipped {report.skipped} finished, "
          f"{len(failed_ids)} failed in {report.elapsed_s:.1f} s; wrote {md}, {csv} and {png}",
          file=sys.stderr)  # fmt: skip
    if failed_ids:
        print(f"ridecharge table: {len(failed_ids)} runs failed; rerun with --retry-failed "
              f"(errors in {results_dir / 'failed'})", file=sys.stderr)  # fmt: skip
        return 1
    return 0


def main_table(argv: Sequence[str] | None = None) -> int:
    """Stand-alone entry point: ``python -m ridecharge.analysis.table [options]``.

    Parameters
    ----------
    argv : sequence of str, optional
        Options (default ``sys.argv[1:]``).

    Returns
    -------
    int
        Exit code of :func:`table_command` (argparse errors: 2).
    """
    return run_main(argv, add_arguments=add_table_arguments, command=table_command,
                    prog="ridecharge table",
                    description="Reproduce the paper's Table 2 over N seeds.")


if __name__ == "__main__":
    sys.exit(main_table())
