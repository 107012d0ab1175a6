"""Per-minute series and run metrics averaged over seeds, with their confidence intervals.

Used by the figures (:mod:`ridecharge.analysis.figures`, which re-exports every name
here): :func:`average_series` averages the per-minute series of the runs of
one configuration (mean and a band per minute: the Student-t interval of
:mod:`ridecharge.analysis.stats`, clipped to the column's physical range from
:func:`series_bounds`, or a quantile range); :func:`summarize_runs` gives
the mean and interval of each run metric per configuration
(:func:`metric_bounds`); :func:`load_series` reads the stored series of a
sweep.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from ridecharge.analysis.stats import clip_interval, mean_ci, t_half_width, warn_few_seeds
from ridecharge.analysis.table import PERCENT_RANGE

__all__ = [
    "BANDS",
    "SUMMARY_METRICS",
    "AveragedSeries",
    "add_derived_columns",
    "average_series",
    "load_series",
    "metric_bounds",
    "series_bounds",
    "summarize_runs",
]

#: Bands of :func:`average_series`: Student-t interval of the mean over seeds
#: (``"ci"``), or the central quantile range of the runs (``"quantile"``).
BANDS: tuple[str, ...] = ("ci", "quantile")
#: Metrics of the per-figure tables: column, header, scale.
SUMMARY_METRICS: tuple[tuple[str, str, float], ...] = (
    ("ride_requests", "ride requests", 1.0),
    ("qos", "QoS [%]", 100.0),
    ("pl_total", "PL [%]", 100.0),
    ("rides_missed", "missed rides", 1.0),
    ("final_soc_low", "final SOC low [EVs]", 1.0),
    ("final_soc_high", "final SOC high [EVs]", 1.0),
    ("energy_pv_kwh", "PV energy [kWh]", 1.0),
    ("energy_grid_kwh", "grid energy [kWh]", 1.0),
)
_SERIES_COLUMNS_EXCLUDED = ("clock",)


@dataclass(frozen=True)
class AveragedSeries:
    """Per-minute series of one configuration, averaged over its runs.

    Attributes
    ----------
    minute : ndarray
        Absolute minutes [min since 00:00 of day 0].
    mean, low, high : DataFrame
        Mean and band per minute (index ``minute``), one column per series
        column (units of the series: EVs, kW, rides, ...). ``low``/``high``
        are nan where fewer than two runs have a finite value.
    count : DataFrame
        Runs with a finite value per minute and column.
    n_runs : int
        Runs averaged.
    confidence : float
        Level of the band.
    band : {"ci", "quantile"}
        Student-t interval of the mean, or the central quantile range of the runs.
    """

    minute: np.ndarray
    mean: pd.DataFrame
    low: pd.DataFrame
    high: pd.DataFrame
    count: pd.DataFrame
    n_runs: int
    confidence: float
    band: str

    def get(self, column: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(mean, low, high)`` arrays of one column.

        Raises
        ------
        KeyError
            If the column was not averaged (the message lists the columns).
        """
        if column not in self.mean.columns:
            raise KeyError(f"column {column!r} is not in the averaged series; have "
                           f"{list(self.mean.columns)}.")  # fmt: skip
        return (self.mean[column].to_numpy(float), self.low[column].to_numpy(float),
                self.high[column].to_numpy(float))  # fmt: skip


def add_derived_columns(series: pd.DataFrame) -> pd.DataFrame:
    """Add per-run columns that must be formed before averaging.

    ``rides_missed_cum`` [rides]: cumulative missed rides; ``charging_kw_total``
    [kW]: all charging power, ``pv_used_kw + grid_kw_total``. Columns whose
    inputs are absent are skipped.

    Parameters
    ----------
    series : DataFrame
        Per-minute series of one run.

    Returns
    -------
    DataFrame
        A copy, sorted by ``minute``, with the new columns.
    """
    out = series.sort_values("minute", kind="stable").reset_index(drop=True)
    if "rides_missed" in out:
        out["rides_missed_cum"] = np.cumsum(np.nan_to_num(out["rides_missed"].to_numpy(float)))
    if "pv_used_kw" in out and "grid_kw_total" in out:
        out["charging_kw_total"] = out["pv_used_kw"].astype(float) + out["grid_kw_total"]
    return out


