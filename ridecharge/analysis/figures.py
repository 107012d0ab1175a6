"""The paper's figures, averaged over seeds, and its extra findings as small sweeps.

Each figure is a :class:`FigureSpec`: which configurations (:class:`FigureConfig`,
one column or line each), what to draw (``kind``), the caption and the
published values to set beside ours. :data:`FIGURES` lists them in the
paper's order:

============================  =====================================================
name                          paper
============================  =====================================================
``fossil``                    Fig. fossil_fuel: fossil fleet availability, missed rides
``bau``                       Fig. NoChargeReq: BAU, random (a) and full (b) initial SOC
``case1``                     Fig. Bilevel: case 1, three weathers, four rows
``case1_stations``            Fig. Bilevel_power4sation: PV vs draw per station
``case2_75``                  Fig. 75: case 2 at 75 % willingness, three weathers
``case2_75_stations``         per-station counterpart of Fig. 75 (not in the paper)
``willingness``               Fig. rideSharing_will: missed rides, final SOC bands
``long_case1``                Fig. long_run_sharing0: 42 h, with/without night charging
``long_case2_75``             Fig. long_run_sharing75: the same in case 2 at 75 %
``fast_charging``             Discussion: 1.15 kWh/min chargers, case 1 sunny
``fleet_size``                Discussion: fleet size that matches the fossil QoS
``willingness_match``         Discussion: willingness that matches the fossil QoS
============================  =====================================================

The module is the figures' API; three parts live beside it and are
re-exported here: :mod:`ridecharge.analysis.figure_specs` (the catalogue:
:class:`FigureSpec`, :class:`FigureConfig`, :data:`FIGURES`),
:mod:`ridecharge.analysis.averaging` (series and metrics averaged over
seeds, with intervals) and :mod:`ridecharge.analysis.figure_plots` (the drawing).

:func:`run_figures` turns the specs into one sweep (:func:`figure_grid`, run by
:func:`ridecharge.analysis.sweep.run_sweep` with ``keep_series=True``, so a rerun resumes),
averages the per-minute series of each configuration over its seeds
(:func:`average_series`: mean and a 95 % band, Student-t interval of the mean
by default), summarizes the metrics (:func:`summarize_runs`), draws each figure
(:func:`draw_figure`, matplotlib :class:`~matplotlib.figure.Figure` on an Agg
canvas, no ``pyplot`` state) and writes ``report.md`` / ``report.html``
(:mod:`ridecharge.analysis.report`). :func:`add_figures_arguments` and
:func:`figures_command` are the ``ridecharge figures`` command.

Decisions
---------
- Every run keeps its series (about 90 kB of Parquet per day), also the runs
  of the metric-only figures: a run is then usable by every figure, whichever
  ``--only`` selection ran it first, and resuming never needs a rerun.
- Common random numbers (the sweep default): replicate ``r`` of every
  configuration shares its seed, so columns of a figure differ by the
  configuration, not by the draw.
- Extra findings use the sunny day; the fleet-size sweep runs BAU and case 1,
  the willingness sweep case 2; the fossil fleet of 100 vehicles is the
  reference (paper: 4 missed rides, QoS 99.8 %; "35 additional EVs" or a
  willingness "above 90 %" match it). "Matches" here means a mean QoS at
  least the fossil fleet's mean QoS.
- The 42 h figures put the run without night charging on the left and the
  one with night charging on the right, as the paper's Discussion describes
  ("an additional case in the right column"); its captions say the reverse.
- Scenario overrides given by the caller (``fixed``, ``--set``) apply to
  every run and win over a figure's own settings (e.g. ``end_minute``).
- Figure text is about the synthetic default demand unless ``--demand``
  names TLC trips; the report says which, and labels the paper's values as
  published on real TLC data.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

# The catalogue, the averaging over seeds and the drawing live in their own
# modules; their public names are re-exported here (ridecharge.analysis.figures
# is the figures' API).
from ridecharge.analysis.averaging import (
    BANDS,
    SUMMARY_METRICS,
    AveragedSeries,
    add_derived_columns,
    average_series,
    load_series,
    metric_bounds,
    series_bounds,
    summarize_runs,
)
from ridecharge.analysis.commands import (
    UsageError,
    add_sweep_options,
    check_sweep_options,
    grid_error,
    output_folder,
    parse_overrides,
    resolve_demand,
    run_command,
    run_main,
    sweep_options,
)
from ridecharge.analysis.figure_plots import (
    DAY_ROWS,
    INCENTIVE_SMOOTHING_MINUTES,
    plot_day_panels,
    plot_fast_charging,
    plot_match,
    plot_stations,
    plot_versus_willingness,
    save_png,
)
from ridecharge.analysis.figure_specs import (
    FIGURE_KINDS,
    FIGURES,
    FigureConfig,
    FigureSpec,
    default_figures,
    select_figures,
)
from ridecharge.analysis.report import Report, ReportFigure, write_report
from ridecharge.analysis.stats import few_seeds_as_messages
from ridecharge.analysis.sweep import (
    RunSpec,
    SweepReport,
    check_n_seeds,
    load_failures,
    load_results,
    run_sweep,
)
from ridecharge.analysis.table import PUBLISHED_LABEL

__all__ = [
    "BANDS",
    "DAY_ROWS",
    "FIGURES",
    "FIGURE_KINDS",
    "INCENTIVE_SMOOTHING_MINUTES",
    "SUMMARY_METRICS",
    "AveragedSeries",
    "FigureConfig",
    "FigureOutput",
    "FigureSpec",
    "FiguresReport",
    "add_derived_columns",
    "add_figures_arguments",
    "average_series",
    "build_report",
    "default_figures",
    "draw_figure",
    "figure_grid",
    "figures_command",
    "load_series",
    "main_figures",
    "metric_bounds",
    "plot_day_panels",
    "plot_fast_charging",
    "plot_match",
    "plot_stations",
    "plot_versus_willingness",
    "run_figures",
    "save_png",
    "select_figures",
    "series_bounds",
    "summarize_runs",
]


def figure_grid(
    figures: Sequence[FigureSpec],
    n_seeds: int,
    *,
    base_seed: int = 0,
    fixed: Mapping[str, Any] | None = None,
    demand: str | None = None,
    demand_date: str | None = None,
) -> tuple[list[RunSpec], dict[tuple[str, str], list[str]]]:
    """The sweep behind ``figures``: every configuration x ``n_seeds`` replicates.

    Parameters
    ----------
    figures : sequence of FigureSpec
    n_seeds : int
        Replicates per configuration (>= 1).
    base_seed : int
        Entropy of the per-run seeds (common random numbers).
    fixed : mapping, optional
        Overrides for every run; they win over the figures' own.
    demand, demand_date : str, optional
        Demand file instead of the embedded synthetic day.

    Returns
    -------
    specs : list of RunSpec
        Unique runs (configurations shared by figures are run once).
    groups : dict
        ``(figure name, config label) -> run ids``.

    Raises
    ------
    ValueError
        If ``n_seeds < 1``.
    gnep.exceptions.InvalidInputError
        If an override is invalid.
    """
    check_n_seeds(n_seeds)
    unique: dict[str, RunSpec] = {}
    groups: dict[tuple[str, str], list[str]] = {}
    for fig in figures:
        for config in fig.configs:
            specs = config.specs(n_seeds, base_seed=base_seed, fixed=fixed, demand=demand,
                                 demand_date=demand_date)  # fmt: skip
            groups[(fig.name, config.label)] = [s.run_id for s in specs]
            for s in specs:
                unique.setdefault(s.run_id, s)
    return list(unique.values()), groups


#: Metrics that mean nothing for a fossil fleet (no battery, no charging).
_ENERGY_METRICS = frozenset({"pl_total", "final_soc_low", "final_soc_high", "energy_pv_kwh",
                             "energy_grid_kwh"})  # fmt: skip


def _format_table(summary: pd.DataFrame, fossil: Sequence[bool] | None = None,
                  metrics: Sequence[tuple[str, str, float]] = SUMMARY_METRICS) -> pd.DataFrame:
    """Summary as display strings: ``mean ± half-width`` (``—`` where not meaningful)."""
    out = pd.DataFrame({"configuration": summary["label"], "seeds": summary["n_seeds"]})
    fossil = [False] * len(summary) if fossil is None else list(fossil)
    for column, header, _ in metrics:
        cells = []
        for mean, half, no_energy in zip(summary[f"{column}_mean"],
                                         summary[f"{column}_half_width"], fossil,
                                         strict=True):  # fmt: skip
            if not math.isfinite(mean) or (no_energy and column in _ENERGY_METRICS):
                cells.append("—")
            elif math.isfinite(half):
                cells.append(f"{mean:.2f} ± {half:.2f}")
            else:
                cells.append(f"{mean:.2f}")
        out[header] = cells
    return out


# ------------------------------------------------------------------- pipeline
@dataclass(frozen=True)
class FigureOutput:
    """A drawn figure and the numbers behind it.

    Attributes
    ----------
    spec : FigureSpec
    path : Path
        The PNG.
    summary : DataFrame
        :func:`summarize_runs` rows (numbers, unformatted) per configuration.
    table : DataFrame
        The same as display strings (report table).
    notes : tuple of str
        Findings (e.g. the fleet size that matches the fossil fleet).
    """

    spec: FigureSpec
    path: Path
    summary: pd.DataFrame
    table: pd.DataFrame
    notes: tuple[str, ...]


@dataclass(frozen=True)
class FiguresReport:
    """What :func:`run_figures` did.

    Attributes
    ----------
    figures : tuple of FigureOutput
        Figures drawn (those with no finished run are skipped and named in
        ``skipped``).
    sweep : SweepReport
        The sweep behind them.
    markdown, html : Path
        The report page.
    skipped : tuple of str
        Figures not drawn because some configuration has no finished run.
    failed : int
        Runs of this sweep recorded as failed (left out of the averages).
    elapsed_s : float
        Wall time [s], sweep included.
    """

    figures: tuple[FigureOutput, ...]
    sweep: SweepReport
    markdown: Path
    html: Path
    skipped: tuple[str, ...]
    failed: int
    elapsed_s: float


def _with_coords(spec: FigureSpec, summary: pd.DataFrame) -> pd.DataFrame:
    """Join each config's coordinates (case, weather, ..., reference, x) to its summary row."""
    coords = pd.DataFrame([{"label": c.label, "case": c.case, "weather": c.weather,
                            "willingness": c.willingness, "n_evs": c.n_evs,
                            "reference": c.reference} for c in spec.configs])  # fmt: skip
    out = coords.merge(summary, on="label", how="inner")
    out["x"] = out[spec.x] if spec.x else np.nan
    return out


