"""The catalogue of the paper's figures: what each draws, from which configurations.

A :class:`FigureSpec` names the configurations (:class:`FigureConfig`, one
column or line each), what to draw (``kind``, :data:`FIGURE_KINDS`), the
caption and the published values to set beside ours; :func:`default_figures`
builds the paper's list (:data:`FIGURES`, see :mod:`ridecharge.analysis.figures`
for the table of names) with adjustable sweep grids, and
:func:`select_figures` picks figures by name. Running and drawing them is
:mod:`ridecharge.analysis.figures`, which re-exports these names.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from ridecharge.analysis.figure_plots import _WEATHER_NAMES, DAY_ROWS, INCENTIVE_SMOOTHING_MINUTES
from ridecharge.analysis.sweep import RunSpec, make_grid

__all__ = [
    "FIGURES",
    "FIGURE_KINDS",
    "FigureConfig",
    "FigureSpec",
    "default_figures",
    "select_figures",
]

#: What a figure draws: per-minute panels (rows x configurations), PV vs draw
#: per station, metrics versus willingness, the fast-charging comparison, or a
#: QoS sweep against a reference configuration (fleet size, willingness).
FIGURE_KINDS: tuple[str, ...] = ("day", "stations", "versus_willingness", "fast_charging",
                                 "match")  # fmt: skip
_WEATHERS = ("sunny", "cloudy_am", "cloudy_pm")
_LONG_END = 2880  # 06:00 day 0 to 24:00 day 1 = the paper's 42 h


@dataclass(frozen=True)
class FigureConfig:
    """One configuration of a figure (a column, a line or a point).

    Parameters
    ----------
    label : str
        Name in the figure and the table, unique within the figure.
    case : {"bau", "fossil", "case1", "case2"}
        Simulation case.
    weather : {"sunny", "cloudy_am", "cloudy_pm"}
        PV preset.
    willingness : float
        Share of riders willing to share (case 2 only), in [0, 1].
    n_evs : int
        Fleet size [EVs].
    overrides : tuple of (str, value) pairs
        Scenario overrides (``(("end_minute", 2880),)``), as in
        :class:`ridecharge.analysis.sweep.RunSpec`.
    reference : bool
        Only in the table and as a reference line, not a panel column.

    Raises
    ------
    ValueError
        On an empty label or a willingness outside [0, 1].
    """

    label: str
    case: str
    weather: str = "sunny"
    willingness: float = 0.0
    n_evs: int = 100
    overrides: tuple[tuple[str, Any], ...] = ()
    reference: bool = False

    def __post_init__(self) -> None:
        if not isinstance(self.label, str) or not self.label.strip():
            raise ValueError(f"FigureConfig.label = {self.label!r} is invalid: give a name.")
        w = float(self.willingness)
        if not 0.0 <= w <= 1.0:
            raise ValueError(f"FigureConfig.willingness = {self.willingness!r} is invalid: a "
                             "share in [0, 1].")  # fmt: skip
        object.__setattr__(self, "willingness", round(w, 9))
        items = self.overrides.items() if isinstance(self.overrides, Mapping) else self.overrides
        object.__setattr__(self, "overrides", tuple(sorted((str(k), v) for k, v in items)))

    def specs(self, n_seeds: int, *, base_seed: int = 0, fixed: Mapping[str, Any] | None = None,
              demand: str | None = None, demand_date: str | None = None) -> list[RunSpec]:
        """The runs of this configuration: ``n_seeds`` replicates.

        ``fixed`` overrides are applied after (and win over) :attr:`overrides`.
        """
        merged = {**dict(self.overrides), **dict(fixed or {})}
        return make_grid(self.case, self.weather, self.willingness, self.n_evs, seeds=n_seeds,
                         base_seed=base_seed, fixed=merged, demand=demand,
                         demand_date=demand_date)  # fmt: skip


@dataclass(frozen=True)
class FigureSpec:
    """One figure: configurations, what to draw, caption and published values.

    Parameters
    ----------
    name : str
        File stem and ``--only`` name.
    title : str
        Heading of the figure and the report section.
    caption : str
        What the figure shows.
    reference : str
        Where it is in the paper.
    kind : {"day", "stations", "versus_willingness", "fast_charging", "match"}
        Drawing function (see :data:`FIGURE_KINDS`).
    configs : tuple of FigureConfig
        Configurations, labels distinct.
    rows : tuple of str
        Rows of a ``"day"`` figure (see :data:`DAY_ROWS`).
    x : str
        Sweep axis of a ``"match"`` figure: ``"n_evs"`` or ``"willingness"``.
    published : tuple of str
        The paper's numbers for this figure (real TLC data).

    Raises
    ------
    ValueError
        On an unknown kind, row or axis, duplicate labels or no configuration.
    """

    name: str
    title: str
    caption: str
    reference: str
    kind: str
    configs: tuple[FigureConfig, ...]
    rows: tuple[str, ...] = ()
    x: str = ""
    published: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if self.kind not in FIGURE_KINDS:
            raise ValueError(f"FigureSpec.kind = {self.kind!r} is invalid: choose one of "
                             f"{FIGURE_KINDS}.")  # fmt: skip
        object.__setattr__(self, "configs", tuple(self.configs))
        if not self.configs:
            raise ValueError(f"FigureSpec {self.name!r} has no configurations: give at least one.")
        labels = [c.label for c in self.configs]
        if len(set(labels)) != len(labels):
            raise ValueError(f"FigureSpec {self.name!r} has duplicate config labels {labels}.")
        bad = [r for r in self.rows if r not in DAY_ROWS]
        if bad:
            raise ValueError(f"FigureSpec.rows has unknown rows {bad}: choose from {DAY_ROWS}.")
        if self.kind == "day" and not self.rows:
            raise ValueError(f"FigureSpec {self.name!r}: a 'day' figure needs rows.")
        if self.kind == "match" and self.x not in ("n_evs", "willingness"):
            raise ValueError(f"FigureSpec.x = {self.x!r} is invalid for a 'match' figure: "
                             "choose 'n_evs' or 'willingness'.")  # fmt: skip

    @property
    def needs_series(self) -> bool:
        """Whether the figure draws per-minute series (else only run metrics)."""
        return self.kind in ("day", "stations", "fast_charging")


def _day_caption(what: str) -> str:
    return (f"{what} Rows: EV availability (riding / charging / idle), SOC bands (low < 6 kWh, "
            "high > 31 kWh), PV generation vs charging power summed over the stations with the "
            "cumulative missed rides (right axis), and the mean incentive of assigned ride and "
            f"charge requests ({INCENTIVE_SMOOTHING_MINUTES}-min rolling mean). Lines: mean over seeds; shading: the band given in the report "
            "notes. Initial SOC uniform in [6, 50] kWh.")  # fmt: skip


def default_figures(
    *,
    fleet_sizes: Sequence[int] = tuple(range(100, 151, 5)),
    willingness_grid: Sequence[float] = (0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0),
    versus_willingness: Sequence[float] = (0.0, 0.25, 0.5, 0.75, 1.0),
) -> tuple[FigureSpec, ...]:
    """The figure list of the paper (see the module docstring), with sweep grids.

    Parameters
    ----------
    fleet_sizes : sequence of int
        Fleet sizes of ``fleet_size`` [EVs] (default 100..150 step 5).
    willingness_grid : sequence of float
        Willingness values of ``willingness_match`` (default 0..1 step 0.1).
    versus_willingness : sequence of float
        Willingness values of ``willingness`` (paper: 25/50/75/100 %, plus 0).

    Returns
    -------
    tuple of FigureSpec
    """
    weathers = [(w, _WEATHER_NAMES[w]) for w in _WEATHERS]
    day_rows = ("availability", "soc", "power", "incentives")
    long = (("end_minute", _LONG_END),)
    night = (("end_minute", _LONG_END), ("charging__night_grid_charging", True))
    fossil_ref = FigureConfig("fossil fleet", "fossil", reference=True)
    return (
        FigureSpec(
            "fossil", "Fossil-fuel fleet",
            "Availability of fossil-fuel vehicles during the day (riding / idle) and the "
            "cumulative number of missed ride requests; 100 vehicles without energy limits.",
            "paper Fig. fig:fossil_fuel", "day",
            (FigureConfig("fossil fleet", "fossil"),), rows=("availability", "missed"),
            published=("QoS 99.8 %, 4 missed rides (Discussion).",),
        ),
        FigureSpec(
            "bau", "Business as usual: random vs full initial SOC",
            "Business-as-usual case (rides only; an EV below 6 kWh charges from the grid where "
            "it is). Columns: initial SOC uniform in [6, 50] kWh (a) and all EVs full at 06:00 "
            "(b). Rows: availability, SOC bands, charging power (grid) with the cumulative "
            "missed rides.",
            "paper Fig. fig:NoChargeReq", "day",
            (FigureConfig("(a) random initial SOC", "bau"),
             FigureConfig("(b) full initial SOC", "bau",
                          overrides=(("fleet__initial_soc", "full"),))),
            rows=("availability", "soc", "power"),
            published=("QoS 94.5 % (random initial SOC, Table 2 caption); charging peak "
                       "13:00-17:00 with random, from 20:00 with full initial SOC; most missed "
                       "rides 18:00-20:00.",),
        ),
        FigureSpec(
            "case1", "Case 1: renewable-based charging, three weathers",
            _day_caption("Case 1 (ride and charge requests, bargaining) for a sunny day, a "
                         "cloudy morning and a cloudy afternoon."),
            "paper Fig. fig:Bilevel", "day",
            tuple(FigureConfig(name, "case1", w) for w, name in weathers), rows=day_rows,
            published=("QoS 94.8 / 93.6 / 93.9 %, PL 36.7 / 19.8 / 24.3 % (sunny / cloudy "
                       "morning / cloudy afternoon, Table 2).",),
        ),
        FigureSpec(
            "case1_stations", "Case 1: PV vs charging per station",
            "PV generation (shaded) and charging draw per charging facility (areas 3, 5, 8 and "
            "9), case 1, three weathers; mean over seeds with band.",
            "paper Fig. fig:Bilevel_power4sation", "stations",
            tuple(FigureConfig(name, "case1", w) for w, name in weathers),
        ),
        FigureSpec(
            "case2_75", "Case 2 at 75 % willingness, three weathers",
            _day_caption("Case 2 (case 1 with ride-sharing), 75 % of the riders willing to "
                         "share, for three weathers."),
            "paper Fig. fig:75", "day",
            tuple(FigureConfig(name, "case2", w, 0.75) for w, name in weathers), rows=day_rows,
            published=("QoS 98.9 / 99.6 / 98.1 %, PL 41.7 / 21.6 / 26.2 % (sunny / cloudy "
                       "morning / cloudy afternoon, Table 2).",),
        ),
        FigureSpec(
            "case2_75_stations", "Case 2 at 75 % willingness: PV vs charging per station",
            "PV generation (shaded) and charging draw per charging facility, case 2 at 75 % "
            "willingness, three weathers (the paper shows this only for case 1).",
            "counterpart of paper Fig. fig:Bilevel_power4sation", "stations",
            tuple(FigureConfig(name, "case2", w, 0.75) for w, name in weathers),
        ),
        FigureSpec(
            "willingness", "Missed rides and final SOC versus willingness to share",
            "Case 2: total missed ride requests during the day (a) and EVs with low (< 6 kWh) "
            "and high (> 31 kWh) SOC at the end of the day (b) versus the riders' willingness "
            "to share, three weathers; mean over seeds with the 95 % Student-t interval.",
            "paper Fig. fig:rideSharing_will", "versus_willingness",
            tuple(FigureConfig(f"{name}, {100 * s:g} %", "case2", w, s)
                  for w, name in weathers for s in versus_willingness),
            published=("Sunny: 59 missed rides at 50 %, 2 at 100 %; more EVs end the day with "
                       "high SOC as willingness grows.",),
        ),
        FigureSpec(
            "long_case1", "Case 1 over 42 hours, without and with night charging",
            _day_caption("Case 1, sunny, over 42 h (06:00 of day 0 to 24:00 of day 1), without "
                         "(left) and with (right) grid charging at night (idle EVs below 31 kWh "
                         "charge to full between 00:00 and 04:00). BAU over 42 h is in the "
                         "table only."),
            "paper Fig. fig:long_run_sharing0", "day",
            (FigureConfig("without night charging", "case1", overrides=long),
             FigureConfig("with night charging", "case1", overrides=night),
             FigureConfig("BAU, 42 h", "bau", overrides=long, reference=True)),
            rows=day_rows,
            published=("5 156 ride requests over 42 h (2 676 on day 2); BAU misses 450; night "
                       "charging improves the QoS significantly.",),
        ),
        FigureSpec(
            "long_case2_75", "Case 2 at 75 % over 42 hours, without and with night charging",
            _day_caption("Case 2 at 75 % willingness, sunny, over 42 h, without (left) and with "
                         "(right) grid charging at night. BAU over 42 h is in the table only."),
            "paper Fig. fig:long_run_sharing75", "day",
            (FigureConfig("without night charging", "case2", willingness=0.75, overrides=long),
             FigureConfig("with night charging", "case2", willingness=0.75, overrides=night),
             FigureConfig("BAU, 42 h", "bau", overrides=long, reference=True)),
            rows=day_rows,
            published=("BAU misses 450 of 5 156 rides over 42 h.",),
        ),
        FigureSpec(
            "fast_charging", "Fast charging (1.15 kWh/min), case 1, sunny",
            "Case 1 on a sunny day with level-2 chargers (0.2 kWh/min, 12 kW) and with DC fast "
            "chargers (1.15 kWh/min, 69 kW): charging power at the PV stations over the PV "
            "generation (left) and QoS and PL with 95 % Student-t intervals (right).",
            "paper, Discussion: fast charging", "fast_charging",
            (FigureConfig("level 2 (0.2 kWh/min)", "case1"),
             FigureConfig("fast (1.15 kWh/min)", "case1",
                          overrides=(("charging__fast_charging", True),))),
            published=("Case 1 sunny with fast charging: QoS 99.8 %, PL 37.4 % (level 2: "
                       "94.8 %, 36.7 %).",),
        ),
        FigureSpec(
            "fleet_size", "Fleet size needed to match the fossil fleet",
            "QoS of BAU and case 1 (sunny) versus the number of EVs, against the fossil fleet "
            "of 100 vehicles (line and band); mean over seeds with 95 % Student-t intervals.",
            "paper, Discussion: fleet size", "match",
            (*(FigureConfig(f"{label}, {n} EVs", case, n_evs=int(n))
               for case, label in (("bau", "BAU"), ("case1", "case 1")) for n in fleet_sizes),
             fossil_ref),
            x="n_evs",
            published=("35 additional EVs (135) would match the fossil fleet's 4 missed "
                       "rides.",),
        ),
        FigureSpec(
            "willingness_match", "Willingness to share needed to match the fossil fleet",
            "QoS of case 2 (sunny) versus the riders' willingness to share, against the fossil "
            "fleet (line and band) and case 1; mean over seeds with 95 % Student-t intervals.",
            "paper, Discussion: willingness", "match",
            (*(FigureConfig(f"case 2, {100 * s:g} %", "case2", willingness=float(s))
               for s in willingness_grid),
             FigureConfig("case 1", "case1", reference=True), fossil_ref),
            x="willingness",
            published=("A willingness above 90 % would match the fossil fleet.",),
        ),
    )  # fmt: skip


#: The paper's figures with the default sweep grids (:func:`default_figures`).
FIGURES: tuple[FigureSpec, ...] = default_figures()


def select_figures(only: str | Iterable[str] | None = None,
                   figures: Sequence[FigureSpec] = FIGURES) -> tuple[FigureSpec, ...]:
    """Figures by name (``"case1,bau"`` or a list), in the catalogue's order.

    Raises
    ------
    ValueError
        On an unknown name (the message lists the valid ones) or an empty list.
    """
    if only is None:
        return tuple(figures)
    names = [n.strip() for n in (only.split(",") if isinstance(only, str) else only)]
    names = [n for n in names if n]
    valid = [f.name for f in figures]
    unknown = [n for n in names if n not in valid]
    if unknown:
        raise ValueError(f"unknown figure(s) {unknown}: choose from {', '.join(valid)}.")
    if not names:
        raise ValueError(f"no figure selected: choose from {', '.join(valid)}.")
    return tuple(f for f in figures if f.name in names)