def average_series(
    frames: Sequence[pd.DataFrame],
    *,
    columns: Sequence[str] | None = None,
    confidence: float = 0.95,
    band: str = "ci",
    bounds: Mapping[str, tuple[float, float]] | None = None,
) -> AveragedSeries:
    """Average per-minute series over runs: mean and a band per minute.

    Non-finite values (e.g. the mean incentive of a minute without
    assignments) are left out cell by cell. With ``band="ci"`` the band is
    ``mean -+ t_{(1+c)/2, n-1} s / sqrt(n)`` (the Student-t interval of
    :func:`ridecharge.analysis.stats.mean_ci`, per minute); with ``"quantile"`` it is
    the ``(1-c)/2`` and ``(1+c)/2`` quantiles of the runs. Bands of the
    columns named in ``bounds`` are clipped to their physical range
    (:func:`series_bounds`).

    Parameters
    ----------
    frames : sequence of DataFrame
        One series per run, all on the same minutes (column ``minute``).
    columns : sequence of str, optional
        Numeric columns to average (default: every numeric column but
        ``minute``). :func:`add_derived_columns` is applied first.
    confidence : float
        Level of the band, in (0, 1).
    band : {"ci", "quantile"}
    bounds : mapping of str to (float, float), optional
        Physical range per column (e.g. ``{"n_idle": (0, 100)}``); columns
        not named keep their band unclipped.

    Returns
    -------
    AveragedSeries

    Raises
    ------
    ValueError
        If ``frames`` is empty, the runs cover different minutes, ``band``
        or ``confidence`` is invalid.
    KeyError
        If a requested column is missing in a run.

    Warns
    -----
    ridecharge.analysis.stats.FewSeedsWarning
        With ``band="ci"`` and fewer than :data:`ridecharge.analysis.stats.MIN_SEEDS` runs.

    Examples
    --------
    >>> a = pd.DataFrame({"minute": [0, 1], "n_idle": [1.0, 2.0]})
    >>> b = pd.DataFrame({"minute": [0, 1], "n_idle": [3.0, 4.0]})
    >>> average_series([a, b]).mean["n_idle"].tolist()
    [2.0, 3.0]
    """
    if band not in BANDS:
        raise ValueError(f"band = {band!r} is invalid: choose one of {BANDS}.")
    if not 0.0 < float(confidence) < 1.0:
        raise ValueError(f"confidence = {confidence!r} is invalid: a level in (0, 1), e.g. 0.95.")
    if not frames:
        raise ValueError("frames is empty: give the series of at least one run.")
    runs = [add_derived_columns(f) for f in frames]
    minute = runs[0]["minute"].to_numpy()
    for i, run in enumerate(runs[1:], 1):
        if not np.array_equal(run["minute"].to_numpy(), minute):
            raise ValueError(f"run {i} covers other minutes than run 0 ({len(run)} vs "
                             f"{len(minute)} rows): average runs of one window only.")  # fmt: skip
    if columns is None:
        columns = [c for c in runs[0].columns if c != "minute"
                   and c not in _SERIES_COLUMNS_EXCLUDED
                   and pd.api.types.is_numeric_dtype(runs[0][c])]  # fmt: skip
    for i, run in enumerate(runs):
        missing = [c for c in columns if c not in run.columns]
        if missing:
            raise KeyError(f"run {i} lacks the columns {missing}.")
    cube = np.stack([run[list(columns)].to_numpy(dtype=float) for run in runs])  # (r, t, c)
    finite = np.isfinite(cube)
    count = finite.sum(axis=0)
    values = np.where(finite, cube, 0.0)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = np.where(count > 0, values.sum(axis=0) / np.maximum(count, 1), np.nan)
        if band == "ci":
            dev = np.where(finite, cube - mean, 0.0)
            var = (dev**2).sum(axis=0) / np.maximum(count - 1, 1)
            half = t_half_width(np.sqrt(var), count, confidence)
            low, high = mean - half, mean + half
        else:
            qs = np.nanquantile(np.where(finite, cube, np.nan),
                                [0.5 - 0.5 * float(confidence), 0.5 + 0.5 * float(confidence)],
                                axis=0) if np.any(finite) else np.full((2, *mean.shape), np.nan)
            low = np.where(count >= 2, qs[0], np.nan)
            high = np.where(count >= 2, qs[1], np.nan)
    if band == "ci":
        warn_few_seeds(len(runs), "per-minute bands")
    for k, column in enumerate(columns):
        if bounds and column in bounds:
            low[:, k], high[:, k] = clip_interval(low[:, k], high[:, k], bounds[column])
    index = pd.Index(minute, name="minute")

    def frame(a: np.ndarray) -> pd.DataFrame:
        return pd.DataFrame(a, index=index, columns=list(columns))

    return AveragedSeries(minute=np.asarray(minute), mean=frame(mean), low=frame(low),
                          high=frame(high), count=frame(count.astype(int)), n_runs=len(runs),
                          confidence=float(confidence), band=band)  # fmt: skip


def load_series(results_dir: str | Path, run_ids: Iterable[str]) -> list[pd.DataFrame]:
    """Per-minute series of finished runs (``RESULTS/series/<run_id>.parquet``).

    Raises
    ------
    FileNotFoundError
        If a run has no stored series (the message gives the fix).
    """
    folder = Path(results_dir) / "series"
    frames = []
    for run_id in run_ids:
        path = folder / f"{run_id}.parquet"
        if not path.is_file():
            raise FileNotFoundError(
                f"run {run_id} has no series in {folder}: it was stored without one (e.g. by "
                "'ridecharge table' without --keep-series); use a fresh --results folder for "
                "the figures.")  # fmt: skip
        frames.append(pd.read_parquet(path))
    return frames