def _match_notes(spec: FigureSpec, summary: pd.DataFrame) -> tuple[str, ...]:
    """Smallest sweep value whose mean QoS reaches the fossil fleet's, per case."""
    summary = _with_coords(spec, summary)
    refs = summary[summary["reference"].astype(bool)]
    fossil = refs[refs["case"] == "fossil"]
    if fossil.empty or not math.isfinite(float(fossil["qos_mean"].iloc[0])):
        return ()
    target = float(fossil["qos_mean"].iloc[0])
    base = int(fossil["n_evs"].iloc[0])
    notes = [f"Fossil fleet ({base} vehicles): mean QoS {target:.2f} %."]
    swept = summary[~summary["reference"].astype(bool)]
    for case, sub in swept.groupby("case", sort=False):
        sub = sub.sort_values("x")
        hit = sub[sub["qos_mean"] >= target]
        name = {"bau": "BAU", "case1": "Case 1", "case2": "Case 2"}.get(str(case), str(case))
        if spec.x == "n_evs":
            lo, hi = int(sub["x"].min()), int(sub["x"].max())
            text = (f"{name}: {int(hit['x'].iloc[0])} EVs ({int(hit['x'].iloc[0]) - base:+d}) is "
                    "the smallest fleet whose mean QoS reaches it." if len(hit) else
                    f"{name}: no fleet size in {lo}..{hi} EVs reaches it.")  # fmt: skip
        else:
            text = (f"{name}: {100 * float(hit['x'].iloc[0]):g} % is the smallest willingness "
                    "whose mean QoS reaches it." if len(hit) else
                    f"{name}: no willingness in the grid reaches it.")  # fmt: skip
        notes.append(text)
    return tuple(notes)


