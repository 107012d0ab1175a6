"""The nested parameter groups of a scenario: fleet, charging, stations, incentives, inputs.

Each group is a frozen dataclass validated in ``__post_init__`` (the message
names the field as ``Scenario.<group>.<field>``), with the authors' values
as defaults (SPEC "The case study"):

- :class:`FleetParams` -- fleet size, battery, driving energy, thresholds,
  radii, seats, initial state of charge (SOC);
- :class:`ChargingParams` -- level-2 charger, fast-charging option, the
  "within 5 min of finishing" window of the surplus rule, grid charging;
- :class:`StationParams` -- PV-powered charging facilities (areas, number of
  25 kW stations) and the 25 kW charge-request unit;
- :class:`IncentiveSchedule` -- the authors' ten 108-minute blocks of
  ``c_RER``, bid bounds ``h_lo``/``h_hi``, ``alpha`` and ``beta``, their
  night values, incentive bounds ``r``/``l`` and the ``b_min``/``b_max``
  sampling ranges;
- :class:`InputParams` -- where the demand and the PV profile come from.

:data:`PARAMETER_GROUPS` maps the :class:`~ridecharge.scenario.Scenario`
field of each group (and its TOML table) to its class.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from gnep.exceptions import InvalidInputError
from ridecharge.scenario._checks import (
    _as_bool,
    _as_choice,
    _as_float,
    _as_float_tuple,
    _as_int,
    _as_int_tuple,
    _fail,
)
from ridecharge.scenario.choices import INITIAL_SOC, SAMPLING

__all__ = [
    "PARAMETER_GROUPS",
    "ChargingParams",
    "FleetParams",
    "IncentiveSchedule",
    "InputParams",
    "StationParams",
]


@dataclass(frozen=True)
class FleetParams:
    """Fleet of EVs: size, battery, driving, thresholds, radii, initial SOC.

    Parameters
    ----------
    n_evs : int
        Number of EVs (paper: 100).
    battery_kwh : float
        Battery capacity [kWh] (paper: 50).
    drive_kwh_per_min : float
        Energy used per driving minute [kWh/min] (paper: 0.1), the 5 fixed
        minutes of a trip included.
    low_soc_kwh : float
        Low threshold [kWh] (authors' code: 6): minimum SOC to take a ride,
        BAU grid-charging trigger, "low" SOC band (strictly below).
    high_soc_kwh : float
        High threshold [kWh] (authors' code: 31): "high" SOC band (strictly
        above) and night-charging trigger.
    charge_request_max_soc_fraction : float
        An EV may accept a charge request only with SOC <= this fraction of
        the capacity (paper: 2/3).
    pickup_radius_hops : int
        Maximum hop distance EV -> pickup for a ride (paper: 2).
    station_radius_hops : int
        Maximum hop distance EV -> station for a charge request (paper: 1).
    seats : int
        Passenger seats per EV (paper: 4).
    trip_fixed_minutes : int
        Fixed minutes per trip for pickup/drop-off inside an area [min]
        (paper: 5), applied once per trip.
    charge_trip_fixed_minutes : int
        Fixed minutes at the end of a charge trip, before charging starts
        [min] (5 in every preset: the paper's "every trip", as the authors'
        code does); their driving energy is drawn and an EV accepts a charge
        request only with the energy for the edges and these minutes.
    initial_soc : {"uniform", "full"}
        Uniform in ``[initial_soc_min_kwh, battery_kwh]`` or all full.
    initial_soc_min_kwh : float
        Lower end of the uniform initial SOC [kWh] (paper: 6, i.e. ~10 %).
    """

    n_evs: int = 100
    battery_kwh: float = 50.0
    drive_kwh_per_min: float = 0.1
    low_soc_kwh: float = 6.0
    high_soc_kwh: float = 31.0
    charge_request_max_soc_fraction: float = 2.0 / 3.0
    pickup_radius_hops: int = 2
    station_radius_hops: int = 1
    seats: int = 4
    trip_fixed_minutes: int = 5
    charge_trip_fixed_minutes: int = 5
    initial_soc: str = "uniform"
    initial_soc_min_kwh: float = 6.0

    def __post_init__(self) -> None:
        o = "Scenario.fleet"
        if _as_int(self, "n_evs", o) < 0:
            _fail(f"{o}.n_evs", self.n_evs, "the fleet size must be >= 0 (paper: 100).")
        if _as_float(self, "battery_kwh", o) <= 0:
            _fail(f"{o}.battery_kwh", self.battery_kwh, "the capacity must be > 0 kWh.")
        if _as_float(self, "drive_kwh_per_min", o) < 0:
            _fail(f"{o}.drive_kwh_per_min", self.drive_kwh_per_min, "must be >= 0 kWh/min.")
        low = _as_float(self, "low_soc_kwh", o)
        high = _as_float(self, "high_soc_kwh", o)
        if not 0 <= low <= high <= self.battery_kwh:
            _fail(
                f"{o}.low_soc_kwh/high_soc_kwh",
                (low, high),
                f"thresholds must satisfy 0 <= low <= high <= battery_kwh ({self.battery_kwh}).",
            )
        frac = _as_float(self, "charge_request_max_soc_fraction", o)
        if not 0 <= frac <= 1:
            _fail(f"{o}.charge_request_max_soc_fraction", frac, "must lie in [0, 1].")
        for name in ("pickup_radius_hops", "station_radius_hops", "trip_fixed_minutes",
                     "charge_trip_fixed_minutes"):
            if _as_int(self, name, o) < 0:
                _fail(f"{o}.{name}", getattr(self, name), "must be >= 0.")
        if _as_int(self, "seats", o) < 1:
            _fail(f"{o}.seats", self.seats, "an EV needs at least one seat.")
        _as_choice(self, "initial_soc", o, INITIAL_SOC)
        soc_min = _as_float(self, "initial_soc_min_kwh", o)
        if not 0 <= soc_min <= self.battery_kwh:
            _fail(f"{o}.initial_soc_min_kwh", soc_min, "must lie in [0, battery_kwh].")


@dataclass(frozen=True)
class ChargingParams:
    """Chargers, fast charging, grid charging.

    Parameters
    ----------
    charge_kwh_per_min : float
        Level-2 charge per minute [kWh/min] (paper: 0.2).
    charger_kw : float
        Level-2 charger power [kW] used by the surplus rule and ``L_s``
        (paper: 12).
    fast_charging : bool
        Use ``fast_charge_kwh_per_min`` and ``fast_charger_kw`` instead.
    fast_charge_kwh_per_min : float
        Fast charge per minute [kWh/min] (paper: 1.15).
    fast_charger_kw : float
        Fast charger power [kW] (1.15 kWh/min = 69 kW).
    finishing_window_minutes : float
        EVs within this many minutes of full are left out of the surplus rule
        [min] (paper: 5).
    grid_charge_when_low : bool or None
        Idle EVs below the low threshold charge from the grid where they are.
        ``None``: the case default (True for ``bau`` only).
    night_grid_charging : bool
        Idle EVs below the high threshold charge from the grid between
        ``night_start_minute`` and ``night_end_minute`` (minute of day).
    night_start_minute, night_end_minute : int
        Night-charging window, minutes of the day [min] (paper: 0..240).
    """

    charge_kwh_per_min: float = 0.2
    charger_kw: float = 12.0
    fast_charging: bool = False
    fast_charge_kwh_per_min: float = 1.15
    fast_charger_kw: float = 69.0
    finishing_window_minutes: float = 5.0
    grid_charge_when_low: bool | None = None
    night_grid_charging: bool = False
    night_start_minute: int = 0
    night_end_minute: int = 240

    def __post_init__(self) -> None:
        o = "Scenario.charging"
        for name in (
            "charge_kwh_per_min",
            "charger_kw",
            "fast_charge_kwh_per_min",
            "fast_charger_kw",
        ):
            if _as_float(self, name, o) <= 0:
                _fail(f"{o}.{name}", getattr(self, name), "must be > 0.")
        if _as_float(self, "finishing_window_minutes", o) < 0:
            _fail(f"{o}.finishing_window_minutes", self.finishing_window_minutes, "must be >= 0.")
        _as_bool(self, "fast_charging", o)
        _as_bool(self, "night_grid_charging", o)
        if self.grid_charge_when_low is not None:
            _as_bool(self, "grid_charge_when_low", o)
        start = _as_int(self, "night_start_minute", o)
        end = _as_int(self, "night_end_minute", o)
        if not 0 <= start <= end <= 1440:
            _fail(f"{o}.night_start_minute/night_end_minute", (start, end),
                  "need 0 <= start <= end <= 1440 (minutes of the day).")

    @property
    def rate_kwh_per_min(self) -> float:
        """Effective charge per minute [kWh/min] (fast or level 2)."""
        return self.fast_charge_kwh_per_min if self.fast_charging else self.charge_kwh_per_min

    @property
    def power_kw(self) -> float:
        """Effective charger power [kW] for the surplus rule and ``L_s``."""
        return self.fast_charger_kw if self.fast_charging else self.charger_kw


@dataclass(frozen=True)
class StationParams:
    """PV-powered charging facilities.

    Parameters
    ----------
    areas : tuple of int
        Area index (0-based) of each facility (paper areas 3, 5, 8, 9).
    n_stations : tuple of int
        Number of 25 kW-peak stations per facility (paper: 12, 19, 6, 2).
    station_peak_kw : float
        PV peak per station [kW] (paper: 25); facility peak
        ``P_peak,s = n_stations[s] * station_peak_kw``.
    request_unit_kw : float
        Surplus per charge request [kW] (paper: 25).
    """

    areas: tuple[int, ...] = (2, 4, 7, 8)
    n_stations: tuple[int, ...] = (12, 19, 6, 2)
    station_peak_kw: float = 25.0
    request_unit_kw: float = 25.0

    def __post_init__(self) -> None:
        o = "Scenario.stations"
        areas = _as_int_tuple(self, "areas", o)
        counts = _as_int_tuple(self, "n_stations", o)
        if len(areas) != len(counts):
            _fail(f"{o}.n_stations", counts, f"need one count per area ({len(areas)} areas).")
        if len(set(areas)) != len(areas) or any(a < 0 for a in areas):
            _fail(f"{o}.areas", areas, "areas must be distinct non-negative indices.")
        if any(c < 0 for c in counts):
            _fail(f"{o}.n_stations", counts, "counts must be >= 0.")
        if _as_float(self, "station_peak_kw", o) < 0:
            _fail(f"{o}.station_peak_kw", self.station_peak_kw, "must be >= 0 kW.")
        if _as_float(self, "request_unit_kw", o) <= 0:
            _fail(f"{o}.request_unit_kw", self.request_unit_kw, "must be > 0 kW.")

    @property
    def peak_kw(self) -> tuple[float, ...]:
        """PV peak per facility [kW]."""
        return tuple(c * self.station_peak_kw for c in self.n_stations)


@dataclass(frozen=True)
class IncentiveSchedule:
    """Authors' incentive parameters: day blocks, night values, bounds.

    The day ``[day_start_minute, day_end_minute)`` (minutes of the day) is cut
    into ``len(c_rer)`` equal blocks (paper: 10 blocks of 108 min from 06:00);
    other minutes use the ``*_night`` values.

    Parameters
    ----------
    c_rer : tuple of float
        Price of unused PV per block (``L_s = c_RER (P_ref,s - v_ch,s p_ch)``).
    h_lo, h_hi : tuple of float
        Rider bid ``h_j ~ U(h_lo, h_hi)`` per block.
    alpha, beta : tuple of float
        Weights in ``w_ij = h_j - alpha a_ij + beta b_i`` per block.
    c_rer_night, h_lo_night, h_hi_night, alpha_night, beta_night : float
        Night values.
    ride_min, ride_max : float
        Ride incentive bounds ``r_min``, ``r_max``.
    charge_min, charge_max : float
        Charge incentive bounds ``l_min``, ``l_max``.
    b_min_low, b_min_high, b_max_low, b_max_high : float
        Per-minute, per-station ``b_min,s ~ U(b_min_low, b_min_high)`` and
        ``b_max,s ~ U(b_max_low, b_max_high)``.
    day_start_minute, day_end_minute : int
        Day window of the blocks [minute of day].
    """

    c_rer: tuple[float, ...] = (1e-5, 1e-4, 1e-3, 0.1, 0.1, 1e-3, 5e-4, 1e-4, 1e-5, 1e-6)
    h_lo: tuple[float, ...] = (0.0, 0.0, 0.09, 0.35, 0.55, 0.55, 0.35, 0.04, 0.0, 0.0)
    h_hi: tuple[float, ...] = (1e-5, 1e-3, 0.1, 0.5, 0.75, 0.75, 0.5, 0.05, 1e-5, 1e-6)
    alpha: tuple[float, ...] = (0.0, 0.0, 0.01, 0.05, 0.1, 0.1, 0.1, 0.05, 0.0, 0.0)
    beta: tuple[float, ...] = (0.0, 0.1, 0.1, 0.1, 0.08, 0.05, 0.01, 0.0, 0.0, 0.0)
    c_rer_night: float = 1e-5
    h_lo_night: float = 0.0
    h_hi_night: float = 1e-5
    alpha_night: float = 0.0
    beta_night: float = 0.0
    ride_min: float = -1.0
    ride_max: float = 1.0
    charge_min: float = -1.0
    charge_max: float = 1.0
    b_min_low: float = -10.0
    b_min_high: float = 0.0
    b_max_low: float = 0.0
    b_max_high: float = 10.0
    day_start_minute: int = 360
    day_end_minute: int = 1440

    def __post_init__(self) -> None:
        o = "Scenario.incentives"
        blocks = {name: _as_float_tuple(self, name, o)
                  for name in ("c_rer", "h_lo", "h_hi", "alpha", "beta")}
        n = len(self.c_rer)
        if n == 0:
            _fail(f"{o}.c_rer", self.c_rer, "need at least one block.")
        for name, values in blocks.items():
            if len(values) != n:
                _fail(f"{o}.{name}", values, f"need {n} values, one per block (as c_rer).")
        for name in ("c_rer_night", "h_lo_night", "h_hi_night", "alpha_night", "beta_night",
                     "ride_min", "ride_max", "charge_min", "charge_max",
                     "b_min_low", "b_min_high", "b_max_low", "b_max_high"):
            _as_float(self, name, o)
        if any(lo > hi for lo, hi in zip(self.h_lo, self.h_hi, strict=True)) or (
            self.h_lo_night > self.h_hi_night
        ):
            _fail(f"{o}.h_lo", self.h_lo, "each bid lower bound must be <= h_hi.")
        for lo, hi in (("ride_min", "ride_max"), ("charge_min", "charge_max"),
                       ("b_min_low", "b_min_high"), ("b_max_low", "b_max_high")):
            if getattr(self, lo) > getattr(self, hi):
                _fail(f"{o}.{lo}/{hi}", (getattr(self, lo), getattr(self, hi)),
                      "bounds out of order (lower > upper).")
        if self.b_min_high > 0 or self.b_max_low < 0:
            _fail(f"{o}.b_min_high/b_max_low", (self.b_min_high, self.b_max_low),
                  "need b_min <= 0 <= b_max so that a station without assignments is feasible.")
        start = _as_int(self, "day_start_minute", o)
        end = _as_int(self, "day_end_minute", o)
        if not 0 <= start < end <= 1440 or (end - start) % n:
            _fail(f"{o}.day_start_minute/day_end_minute", (start, end),
                  f"need 0 <= start < end <= 1440 with (end - start) divisible by {n} blocks.")

    @property
    def block_minutes(self) -> int:
        """Length of one block [min] (paper: 108)."""
        return (self.day_end_minute - self.day_start_minute) // len(self.c_rer)

    def values_at(self, name: str, minutes: np.ndarray) -> np.ndarray:
        """Schedule ``name`` at absolute minutes (the day blocks, else the night value).

        Parameters
        ----------
        name : {"c_rer", "h_lo", "h_hi", "alpha", "beta"}
            Scheduled parameter.
        minutes : array_like of int
            Absolute minutes (0 = 00:00 of day 0); the schedule repeats daily.

        Returns
        -------
        ndarray of float
        """
        if name not in ("c_rer", "h_lo", "h_hi", "alpha", "beta"):
            raise InvalidInputError(
                f"name = {name!r} is not scheduled; use c_rer, h_lo, h_hi, alpha or beta.")
        mod = np.asarray(minutes, dtype=np.int64) % 1440
        day = (mod >= self.day_start_minute) & (mod < self.day_end_minute)
        block = np.clip((mod - self.day_start_minute) // self.block_minutes, 0,
                        len(self.c_rer) - 1)
        values = np.asarray(getattr(self, name), dtype=float)
        return np.where(day, values[block], getattr(self, f"{name}_night"))


@dataclass(frozen=True)
class InputParams:
    """Where the run's demand and PV profile come from (recorded so a rerun reproduces it).

    :func:`~ridecharge.simulation.simulate` takes the arrays themselves; the
    ``ridecharge`` command reads them from these sources and writes them
    into ``scenario.toml``, so ``ridecharge run --scenario scenario.toml``
    reads the same files again.

    Parameters
    ----------
    demand : str
        ``"builtin"`` (the embedded synthetic day) or the path of a demand
        CSV or a TLC ``.parquet`` file.
    date : str or None
        Day 0 of the window for a TLC file (``YYYY-MM-DD``) or the pvlib
        profile.
    minute_origin : int or None
        Absolute minute [min] of a demand CSV's minute 0 (``None``: the
        file's ``minute_origin`` column, else 00:00 of day 0).
    pv : str
        ``"preset"`` (the paper's fitted profile of ``weather``),
        ``"pvlib"`` or the path of a PV CSV.
    pv_column : str
        Column of the PV CSV.
    pv_normalize : bool
        Rescale the PV CSV column to peak 1.
    sample_fraction : float or None
        Share in (0, 1] of a TLC file's trips kept (``None``: the loader's
        default, the paper's 1/8). Only for a TLC ``.parquet`` demand.
    sampling : {"bernoulli", "paper-rounding"} or None
        Sub-sampling rule of a TLC file (``None``: ``"bernoulli"``). Only for
        a TLC ``.parquet`` demand.
    """

    demand: str = "builtin"
    date: str | None = None
    minute_origin: int | None = None
    pv: str = "preset"
    pv_column: str = "pv"
    pv_normalize: bool = False
    sample_fraction: float | None = None
    sampling: str | None = None

    def __post_init__(self) -> None:
        o = "Scenario.inputs"
        for name in ("demand", "pv", "pv_column"):
            value = getattr(self, name)
            if not isinstance(value, str) or not value:
                _fail(f"{o}.{name}", value, "expected a non-empty string.")
        if self.date is not None and not isinstance(self.date, str):
            _fail(f"{o}.date", self.date, "expected a date YYYY-MM-DD.")
        if self.minute_origin is not None:
            _as_int(self, "minute_origin", o)
        _as_bool(self, "pv_normalize", o)
        if self.sample_fraction is not None:
            fraction = _as_float(self, "sample_fraction", o)
            if not (math.isfinite(fraction) and 0.0 < fraction <= 1.0):
                _fail(f"{o}.sample_fraction", self.sample_fraction,
                      "need a share in (0, 1] (the paper keeps 0.125), or omit it.")
        if self.sampling is not None and self.sampling not in SAMPLING:
            _fail(f"{o}.sampling", self.sampling,
                  f"choose one of {', '.join(SAMPLING)}, or omit it.")


#: The nested groups of a :class:`~ridecharge.scenario.Scenario`: field name -> class
#: (the TOML tables ``[fleet]``, ``[charging]``, ...).
PARAMETER_GROUPS: dict[str, type] = {
    "fleet": FleetParams,
    "charging": ChargingParams,
    "stations": StationParams,
    "incentives": IncentiveSchedule,
    "inputs": InputParams,
}
