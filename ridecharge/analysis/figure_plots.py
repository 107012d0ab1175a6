"""Drawing the paper's figures from averaged series and run summaries.

Each function returns a :class:`matplotlib.figure.Figure` on an Agg canvas
(no ``pyplot`` state); :func:`save_png` writes one atomically. The inputs
are :class:`ridecharge.analysis.averaging.AveragedSeries` (per-minute mean and band
per configuration) and :func:`ridecharge.analysis.averaging.summarize_runs` tables.
:mod:`ridecharge.analysis.figures`, which decides what each figure shows, re-exports
every name here.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import numpy as np
import pandas as pd
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.ticker import MultipleLocator

from ridecharge.analysis.averaging import AveragedSeries

# save_png writes every PNG of the experiments; it lives with the other atomic writers.
from ridecharge.analysis.commands import save_png

# Private helpers of ridecharge.plots, reused so both modules draw the same clock axis.
from ridecharge.plots import _clock_axis, station_labels

__all__ = [
    "DAY_ROWS",
    "INCENTIVE_SMOOTHING_MINUTES",
    "plot_day_panels",
    "plot_fast_charging",
    "plot_match",
    "plot_stations",
    "plot_versus_willingness",
    "save_png",
]

_WEATHER_NAMES = {"sunny": "sunny", "cloudy_am": "cloudy morning", "cloudy_pm": "cloudy afternoon"}
#: Rows of a ``"day"`` figure (the paper's four rows, and ``missed`` alone).
DAY_ROWS: tuple[str, ...] = ("availability", "soc", "power", "incentives", "missed")
#: Window of the centred rolling mean applied to the incentive curves before
#: drawing [min]: a minute's mean incentive exists only when requests were
#: assigned, so the raw per-minute mean over seeds is sparse and noisy.
INCENTIVE_SMOOTHING_MINUTES = 15
_COLORS = {
    "n_riding": "tab:blue", "n_charging": "tab:green", "n_idle": "tab:gray",
    "soc_low": "tab:red", "soc_mid": "tab:orange", "soc_high": "tab:green",
    "draw_kw_pv_stations": "navy", "grid_kw_total": "tab:red",
    "mean_ride_incentive": "tab:purple", "mean_charge_incentive": "tab:green",
    "rides_missed_cum": "black",
}  # fmt: skip
_ROW_LINES: dict[str, tuple[tuple[str, str], ...]] = {
    "availability": (("n_riding", "riding"), ("n_charging", "charging"), ("n_idle", "idle")),
    "soc": (("soc_low", "low SOC (< 6 kWh)"), ("soc_mid", "mid SOC"),
            ("soc_high", "high SOC (> 31 kWh)")),
    "power": (("draw_kw_pv_stations", "charging at PV stations"),
              ("grid_kw_total", "grid charging")),
    "incentives": (("mean_ride_incentive", "ride requests"),
                   ("mean_charge_incentive", "charge requests")),
    "missed": (("rides_missed_cum", "missed rides (cumulative)"),),
}  # fmt: skip
_ROW_LABELS = {
    "availability": "EVs [count]", "soc": "EVs [count]", "power": "Power [kW]",
    "incentives": "Mean incentive [-]", "missed": "Missed rides [rides]",
}  # fmt: skip


def _figure(nrows: int, ncols: int, *, width: float = 4.4, height: float = 2.5) -> tuple[
        Figure, np.ndarray]:
    fig = Figure(figsize=(max(6.0, width * ncols), height * nrows + 0.6), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(nrows, ncols, squeeze=False, sharex="col", sharey="row")
    return fig, axes


def _smooth(values: np.ndarray, window: int) -> np.ndarray:
    """Centred rolling mean over ``window`` minutes, ignoring nan (display only)."""
    return (pd.Series(values).rolling(window, center=True, min_periods=1).mean()
            .to_numpy(float))  # fmt: skip


def _line(ax: Axes, avg: AveragedSeries, column: str, label: str, color: str | None = None,
          *, smooth: int = 0, **kwargs: Any) -> None:
    mean, low, high = avg.get(column)
    if smooth > 1:
        mean, low, high = (_smooth(a, smooth) for a in (mean, low, high))
    color = color or _COLORS.get(column)
    kwargs.setdefault("lw", 1.3)
    ax.plot(avg.minute, mean, color=color, label=label, **kwargs)
    if np.any(np.isfinite(low)):
        ax.fill_between(avg.minute, low, high, color=color, alpha=0.2, lw=0)


def _time_axis(ax: Axes, minutes: np.ndarray, *, label: bool, max_ticks: int = 7) -> None:
    """The clock axis of :mod:`ridecharge.plots`, with fewer ticks for narrow panels."""
    _clock_axis(ax, minutes, label=label)
    span = max(float(np.max(minutes) - np.min(minutes)), 1.0)
    for step in (5, 15, 30, 60, 120, 180, 240, 360, 720):
        if span / step <= max_ticks:
            break
    ax.xaxis.set_major_locator(MultipleLocator(step))


def _autoscale_from_zero(axes: Iterable[Axes]) -> None:
    """Rescale y to all data of the shared axes, from 0 (after every panel is drawn)."""
    for ax in axes:
        ax.set_autoscaley_on(True)
        ax.relim()
        ax.autoscale_view(scalex=False)
    for ax in axes:
        ax.set_ylim(bottom=0)


def _legend_right(ax: Axes, handles: list[Any] | None = None, labels: list[str] | None = None,
                  *, pad: float = 0.02) -> None:
    """Legend outside the right edge of ``ax`` (never on the data)."""
    if handles is None or labels is None:
        handles, labels = ax.get_legend_handles_labels()
    if handles:
        ax.legend(handles, labels, fontsize="x-small", loc="upper left",
                  bbox_to_anchor=(1.0 + pad, 1.0), borderaxespad=0.0, frameon=False)


def _has(avg: AveragedSeries, column: str) -> bool:
    return column in avg.mean.columns


def _check_not_empty(averaged: Mapping[str, AveragedSeries]) -> None:
    if not averaged:
        raise ValueError("averaged is empty: give at least one configuration.")


def plot_day_panels(averaged: Mapping[str, AveragedSeries], rows: Sequence[str], *,
                    title: str = "") -> Figure:
    """Rows of per-minute panels, one column per configuration (paper Figs. 2-5, 8-9).

    Parameters
    ----------
    averaged : mapping of str to AveragedSeries
        Column title -> averaged series (columns of the contract plus
        :func:`add_derived_columns`).
    rows : sequence of str
        Rows from :data:`DAY_ROWS`: ``availability`` (riding / charging /
        idle [EVs]), ``soc`` (low / mid / high [EVs]), ``power`` (PV total
        shaded, charging at PV stations and grid charging [kW], cumulative
        missed rides on the right axis), ``incentives`` (mean ride and charge
        incentive [-], centred rolling mean over
        :data:`INCENTIVE_SMOOTHING_MINUTES`), ``missed`` (cumulative missed rides).
    title : str
        Figure title.

    Returns
    -------
    Figure

    Raises
    ------
    ValueError
        If ``averaged`` is empty or a row is unknown.
    """
    _check_not_empty(averaged)
    bad = [r for r in rows if r not in DAY_ROWS]
    if bad:
        raise ValueError(f"unknown rows {bad}: choose from {DAY_ROWS}.")
    span = max(float(np.ptp(avg.minute)) if avg.minute.size else 0.0
               for avg in averaged.values())
    # Multi-day windows get wider columns so the "+1d" tick labels do not collide.
    fig, axes = _figure(len(rows), len(averaged), width=4.4 * max(1.0, 0.8 * span / 1440))
    missed_top = 1.0
    twins: dict[tuple[int, int], Axes] = {}
    incentive_values: list[np.ndarray] = []
    last = len(averaged) - 1
    for j, (name, avg) in enumerate(averaged.items()):
        for i, row in enumerate(rows):
            ax = axes[i, j]
            if row == "power" and _has(avg, "pv_kw_total"):
                pv = avg.get("pv_kw_total")[0]
                ax.fill_between(avg.minute, 0.0, pv, color="gold", alpha=0.4, lw=0,
                                label="PV generation")
            for column, label in _ROW_LINES[row]:
                if not _has(avg, column):
                    continue
                if column == "n_charging" and not np.any(avg.get(column)[0] > 0):
                    continue  # the fossil fleet never charges
                smooth = INCENTIVE_SMOOTHING_MINUTES if row == "incentives" else 0
                _line(ax, avg, column, label, ls="--" if column == "grid_kw_total" else "-",
                      smooth=smooth)
                if row == "incentives":
                    incentive_values.append(_smooth(avg.get(column)[0], smooth))
            if row == "power" and _has(avg, "rides_missed_cum"):
                twin = ax.twinx()
                _line(twin, avg, "rides_missed_cum", "missed rides (cumulative, right)")
                mean, _, high = avg.get("rides_missed_cum")
                missed_top = max(missed_top, float(np.nanmax(mean, initial=0.0)),
                                 float(np.nanmax(np.nan_to_num(high), initial=0.0)))
                twins[(i, j)] = twin
                if j == last:
                    twin.set_ylabel("Missed rides [rides]")
                else:
                    twin.tick_params(axis="y", labelright=False, right=False)
            if row == "incentives":
                ax.axhline(0.0, color="black", lw=0.5)
            if i == 0:
                ax.set_title(name, fontsize="medium")
            if j == 0:
                ax.set_ylabel(_ROW_LABELS[row])
            _time_axis(ax, avg.minute, label=i == len(rows) - 1)
    _autoscale_from_zero([axes[i, j] for i, row in enumerate(rows) if row != "incentives"
                          for j in range(len(averaged))])  # fmt: skip
    for twin in twins.values():
        twin.set_ylim(0.0, 1.1 * missed_top)
    if "incentives" in rows:
        # Limits from the mean curves: with few seeds the per-minute bands are very wide.
        finite = np.concatenate([v[np.isfinite(v)] for v in incentive_values] or [np.zeros(1)])
        lo, hi = min(0.0, float(finite.min(initial=0.0))), max(0.0, float(finite.max(initial=0.0)))
        margin = max(0.1 * (hi - lo), 0.05)
        axes[rows.index("incentives"), 0].set_ylim(lo - margin, hi + margin)
    for i in range(len(rows)):
        handles, labels = axes[i, last].get_legend_handles_labels()
        if (i, last) in twins:
            h, lab = twins[(i, last)].get_legend_handles_labels()
            handles, labels = handles + h, labels + lab
        _legend_right(axes[i, last], handles, labels, pad=0.2 if (i, last) in twins else 0.03)
    if title:
        fig.suptitle(title)
    return fig


def plot_stations(averaged: Mapping[str, AveragedSeries], *, title: str = "") -> Figure:
    """PV generation and charging draw per station: rows = stations, columns = configurations.

    Parameters
    ----------
    averaged : mapping of str to AveragedSeries
        With ``pv_kw_<label>`` and ``draw_kw_<label>`` columns [kW].
    title : str

    Returns
    -------
    Figure

    Raises
    ------
    ValueError
        If ``averaged`` is empty or has no station columns.
    """
    _check_not_empty(averaged)
    first = next(iter(averaged.values()))
    labels = station_labels(first.mean)
    if not labels:
        raise ValueError("the averaged series have no station columns (pv_kw_<label> and "
                         "draw_kw_<label>).")  # fmt: skip
    fig, axes = _figure(len(labels), len(averaged), height=2.0)
    for j, (name, avg) in enumerate(averaged.items()):
        for i, label in enumerate(labels):
            ax = axes[i, j]
            pv = avg.get(f"pv_kw_{label}")[0]
            ax.fill_between(avg.minute, 0.0, pv, color="gold", alpha=0.4, lw=0,
                            label="PV generation")
            _line(ax, avg, f"draw_kw_{label}", "charging draw", color="navy")
            if i == 0:
                ax.set_title(name, fontsize="medium")
            if j == 0:
                ax.set_ylabel(f"Area {label} [kW]")
            _time_axis(ax, avg.minute, label=i == len(labels) - 1)
    _autoscale_from_zero(list(axes.flat))
    _legend_right(axes[0, -1])
    if title:
        fig.suptitle(title)
    return fig


def _yerr(summary: pd.DataFrame, column: str) -> np.ndarray:
    """Error-bar lengths (2, n) below / above the means of ``column``.

    From the clipped interval ends ``<column>_low/_high`` of
    :func:`summarize_runs` (asymmetric where a physical bound clipped them),
    else the symmetric half-width; nan (no interval) draws no bar.
    """
    mean = summary[f"{column}_mean"].to_numpy(float)
    if f"{column}_low" in summary and f"{column}_high" in summary:
        below = mean - summary[f"{column}_low"].to_numpy(float)
        above = summary[f"{column}_high"].to_numpy(float) - mean
    else:
        below = above = summary[f"{column}_half_width"].to_numpy(float)
    return np.nan_to_num(np.vstack([below, above]))


def _errorbar(ax: Axes, x: Sequence[float], summary: pd.DataFrame, column: str, label: str,
              **kwargs: Any) -> None:
    mean = summary[f"{column}_mean"].to_numpy(float)
    ax.errorbar(x, mean, yerr=_yerr(summary, column), capsize=3, marker="o", ms=4, lw=1.3,
                label=label, **kwargs)


def plot_versus_willingness(summary: pd.DataFrame, *, title: str = "") -> Figure:
    """Missed rides (a) and final low / high SOC bands (b) versus willingness (paper Fig. 7).

    Parameters
    ----------
    summary : DataFrame
        :func:`summarize_runs` rows with extra columns ``weather`` and
        ``willingness`` (share in [0, 1]); metrics ``rides_missed``,
        ``final_soc_low``, ``final_soc_high``.
    title : str

    Returns
    -------
    Figure

    Raises
    ------
    KeyError
        If a needed column is missing.
    """
    need = ["weather", "willingness", "rides_missed_mean", "final_soc_low_mean",
            "final_soc_high_mean"]  # fmt: skip
    missing = [c for c in need if c not in summary.columns]
    if missing:
        raise KeyError(f"summary lacks the columns {missing}.")
    fig = Figure(figsize=(11.0, 3.8), layout="constrained")
    FigureCanvasAgg(fig)
    ax_m, ax_s = fig.subplots(1, 2, width_ratios=[1.0, 1.8])
    for k, (weather, sub) in enumerate(summary.groupby("weather", sort=False)):
        sub = sub.sort_values("willingness")
        x = 100.0 * sub["willingness"].to_numpy(float)
        name = _WEATHER_NAMES.get(str(weather), str(weather))
        _errorbar(ax_m, x, sub, "rides_missed", name, color=f"C{k}")
        _errorbar(ax_s, x - 1.0, sub, "final_soc_low", f"{name}: low SOC", color=f"C{k}",
                  ls="--")  # fmt: skip
        _errorbar(ax_s, x + 1.0, sub, "final_soc_high", f"{name}: high SOC", color=f"C{k}")
    ax_m.set_xlabel("Willingness to share [%]")
    ax_m.set_ylabel("Missed rides [rides]")
    ax_m.set_title("(a) missed ride requests", fontsize="medium")
    ax_m.set_ylim(bottom=0)
    ax_s.set_xlabel("Willingness to share [%]")
    ax_s.set_ylabel("EVs at the end of the day [count]")
    ax_s.set_title("(b) EVs with low / high final SOC", fontsize="medium")
    ax_s.set_ylim(bottom=0)
    for ax in (ax_m, ax_s):
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize="x-small", ncols=1 if ax is ax_m else 2)
    if title:
        fig.suptitle(title)
    return fig


def plot_fast_charging(averaged: Mapping[str, AveragedSeries], summary: pd.DataFrame, *,
                       title: str = "") -> Figure:
    """Charging power over PV (left) and QoS / PL bars (right) per configuration.

    Parameters
    ----------
    averaged : mapping of str to AveragedSeries
        Label -> averaged series (``pv_kw_total``, ``draw_kw_pv_stations``).
    summary : DataFrame
        :func:`summarize_runs` rows for the same labels (``qos``, ``pl_total``).
    title : str

    Returns
    -------
    Figure

    Raises
    ------
    ValueError
        If ``averaged`` is empty.
    """
    _check_not_empty(averaged)
    fig = Figure(figsize=(11.0, 3.8), layout="constrained")
    FigureCanvasAgg(fig)
    ax_p, ax_b = fig.subplots(1, 2, width_ratios=[1.8, 1.0])
    first = next(iter(averaged.values()))
    ax_p.fill_between(first.minute, 0.0, first.get("pv_kw_total")[0], color="gold", alpha=0.4,
                      lw=0, label="PV generation")  # fmt: skip
    for k, (name, avg) in enumerate(averaged.items()):
        _line(ax_p, avg, "draw_kw_pv_stations", f"{name}: charging at PV stations",
              color=f"C{k}")  # fmt: skip
    ax_p.set_ylabel("Power [kW]")
    ax_p.set_ylim(bottom=0)
    ax_p.legend(fontsize="x-small", loc="upper right")
    _time_axis(ax_p, first.minute, label=True, max_ticks=10)
    labels = list(summary["label"])
    width = 0.8 / max(len(labels), 1)
    qos_err, pl_err = _yerr(summary, "qos"), _yerr(summary, "pl_total")
    for k, row in enumerate(summary.itertuples(index=False)):
        means = [row.qos_mean, row.pl_total_mean]
        yerr = np.column_stack([qos_err[:, k], pl_err[:, k]])
        ax_b.bar(np.arange(2) + (k - (len(labels) - 1) / 2) * width, means, width,
                 yerr=yerr, capsize=3, color=f"C{k}", label=row.label)  # fmt: skip
    ax_b.set_xticks([0, 1], ["QoS", "PL"])
    ax_b.set_ylabel("[%]")
    ax_b.set_ylim(0, 105)
    ax_b.grid(True, axis="y", alpha=0.3)
    ax_b.legend(fontsize="x-small", loc="upper right")
    if title:
        fig.suptitle(title)
    return fig


def plot_match(summary: pd.DataFrame, x: str, *, reference: str = "fossil fleet",
               title: str = "") -> Figure:
    """QoS versus a sweep axis, one line per case, against a reference configuration.

    Parameters
    ----------
    summary : DataFrame
        :func:`summarize_runs` rows with extra columns ``case``, ``x`` (the
        sweep value: EVs or a share in [0, 1]) and ``reference`` (bool).
        Reference rows are drawn as horizontal lines with their interval.
    x : {"n_evs", "willingness"}
        The sweep axis (labels the x axis; willingness is shown in %).
    reference : str
        Label of the main reference row (drawn black).
    title : str

    Returns
    -------
    Figure

    Raises
    ------
    KeyError
        If a needed column is missing.
    """
    need = ["case", "x", "reference", "label", "qos_mean", "qos_half_width"]
    missing = [c for c in need if c not in summary.columns]
    if missing:
        raise KeyError(f"summary lacks the columns {missing}.")
    fig = Figure(figsize=(7.5, 4.0), layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.subplots()
    scale = 100.0 if x == "willingness" else 1.0
    swept = summary[~summary["reference"].astype(bool)]
    for k, (case, sub) in enumerate(swept.groupby("case", sort=False)):
        sub = sub.sort_values("x")
        names = {"bau": "BAU", "case1": "case 1", "case2": "case 2"}
        _errorbar(ax, scale * sub["x"].to_numpy(float), sub, "qos",
                  names.get(str(case), str(case)), color=f"C{k}")  # fmt: skip
    for k, row in enumerate(summary[summary["reference"].astype(bool)].to_dict("records")):
        color = "black" if row["label"] == reference else f"C{k + 5}"
        mean, half = row["qos_mean"], row["qos_half_width"]
        ax.axhline(mean, color=color, lw=1.2, ls="--", label=row["label"])
        low = row.get("qos_low", mean - half)
        high = row.get("qos_high", mean + half)
        if math.isfinite(low) and math.isfinite(high):
            ax.axhspan(low, high, color=color, alpha=0.12, lw=0)
    ax.set_xlabel("Fleet size [EVs]" if x == "n_evs" else "Willingness to share [%]")
    ax.set_ylabel("QoS [%]")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize="small", loc="lower right")
    if title:
        ax.set_title(title)
    return fig