def draw_figure(spec: FigureSpec, path: str | Path, *,
                averaged: Mapping[str, AveragedSeries] | None = None,
                summary: pd.DataFrame | None = None, dpi: int = 110) -> Path:
    """Draw one figure of ``spec`` as PNG from averaged series and/or run summaries.

    Parameters
    ----------
    spec : FigureSpec
    path : str or Path
        The PNG file.
    averaged : mapping of str to AveragedSeries, optional
        Config label -> averaged series; needed for ``"day"``,
        ``"stations"`` and ``"fast_charging"`` (reference configs are left out
        of the panels).
    summary : DataFrame, optional
        :func:`summarize_runs` rows for the configs (labels as in ``spec``);
        needed for ``"versus_willingness"``, ``"fast_charging"`` and
        ``"match"``; the config coordinates are joined here.
    dpi : int
        Resolution of the PNG [dots per inch].

    Returns
    -------
    Path

    Raises
    ------
    ValueError
        If the data the kind needs is missing.
    """
    title = spec.title
    if spec.needs_series:
        if averaged is None:
            raise ValueError(f"figure {spec.name!r} ({spec.kind}) needs averaged series.")
        panels = {c.label: averaged[c.label] for c in spec.configs
                  if not c.reference and c.label in averaged}  # fmt: skip
    if spec.kind != "day" and spec.kind != "stations" and summary is None:
        raise ValueError(f"figure {spec.name!r} ({spec.kind}) needs a summary of the runs.")
    if summary is not None:
        summary = _with_coords(spec, summary)
    if spec.kind == "day":
        fig = plot_day_panels(panels, spec.rows, title=title)
    elif spec.kind == "stations":
        fig = plot_stations(panels, title=title)
    elif spec.kind == "fast_charging":
        assert summary is not None
        fig = plot_fast_charging(panels, summary[~summary["reference"]], title=title)
    elif spec.kind == "versus_willingness":
        assert summary is not None
        fig = plot_versus_willingness(summary[~summary["reference"]], title=title)
    else:
        assert summary is not None
        fig = plot_match(summary, spec.x, title=title)
    return save_png(fig, path, dpi=dpi)


