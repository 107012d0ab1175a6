"""The outputs of one simulated run: :class:`SimulationResult` (re-exported by
:mod:`ridecharge.simulation`, where it is documented with the simulation)."""

from __future__ import annotations

import html
import math
from dataclasses import dataclass, field
from typing import Any

import pandas as pd

from ridecharge.metrics import Metrics
from ridecharge.scenario import Scenario

__all__ = ["RIDE_COLUMNS", "SimulationResult"]

#: Columns of the per-ride table.
RIDE_COLUMNS: tuple[str, ...] = (
    "ride", "minute", "origin", "destination", "willing", "bid", "served", "ev",
    "assigned_minute", "incentive", "shared", "declines",
)  # fmt: skip


def _clock(minute: int) -> str:
    """``HH:MM`` of an absolute minute, with ``+Nd`` past day 0."""
    day, rest = divmod(int(minute), 1440)
    text = f"{rest // 60:02d}:{rest % 60:02d}"
    return f"{text} (+{day}d)" if day else text


def _percent(value: float) -> str:
    return f"{100.0 * value:.1f} %" if math.isfinite(value) else "n/a"


@dataclass(frozen=True)
class SimulationResult:
    """Outputs of one simulated run.

    Attributes
    ----------
    scenario : Scenario
        The scenario that was run.
    series : DataFrame
        One row per minute; columns :data:`ridecharge.metrics.SERIES_COLUMNS`
        then ``pv_kw_<label>``, ``draw_kw_<label>`` per station.
    slots : DataFrame
        One row per solved slot; columns :data:`ridecharge.metrics.SLOT_COLUMNS`.
    rides : DataFrame
        One row per ride request; columns :data:`RIDE_COLUMNS` (``ev`` is -1
        and ``assigned_minute`` -1 for missed rides; ``shared`` marks a rider
        picked up by an EV already carrying riders).
    metrics : Metrics
        QoS, PL, energies, final SOC bands, slot statistics.
    request_counts : dict
        Ride requests ``read`` (in the demand given), ``in_window`` (inside
        ``[start_minute, end_minute)``) and ``simulated`` (in the minutes
        simulated so far).
    """

    scenario: Scenario
    series: pd.DataFrame
    slots: pd.DataFrame
    rides: pd.DataFrame
    metrics: Metrics
    request_counts: dict[str, int] = field(default_factory=dict)

    def summary(self) -> dict[str, Any]:
        """JSON-able summary: the scenario's headline settings and the metrics."""
        s = self.scenario
        head = {
            "case": s.case,
            "weather": s.weather_label,
            "willingness": s.willingness,
            "seed": s.seed,
            "n_evs": s.fleet.n_evs,
            "start_minute": s.start_minute,
            "end_minute": s.end_minute,
            "fast_charging": s.charging.fast_charging,
        }
        return {**head, "requests": dict(self.request_counts), **self.metrics.to_dict()}

    def _headline(self) -> list[tuple[str, str]]:
        """(label, value) rows shared by :meth:`__repr__` and :meth:`_repr_html_`."""
        s = self.scenario
        m = self.metrics
        simulated = self.request_counts.get("simulated", m.ride_requests)
        return [
            ("case", f"{s.case} ({s.weather_label}, willingness {s.willingness:g}, "
                     f"seed {s.seed})"),
            ("window", f"{_clock(s.start_minute)}-{_clock(s.end_minute)} "
                       f"({len(self.series)} of {s.end_minute - s.start_minute} min simulated)"),
            ("fleet", f"{s.fleet.n_evs} EVs"),
            ("QoS", f"{_percent(m.qos)} ({m.rides_served} of {m.ride_requests} rides served)"),
            ("PL", f"{_percent(m.pl_total)} on totals, {_percent(m.pl_per_station)} per "
                   "station and minute"),
            ("slots certified", f"{m.slots_certified} of {m.slots_total}"
                                f" (cycled {m.slots_cycled}, at maxiter {m.slots_maxiter})"),
            ("requests", f"{self.request_counts.get('read', simulated)} read, "
                         f"{self.request_counts.get('in_window', simulated)} in the window, "
                         f"{simulated} simulated"),
            ("energy", f"{m.energy_pv_kwh:.1f} kWh PV, {m.energy_grid_kwh:.1f} kWh grid"),
        ]

    def __repr__(self) -> str:
        """One line per headline figure (the DataFrames are not printed)."""
        body = "".join(f"\n  {k}: {v}" for k, v in self._headline())
        return f"SimulationResult({body}\n)"

    def _repr_html_(self) -> str:
        """A compact HTML table for notebooks (case, window, fleet, QoS, PL, slots, counts)."""
        body = "".join(
            f"<tr><th style='text-align:left'>{html.escape(k)}</th>"
            f"<td style='text-align:left'>{html.escape(v)}</td></tr>"
            for k, v in self._headline())
        return f"<table><caption>SimulationResult</caption>{body}</table>"