#: Series columns counted in EVs: their bands stay within [0, fleet size].
_EV_COUNT_COLUMNS = ("n_idle", "n_riding", "n_charging", "soc_low", "soc_mid", "soc_high")
#: Series columns that cannot be negative (rides, requests, power [kW], energy [kWh]).
_NONNEGATIVE_PREFIXES = ("ride_requests", "rides_", "charge_requests", "charges_", "pv_kw_",
                         "draw_kw_", "pv_used_kw", "grid_kw_", "charging_kw_", "mean_soc_kwh")


def series_bounds(columns: Iterable[str], n_evs: int) -> dict[str, tuple[float, float]]:
    """Physical range of each per-minute series column, for :func:`average_series`.

    EV counts (``n_idle``, ``soc_low``, ...) lie in [0, ``n_evs``]; rides,
    requests, powers [kW] and energies [kWh] are >= 0; other columns (the
    incentives) get no range.

    Parameters
    ----------
    columns : iterable of str
        Series columns.
    n_evs : int
        Fleet size [EVs].

    Returns
    -------
    dict
        Column -> ``(low, high)`` for the columns with a known range.

    Raises
    ------
    ValueError
        If ``n_evs`` is negative.
    """
    if n_evs < 0:
        raise ValueError(f"n_evs = {n_evs!r} is invalid: a fleet size >= 0.")
    out: dict[str, tuple[float, float]] = {}
    for column in columns:
        if column in _EV_COUNT_COLUMNS:
            out[column] = (0.0, float(n_evs))
        elif column.startswith(_NONNEGATIVE_PREFIXES):
            out[column] = (0.0, math.inf)
    return out


def metric_bounds(column: str, n_evs: float) -> tuple[float, float]:
    """Physical range of a summary metric after its :data:`SUMMARY_METRICS` scale.

    QoS and PL in [0, 100] %, the final SOC bands in [0, ``n_evs``] EVs, every
    other metric (requests, missed rides, energies) >= 0.

    Parameters
    ----------
    column : str
        Metric column (``"qos"``, ``"final_soc_low"``, ...).
    n_evs : float
        Fleet size [EVs] (the largest of the runs summarized).

    Returns
    -------
    (float, float)

    Raises
    ------
    None
    """
    if column in ("qos", "pl_total"):
        return PERCENT_RANGE
    if column.startswith("final_soc_"):
        return 0.0, float(n_evs)
    return 0.0, math.inf


def summarize_runs(
    results: pd.DataFrame,
    groups: Mapping[str, Sequence[str]],
    *,
    metrics: Sequence[tuple[str, str, float]] = SUMMARY_METRICS,
    confidence: float = 0.95,
) -> pd.DataFrame:
    """Mean and Student-t interval of run metrics per configuration.

    Parameters
    ----------
    results : DataFrame
        :func:`ridecharge.analysis.sweep.load_results` rows (``run_id`` and the metrics;
        ``n_evs`` gives the range of the SOC-band counts).
    groups : mapping
        Configuration label -> run ids (order kept).
    metrics : sequence of (column, header, scale)
        Metrics to summarize, each multiplied by ``scale`` (100 for %).
    confidence : float
        Level of the intervals.

    Returns
    -------
    DataFrame
        One row per label: ``label``, ``n_seeds``, then ``<column>_mean``,
        ``<column>_half_width`` and the interval's ends ``<column>_low`` /
        ``<column>_high`` clipped to the metric's physical range
        (:func:`metric_bounds`) (scaled; nan where absent).

    Raises
    ------
    ValueError
        If ``confidence`` is not in (0, 1).

    Warns
    -----
    ridecharge.analysis.stats.FewSeedsWarning
        If a configuration has fewer than :data:`ridecharge.analysis.stats.MIN_SEEDS` runs.
    """
    by_id = results.set_index("run_id") if len(results) else pd.DataFrame()
    rows = []
    for label, ids in groups.items():
        present = [i for i in ids if i in by_id.index]
        sub = by_id.loc[present] if present else pd.DataFrame()
        fleet = float(sub["n_evs"].max()) if "n_evs" in sub and len(sub) else math.inf
        row: dict[str, Any] = {"label": label, "n_seeds": len(present)}
        for column, _, scale in metrics:
            values: pd.Series | list[float] = (
                scale * sub[column].astype(float) if column in sub else [])
            ci = mean_ci(values, confidence, bounds=metric_bounds(column, fleet), min_seeds=0)
            row[f"{column}_mean"] = ci.mean
            row[f"{column}_half_width"] = ci.half_width
            row[f"{column}_low"] = ci.low
            row[f"{column}_high"] = ci.high
        rows.append(row)
    seeds = [row["n_seeds"] for row in rows if row["n_seeds"] > 0]
    if seeds:
        warn_few_seeds(min(seeds), "figure summary (fewest seeds of a configuration)")
    return pd.DataFrame(rows)