def run_figures(
    names: str | Iterable[str] | None = None,
    *,
    n_seeds: int = 20,
    out: str | Path = "runs/figures",
    results_dir: str | Path | None = None,
    workers: int | None = None,
    scheduler: str | None = None,
    base_seed: int = 0,
    fixed: Mapping[str, Any] | None = None,
    demand: str | None = None,
    demand_date: str | None = None,
    confidence: float = 0.95,
    band: str = "ci",
    retry_failed: bool = False,
    progress: bool = True,
    figures: Sequence[FigureSpec] = FIGURES,
    command: str | None = None,
    sweep_kwargs: Mapping[str, Any] | None = None,
) -> FiguresReport:
    """Run (or resume) the sweep behind the figures, draw them, write the report.

    Parameters
    ----------
    names : str or iterable of str, optional
        Figures to make (``"case1,bau"``); default all of ``figures``.
    n_seeds : int
        Seeds per configuration.
    out : str or Path
        Folder of the PNGs and ``report.md`` / ``report.html``.
    results_dir : str or Path, optional
        Results folder of the sweep (default ``OUT/results``); reusing it
        resumes.
    workers, scheduler
        As in :func:`ridecharge.analysis.sweep.run_sweep`.
    base_seed : int
        Entropy of the per-run seeds.
    fixed : mapping, optional
        Scenario overrides for every run (they win over the figures' own).
    demand, demand_date : str, optional
        Demand file instead of the embedded synthetic day.
    confidence : float
        Level of the bands and intervals.
    band : {"ci", "quantile"}
        Band of the per-minute curves (:func:`average_series`).
    retry_failed : bool
        Rerun runs recorded as failed.
    progress : bool
        Progress bar.
    figures : sequence of FigureSpec
        The catalogue (default :data:`FIGURES`).
    sweep_kwargs : mapping, optional
        Further keywords of :func:`ridecharge.analysis.sweep.run_sweep` (``timeout``,
        ``max_retries``, ``allow_empty``; see :func:`ridecharge.analysis.commands.sweep_options`).
    command : str, optional
        Command line shown in the report (default: the equivalent
        ``ridecharge figures`` call).

    Returns
    -------
    FiguresReport

    Raises
    ------
    ValueError
        On an unknown figure, bad ``n_seeds``, ``band`` or ``confidence``.
    FileNotFoundError
        If a stored run lacks its series (see :func:`load_series`).
    """
    start = time.perf_counter()
    if band not in BANDS:
        raise ValueError(f"band = {band!r} is invalid: choose one of {BANDS}.")
    if not 0.0 < float(confidence) < 1.0:
        raise ValueError(f"confidence = {confidence!r} is invalid: a level in (0, 1), e.g. 0.95.")
    chosen = select_figures(names, figures)
    fixed = dict(fixed or {})
    specs, groups = figure_grid(chosen, n_seeds, base_seed=base_seed, fixed=fixed, demand=demand,
                                demand_date=demand_date)  # fmt: skip
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    results_dir = Path(results_dir) if results_dir is not None else out / "results"
    sweep = run_sweep(specs, results_dir, workers=workers, scheduler=scheduler,
                      retry_failed=retry_failed, progress=progress, keep_series=True,
                      **dict(sweep_kwargs or {}))  # fmt: skip
    results = load_results(results_dir, run_ids=[s.run_id for s in specs])
    done = set(results["run_id"])
    failures = load_failures(results_dir)
    n_failed = len(set(failures["run_id"]) & {s.run_id for s in specs})
    outputs: list[FigureOutput] = []
    skipped: list[str] = []
    for spec in chosen:
        ids = {c.label: [i for i in groups[(spec.name, c.label)] if i in done]
               for c in spec.configs}  # fmt: skip
        if any(not v for v in ids.values()):
            skipped.append(spec.name)
            continue
        summary = summarize_runs(results, ids, confidence=confidence)
        averaged = None
        if spec.needs_series:
            averaged = {}
            for c in spec.configs:
                if c.reference:
                    continue
                frames = load_series(results_dir, ids[c.label])
                averaged[c.label] = average_series(
                    frames, confidence=confidence, band=band,
                    bounds=series_bounds(add_derived_columns(frames[0]).columns, c.n_evs))
        path = draw_figure(spec, out / f"{spec.name}.png", averaged=averaged, summary=summary)
        notes: tuple[str, ...] = ()
        if spec.kind == "match":
            notes = _match_notes(spec, summary)
        fossil = [c.case == "fossil" for c in spec.configs]
        outputs.append(FigureOutput(spec, path, summary, _format_table(summary, fossil), notes))
    if command is None:
        command = _command_line(chosen, figures, n_seeds=n_seeds, base_seed=base_seed,
                                fixed=fixed, demand=demand, demand_date=demand_date,
                                confidence=confidence, band=band)  # fmt: skip
    report = build_report(outputs, command=command, n_seeds=n_seeds, confidence=confidence,
                           band=band, demand=demand, demand_date=demand_date, fixed=fixed,
                           skipped=skipped, n_failed=n_failed, results_dir=results_dir)  # fmt: skip
    md, page = write_report(report, out)
    return FiguresReport(tuple(outputs), sweep, md, page, tuple(skipped), n_failed,
                         time.perf_counter() - start)  # fmt: skip


def _command_line(chosen: Sequence[FigureSpec], catalogue: Sequence[FigureSpec], *,
                  n_seeds: int, base_seed: int, fixed: Mapping[str, Any], demand: str | None,
                  demand_date: str | None, confidence: float, band: str) -> str:
    parts = ["ridecharge figures", f"--seeds {n_seeds}"]
    if base_seed:
        parts.append(f"--base-seed {base_seed}")
    if len(chosen) != len(catalogue):
        parts.append("--only " + ",".join(f.name for f in chosen))
    if demand is not None:
        parts.append(f"--demand {demand}")
    if demand_date is not None:
        parts.append(f"--date {demand_date}")
    if confidence != 0.95:
        parts.append(f"--confidence {confidence:g}")
    if band != "ci":
        parts.append(f"--band {band}")
    parts += [f"--set {k}={json.dumps(v)}" for k, v in fixed.items()]
    return " ".join(parts)


def build_report(outputs: Sequence[FigureOutput], *, command: str, n_seeds: int,
                  confidence: float, band: str, demand: str | None, demand_date: str | None,
                  fixed: Mapping[str, Any], skipped: Sequence[str], n_failed: int,
                  results_dir: Path) -> Report:
    """The report page of drawn figures (see :func:`ridecharge.analysis.report.write_report`).

    Parameters
    ----------
    outputs : sequence of FigureOutput
        Figures in page order.
    command : str
        Command that made them.
    n_seeds : int
        Seeds per configuration.
    confidence : float
        Level of the bands and intervals.
    band : {"ci", "quantile"}
        Band of the curves.
    demand, demand_date : str or None
        Demand file (None: the embedded synthetic day, said so on the page).
    fixed : mapping
        Overrides applied to every run.
    skipped : sequence of str
        Figures not drawn.
    n_failed : int
        Failed runs.
    results_dir : Path
        Results folder (named in the failure note).

    Returns
    -------
    Report
    """
    level = f"{100 * confidence:g} %"
    band_text = (f"the {level} Student-t confidence interval of the mean over seeds"
                 if band == "ci" else f"the central {level} range of the runs")  # fmt: skip
    if demand is None:
        demand_text = ("Demand (ours): the embedded **synthetic** day "
                       "(`ridecharge.demand.synthetic_day`), not the TLC trips: our curves "
                       "and numbers reproduce the method, not the data. The paper's values "
                       f"are labelled '{PUBLISHED_LABEL}' (NYC TLC yellow-taxi trips of "
                       "2022-03-01, sub-sampled 1/8).")  # fmt: skip
    else:
        demand_text = (f"Demand (ours): `{Path(demand).name}`"
                       + (f", day 0 {demand_date}" if demand_date else "")
                       + f". The paper's values are labelled '{PUBLISHED_LABEL}'.")
    notes = [
        demand_text,
        f"Seeds per configuration: {n_seeds} (common random numbers across configurations). "
        f"Curves: mean over seeds; shaded bands: {band_text}. Tables: mean ± half-width of "
        f"the {level} Student-t interval.",
        "QoS = served / requested rides; PL = unused PV / PV on totals (paper definition).",
        "Scenario overrides for every run: " + (json.dumps(dict(fixed)) if fixed else "none")
        + ".",
    ]
    if skipped:
        notes.append(f"Not drawn (a configuration has no finished run): {', '.join(skipped)}.")
    if n_failed:
        notes.append(f"{n_failed} runs failed and are left out (details in "
                     f"{results_dir / 'failed'}; rerun with --retry-failed).")  # fmt: skip
    entries = []
    for o in outputs:
        fig_notes = [*(f"{PUBLISHED_LABEL}: {p}" for p in o.spec.published), *o.notes]
        entries.append(ReportFigure(name=o.spec.name, title=o.spec.title,
                                    caption=o.spec.caption, image=o.path.name, table=o.table,
                                    notes=tuple(fig_notes), reference=o.spec.reference))  # fmt: skip
    return Report(title="Reproduced figures: renewable-based charging in green ride-sharing",
                  command=command, figures=tuple(entries), notes=tuple(notes))  # fmt: skip


# --------------------------------------------------------------------- command
def add_figures_arguments(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """Add the options of ``ridecharge figures`` to ``parser`` and return it.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        Usually ``subparsers.add_parser("figures", ...)``; then set
        ``parser.set_defaults(handler=figures_command)``.

    Returns
    -------
    argparse.ArgumentParser
    """
    names = ", ".join(f.name for f in FIGURES)

    def only(parser: argparse.ArgumentParser) -> None:
        parser.add_argument("--only", metavar="NAME[,NAME]",
                            help=f"make only these figures (comma-separated; the report lists the "
                                 f"figures of this call): {names}")

    def band(parser: argparse.ArgumentParser) -> None:
        parser.add_argument("--band", choices=BANDS, default="ci",
                            help="band of the per-minute curves: 'ci' (Student-t interval of the "
                                 "mean, default) or 'quantile' (central range of the runs)")

    return add_sweep_options(
        parser, seeds_default=20, faults=True,
        seeds_help="seeds (Monte Carlo replicates) per configuration (default: 20)",
        out_default="runs/figures",
        out_help="folder for the PNGs, report.md and report.html (default: runs/figures)",
        fleet=False,
        results_help="results folder of the sweep, reused to resume (default: "
                     "OUT/results); runs must have their series stored",
        confidence_help="level of the bands and intervals (default: 0.95)",
        set_help="scenario override for every run, VALUE parsed as JSON (e.g. "
                 "--set end_minute=420); wins over a figure's own settings; repeatable",
        quiet_help="no progress bar or summary line",
        after={"--base-seed": only, "--confidence": band})  # fmt: skip


def figures_command(args: argparse.Namespace) -> int:
    """Run (or resume) the figure sweeps and write the PNGs and the report page.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed options of :func:`add_figures_arguments`.

    Returns
    -------
    int
        0 if every run finished and every figure was drawn, 1 if runs failed
        (the figures use the finished ones; rerun with ``--retry-failed``),
        2 on bad input (a one-line message naming the option on stderr).
    """
    return run_command("figures", _figures_command, args)


def _figures_command(args: argparse.Namespace) -> int:
    from gnep.exceptions import InvalidInputError

    check_sweep_options(args)
    try:
        chosen = select_figures(args.only)
    except ValueError as error:
        raise UsageError("--only", str(error)) from error
    overrides = parse_overrides(args.overrides)
    demand = resolve_demand(args.demand)
    out = output_folder(args.out)
    try:
        figure_grid(chosen, args.seeds, fixed=overrides, demand=demand, demand_date=args.date)
    except (InvalidInputError, ValueError) as error:
        raise grid_error(error) from error
    try:
        with few_seeds_as_messages("ridecharge figures"):
            report = run_figures([f.name for f in chosen], n_seeds=args.seeds, out=out,
                                 results_dir=args.results, workers=args.workers,
                                 scheduler=args.scheduler, base_seed=args.base_seed,
                                 fixed=overrides, demand=demand, demand_date=args.date,
                                 confidence=args.confidence, band=args.band,
                                 retry_failed=args.retry_failed,
                                 progress=not args.quiet,
                                 sweep_kwargs=sweep_options(args))  # fmt: skip
    except ImportError as error:
        raise UsageError("--scheduler", str(error)) from error
    except FileNotFoundError as error:
        raise UsageError("--results", str(error)) from error
    if not args.quiet:
        print(f"ran {report.sweep.completed} runs, skipped {report.sweep.skipped} finished, "
              f"{report.failed} failed; drew {len(report.figures)} figures in "
              f"{report.elapsed_s:.1f} s; wrote {report.markdown} and {report.html}",
              file=sys.stderr)  # fmt: skip
    if report.failed or report.skipped:
        print(f"ridecharge figures: {report.failed} runs failed, figures not drawn: "
              f"{', '.join(report.skipped) or 'none'}; rerun with --retry-failed",
              file=sys.stderr)  # fmt: skip
        return 1
    return 0


def main_figures(argv: Sequence[str] | None = None) -> int:
    """Stand-alone entry point: ``python -m ridecharge.analysis.figures [options]``.

    Parameters
    ----------
    argv : sequence of str, optional
        Options (default ``sys.argv[1:]``).

    Returns
    -------
    int
        Exit code of :func:`figures_command` (argparse errors: 2).
    """
    return run_main(argv, add_arguments=add_figures_arguments, command=figures_command,
                    prog="ridecharge figures",
                    description="Reproduce the paper's figures, averaged over seeds, with a "
                                "report page.")


if __name__ == "__main__":
    sys.exit(main_figures())
