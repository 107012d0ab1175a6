"""Ride demand: requests as arrays, the TLC loader, a CSV format and the embedded day.

A :class:`Demand` is three aligned integer arrays — the minute each ride is
requested (absolute minutes since 00:00 of day 0, sorted), its origin area
and its destination area (0-based area indices) — plus a ``source`` string
saying where the requests came from.

Sources:

* :func:`synthetic_day` — the **embedded default day**. It is *synthetic*,
  not TLC data: a stylised weekday model (below) calibrated to the paper,
  about 2 480 requests 06:00–24:00 in the 9 areas (about 2 676 on a full
  second day of the 42-hour run) and the paper's business-as-usual quality
  of service. Use :func:`load_tlc_parquet` with the TLC's
  ``yellow_tripdata_2022-03.parquet`` to reproduce the paper itself.
* :func:`load_tlc_parquet` — NYC TLC yellow-taxi trip records, filtered to
  a date and window, mapped to areas with :data:`PAPER_ZONE_AREAS` and
  sub-sampled (an unbiased per-trip draw by default, the authors' per-minute
  rounding on request); every dropped trip is counted in a
  :class:`DropReport`.
* :func:`load_demand_csv` / :func:`save_demand_csv` — a plain CSV format.

The synthetic day
-----------------
A documented stylised model with hand-set parameters (module constants),
not a fit to trip records:

1. *When.* Each 06:00–24:00 day holds exactly ``n_per_day`` requests, shared
   out over the clock hours in proportion to :data:`SYNTHETIC_HOURLY_WEIGHTS`
   (largest remainder, so a day follows the shape hour by hour); minutes
   within an hour are a multinomial draw with the interpolated minute
   weights (:func:`synthetic_minute_weights`). The shape has a weak morning
   plateau and a marked evening peak at 17–20 h.
2. *Where.* A request is a commute trip with the probability
   :func:`synthetic_commute_share` of its minute (0.1–0.3 at 07–11 h,
   0.2–0.6 at 16–21 h, 0 otherwise), else a gravity trip:

   - gravity: ``P[o, d] ∝ w_o w_d exp(-0.35 hops(o, d))``, symmetric, with
     :data:`SYNTHETIC_AREA_WEIGHTS` making the northern areas 9, 8 and 6
     the busiest;
   - commute: ``P[o, d] ∝ home_o work_d`` (``o != d``, no distance decay)
     before 12:00, its transpose from 12:00, with
     :data:`SYNTHETIC_HOME_WEIGHTS` and :data:`SYNTHETIC_WORK_WEIGHTS`: in
     the morning the flows run toward the business areas (1 Financial
     District most, then 8, 6, 9) and in the evening away from them, so area
     1 is a morning destination and an evening origin.

   Trips average about 1.37 hops, 16 % inside one area (the uncalibrated
   first version: 1.11 hops, 24 %, and a flatter evening). Networks with
   another number of areas than 9 get the gravity part alone, with equal
   area weights.

Calibration. With that earlier, easier day the simulated BAU missed no ride
(QoS 100 %) where the paper reports 94.5 % on the TLC day. The hop decay,
the evening peak and the commute shares were tuned by hand until the
paper preset's BAU reproduced the paper's BAU: ``python -m
ridecharge.analysis.calibrate_demand --seeds 40`` (BAU, random initial SOC, the
preset's demand day ``demand_seed=0``) gives QoS 94.7 % ± 0.3 (95 % CI;
paper 94.5 %), about 130 missed rides per day, 95 % of them between 17:00
and 21:00 (paper: mostly 18:00–20:00) and a BAU charging peak at 13–16 h
(paper 13–17 h); ``--demand-from-seed --seeds 60`` (a new demand day per
seed) gives 94.2 % ± 0.4; ``--end 2880 --seeds 20`` (the 42-hour run) misses
about 270 rides (paper 450). Case 1 and case 2 were not tuned (see the
script's output for them).
"""

from __future__ import annotations

import datetime as _dt
from collections.abc import Mapping
from dataclasses import asdict, dataclass
from os import PathLike
from pathlib import Path
from types import MappingProxyType

import numpy as np
import pandas as pd

from gnep.exceptions import InvalidInputError
from ridecharge.network import Network, paper_network

__all__ = [
    "MAX_TLC_ZONE",
    "PAPER_DAY_END_MINUTE",
    "PAPER_DAY_START_MINUTE",
    "PAPER_ZONE_AREAS",
    "SAMPLING_METHODS",
    "SYNTHETIC_AREA_WEIGHTS",
    "SYNTHETIC_COMMUTE_SHARE",
    "SYNTHETIC_HOME_WEIGHTS",
    "SYNTHETIC_HOP_DECAY",
    "SYNTHETIC_HOURLY_WEIGHTS",
    "SYNTHETIC_WORK_WEIGHTS",
    "TLC_COLUMNS",
    "Demand",
    "DropReport",
    "load_demand_csv",
    "load_tlc_parquet",
    "save_demand_csv",
    "synthetic_commute_share",
    "synthetic_day",
    "synthetic_minute_weights",
    "synthetic_od_matrix",
]

MINUTES_PER_DAY = 1440

#: NYC TLC taxi-zone LocationIDs of the paper's 9 areas (SPEC, "The case
#: study"), mapped to 0-based area indices (the paper's area ``k`` is ``k - 1``).
PAPER_ZONE_AREAS: Mapping[int, int] = MappingProxyType(
    {
        zone: area
        for area, zones in enumerate(
            (
                (12, 13, 261, 87, 88, 209),
                (125, 211, 144, 231),
                (45, 148, 232),
                (158, 249, 113, 114),
                (79, 4),
                (68, 90, 234),
                (107, 224),
                (246, 100, 186),
                (164, 170, 137),
            )
        )
        for zone in zones
    }
)

#: Largest valid TLC taxi-zone LocationID (zones are 1..265; 264/265 are "unknown"
#: in the TLC lookup but valid IDs).
MAX_TLC_ZONE = 265

#: Sub-sampling rules of :func:`load_tlc_parquet`: an unbiased per-trip
#: Bernoulli draw (default) and the authors' per-minute rounding.
SAMPLING_METHODS: tuple[str, ...] = ("bernoulli", "paper-rounding")

#: Columns :func:`load_tlc_parquet` reads.
TLC_COLUMNS: tuple[str, str, str] = ("tpep_pickup_datetime", "PULocationID", "DOLocationID")

#: The paper's simulated day, 06:00–24:00 [minute of day].
PAPER_DAY_START_MINUTE = 360
PAPER_DAY_END_MINUTE = 1440

#: Stylised relative request rate per clock hour (index 0 = 00:00–01:00) of a
#: weekday in lower Manhattan: low early morning, a morning ramp to a plateau
#: from 08 h, a slowly rising afternoon and a marked evening peak at 17–20 h
#: (maximum 18–19 h), then a decline to midnight. A designed shape, not data,
#: tuned with the OD parameters below (see the module docstring); the 00–06 h
#: share (about 8 % of the 06–24 h weight) is set so that a full day holds
#: about 2 676 requests when 06–24 h holds 2 480, as in the paper's 42-hour run.
SYNTHETIC_HOURLY_WEIGHTS: tuple[float, ...] = (
    2.6, 1.6, 1.0, 0.7, 0.5, 0.7,  # 00-06 h
    2.2, 3.8, 4.8, 5.0, 4.8, 4.9,  # 06-12 h
    5.2, 5.3, 5.5, 5.6, 5.8, 7.0,  # 12-18 h
    8.3, 7.6, 6.2, 5.4, 5.0, 4.2,  # 18-24 h
)  # fmt: skip

#: Stylised relative trip volume of the paper's 9 areas (index = area - 1) in
#: the gravity part of the OD model: the northern areas busiest (9 Midtown
#: South / Murray Hill / Kips Bay, 8 Penn Station / Garment District / West
#: Chelsea, 6 Flatiron / Union Sq / East Chelsea), 3 (Chinatown / Lower East
#: Side) quietest. A rough guess from the activity of their taxi zones, not
#: fitted to data.
SYNTHETIC_AREA_WEIGHTS: tuple[float, ...] = (0.9, 0.9, 0.45, 1.1, 0.8, 1.3, 0.8, 1.4, 1.6)

#: Gravity-model decay per hop [1/hop]: the gravity OD weight is
#: ``w_o * w_d * exp(-SYNTHETIC_HOP_DECAY * hops(o, d))`` (intra-area trips have 0 hops).
SYNTHETIC_HOP_DECAY = 0.35

#: Commute model, "home" end (index = area - 1): relative weight of each area
#: as the residential end of a commute trip (high for 3 Chinatown / LES, 5 East
#: Village, 7 Gramercy / Stuyvesant Town, 4 West Village; low for the business
#: districts 1 and 8). Stylised, not data.
SYNTHETIC_HOME_WEIGHTS: tuple[float, ...] = (0.3, 0.8, 1.0, 1.0, 1.2, 0.5, 1.2, 0.4, 0.8)

#: Commute model, "work" end (index = area - 1): relative weight of each area
#: as the business end of a commute trip (1 Financial District highest, then
#: 8 Penn Station / Garment District, 6 Flatiron and 9 Midtown South).
#: Stylised, not data.
SYNTHETIC_WORK_WEIGHTS: tuple[float, ...] = (1.5, 0.6, 0.2, 0.4, 0.2, 1.0, 0.3, 1.3, 1.0)

#: Share of the requests that are commute trips, per clock hour (index 0 =
#: 00:00–01:00), interpolated to minutes like :data:`SYNTHETIC_HOURLY_WEIGHTS`.
#: Before 12:00 commutes run home -> work (morning, toward the business
#: areas), from 12:00 work -> home (evening, away from them); the evening
#: commute is stronger than the morning one. Stylised, not data.
SYNTHETIC_COMMUTE_SHARE: tuple[float, ...] = (
    0.0, 0.0, 0.0, 0.0, 0.0, 0.0,  # 00-06 h
    0.0, 0.2, 0.3, 0.25, 0.1, 0.0,  # 06-12 h
    0.0, 0.0, 0.0, 0.0, 0.2, 0.5,  # 12-18 h
    0.6, 0.5, 0.3, 0.0, 0.0, 0.0,  # 18-24 h
)  # fmt: skip

#: Minute of the day [min] from which commute trips run work -> home.
_COMMUTE_TURN_MINUTE = 720


@dataclass(frozen=True, eq=False)
class Demand:
    """Ride requests as aligned arrays.

    The arrays are stored as read-only ``int64`` copies.

    Parameters
    ----------
    minute : array_like of int, shape (p,)
        Request time, absolute minutes since 00:00 of day 0 [min], >= 0 and
        sorted (non-decreasing).
    origin : array_like of int, shape (p,)
        Pickup area, 0-based index.
    destination : array_like of int, shape (p,)
        Drop-off area, 0-based index.
    source : str, default ""
        Where the requests came from (free text, e.g. the file name).

    Raises
    ------
    InvalidInputError
        (a ``ValueError``) if an array is not 1-D integer, the lengths
        differ, a value is negative, or ``minute`` is not sorted.

    Examples
    --------
    >>> d = Demand([360, 360, 361], [0, 4, 8], [1, 4, 0], source="example")
    >>> len(d), d.n_areas_needed
    (3, 9)
    """

    minute: np.ndarray
    origin: np.ndarray
    destination: np.ndarray
    source: str = ""

    def __post_init__(self) -> None:
        arrays = {}
        for name in ("minute", "origin", "destination"):
            arrays[name] = _as_int_array(getattr(self, name), f"Demand.{name}")
        sizes = {name: a.size for name, a in arrays.items()}
        if len(set(sizes.values())) != 1:
            raise InvalidInputError(
                f"Demand.minute, origin and destination must have the same length, got {sizes}."
            )
        for name, a in arrays.items():
            if a.size and a.min() < 0:
                raise InvalidInputError(
                    f"Demand.{name} must be >= 0, got {int(a.min())} at position "
                    f"{int(np.argmin(a))}."
                )
        minute = arrays["minute"]
        if minute.size > 1 and np.any(np.diff(minute) < 0):
            k = int(np.flatnonzero(np.diff(minute) < 0)[0])
            raise InvalidInputError(
                f"Demand.minute must be sorted, but minute[{k}]={int(minute[k])} > "
                f"minute[{k + 1}]={int(minute[k + 1])}; sort the requests by minute."
            )
        for name, a in arrays.items():
            a.setflags(write=False)
            object.__setattr__(self, name, a)
        object.__setattr__(self, "source", str(self.source))

    def __len__(self) -> int:
        return int(self.minute.size)

    def __repr__(self) -> str:
        span = f"{int(self.minute[0])}..{int(self.minute[-1])}" if len(self) else "empty"
        return f"Demand({len(self)} requests, minutes {span}, source={self.source!r})"

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Demand):
            return NotImplemented
        return (
            self.source == other.source
            and np.array_equal(self.minute, other.minute)
            and np.array_equal(self.origin, other.origin)
            and np.array_equal(self.destination, other.destination)
        )

    __hash__ = None  # type: ignore[assignment]  # mutable-looking arrays: not hashable

    @property
    def n_requests(self) -> int:
        """Number of requests."""
        return len(self)

    @property
    def n_areas_needed(self) -> int:
        """Smallest number of areas a network needs for these requests."""
        if not len(self):
            return 0
        return int(max(self.origin.max(), self.destination.max())) + 1

    def check_areas(self, n_areas: int) -> None:
        """Raise if a request refers to an area outside ``0..n_areas-1``.

        Raises
        ------
        InvalidInputError
            Naming the field (origin or destination) and the first bad request.
        """
        for name in ("origin", "destination"):
            a = getattr(self, name)
            bad = np.flatnonzero(a >= n_areas)
            if bad.size:
                raise InvalidInputError(
                    f"Demand.{name}[{int(bad[0])}] = {int(a[bad[0]])} is not an area of a "
                    f"{n_areas}-area network (indices 0..{n_areas - 1})."
                )

    def window(self, start_minute: int, end_minute: int) -> Demand:
        """Requests with ``start_minute <= minute < end_minute`` [min]."""
        lo, hi = np.searchsorted(self.minute, [start_minute, end_minute], side="left")
        return Demand(
            self.minute[lo:hi], self.origin[lo:hi], self.destination[lo:hi], source=self.source
        )

    def counts_per_minute(self, start_minute: int, end_minute: int) -> np.ndarray:
        """Number of requests in each minute of ``[start_minute, end_minute)``."""
        if end_minute < start_minute:
            raise InvalidInputError(
                f"end_minute ({end_minute}) must be >= start_minute ({start_minute})."
            )
        inside = self.window(start_minute, end_minute).minute - start_minute
        return np.bincount(inside, minlength=end_minute - start_minute)

    def to_frame(self) -> pd.DataFrame:
        """Requests as a DataFrame with columns minute, origin, destination (0-based)."""
        return pd.DataFrame(
            {"minute": self.minute, "origin": self.origin, "destination": self.destination}
        )


def _as_int_array(values: object, name: str) -> np.ndarray:
    a = np.asarray(values)
    if a.ndim != 1:
        raise InvalidInputError(f"{name} must be 1-D, got shape {a.shape}.")
    if a.size == 0:
        return np.zeros(0, dtype=np.int64)
    if a.dtype.kind in "iu":
        return a.astype(np.int64, copy=True)
    if a.dtype.kind == "f" and np.all(np.isfinite(a)) and np.all(a == np.round(a)):
        return a.astype(np.int64)
    raise InvalidInputError(f"{name} must hold integers, got dtype {a.dtype}.")


@dataclass(frozen=True)
class DropReport:
    """Count of every TLC trip :func:`load_tlc_parquet` dropped, by reason.

    Each input row is counted once, under the first reason that applies, in
    this order: ``bad_timestamp``, ``outside_window``, ``unknown_zone``,
    ``outside_areas``, ``subsampled``.

    Parameters
    ----------
    input_rows : int
        Rows in the file.
    kept : int
        Requests returned.
    bad_timestamp : int
        Null or unparseable pickup time.
    outside_window : int
        Pickup outside ``[start_minute, end_minute)`` of the date.
    unknown_zone : int
        Pickup or drop-off LocationID null or not a zone ID in ``1..265``.
    outside_areas : int
        A valid zone at either end that is not in the zone → area table.
    subsampled : int
        Valid trips not drawn by the sub-sampling (sampled out).

    Raises
    ------
    InvalidInputError
        If a count is negative or the counts do not add up to ``input_rows``.
    """

    input_rows: int
    kept: int
    bad_timestamp: int = 0
    outside_window: int = 0
    unknown_zone: int = 0
    outside_areas: int = 0
    subsampled: int = 0

    def __post_init__(self) -> None:
        for name, value in asdict(self).items():
            if int(value) != value or value < 0:
                raise InvalidInputError(f"DropReport.{name} must be a count >= 0, got {value!r}.")
            object.__setattr__(self, name, int(value))
        if self.kept + self.dropped != self.input_rows:
            raise InvalidInputError(
                f"DropReport counts do not add up: kept {self.kept} + dropped {self.dropped} "
                f"!= input_rows {self.input_rows}."
            )

    @property
    def dropped(self) -> int:
        """Total number of dropped rows."""
        return (
            self.bad_timestamp
            + self.outside_window
            + self.unknown_zone
            + self.outside_areas
            + self.subsampled
        )

    def to_dict(self) -> dict[str, int]:
        """The counts as a plain dict (JSON-able), ``dropped`` included."""
        return {**asdict(self), "dropped": self.dropped}


def _check_window(start_minute: int, end_minute: int) -> tuple[int, int]:
    for name, value in (("start_minute", start_minute), ("end_minute", end_minute)):
        if isinstance(value, bool) or not isinstance(value, int | np.integer):
            raise InvalidInputError(f"{name} must be an integer number of minutes, got {value!r}.")
    if start_minute < 0:
        raise InvalidInputError(f"start_minute must be >= 0 [min], got {start_minute}.")
    if end_minute <= start_minute:
        raise InvalidInputError(
            f"end_minute ({end_minute}) must be greater than start_minute ({start_minute}) [min]."
        )
    return int(start_minute), int(end_minute)


def load_tlc_parquet(
    path: str | PathLike[str],
    *,
    date: str | _dt.date,
    start_minute: int = PAPER_DAY_START_MINUTE,
    end_minute: int = PAPER_DAY_END_MINUTE,
    zone_areas: Mapping[int, int] = PAPER_ZONE_AREAS,
    sample_fraction: float = 1 / 8,
    rng: np.random.Generator | int | None = None,
    sampling: str = "bernoulli",
) -> tuple[Demand, DropReport]:
    """Ride requests from an NYC TLC yellow-taxi trip-record parquet file.

    Reads ``tpep_pickup_datetime``, ``PULocationID`` and ``DOLocationID``,
    keeps the trips picked up in ``[start_minute, end_minute)`` minutes after
    00:00 of ``date`` (the window may run past midnight into the following
    days), maps both ends to areas and sub-samples them (the paper keeps 1/8
    of the trips, so that the day fits its 100-EV fleet).

    Sub-sampling (``sampling``):

    * ``"bernoulli"`` (default) keeps each trip independently with
      probability ``sample_fraction`` (one seeded uniform draw per trip, in
      the order minute then file row). The expected number of requests of
      every minute, hence of every hour and of the day, is exactly
      ``sample_fraction`` times the trips, whatever their density; the kept
      count of ``n`` trips is Binomial(n, sample_fraction).
    * ``"paper-rounding"`` is the authors' rule, kept for the ablation: in
      each minute with ``n`` trips, ``round(n * sample_fraction)`` of them
      (numpy rounding, halves to even) drawn without replacement. It is
      biased wherever a minute has few trips: with 1/8, a minute of 1-4
      trips keeps none (a sparse file becomes an empty day) and a minute of
      12 keeps 2 (+33 %).

    Parameters
    ----------
    path : str or path-like
        Parquet file (e.g. ``yellow_tripdata_2022-03.parquet``).
    date : str or datetime.date
        Day 0 (``"2022-03-01"`` in the paper). Pickup times are local wall
        clock times as the TLC publishes them; time-zone-aware values are
        read as their wall clock time.
    start_minute, end_minute : int, default 360, 1440
        Window in absolute minutes since 00:00 of ``date`` [min].
    zone_areas : mapping of int to int, default PAPER_ZONE_AREAS
        TLC LocationID → 0-based area index.
    sample_fraction : float, default 1/8
        Share of the trips kept, in (0, 1].
    rng : numpy.random.Generator or int, optional
        Random generator (or seed) of the sub-sampling; required unless
        ``sample_fraction == 1``.
    sampling : {"bernoulli", "paper-rounding"}, default "bernoulli"
        Sub-sampling rule, see above (:data:`SAMPLING_METHODS`).

    Returns
    -------
    demand : Demand
        Requests sorted by minute (then by file order).
    report : DropReport
        Every dropped row counted by reason; ``report.kept == len(demand)``
        and ``kept + dropped == input_rows``.

    Raises
    ------
    FileNotFoundError
        If ``path`` does not exist.
    InvalidInputError
        (a ``ValueError``) if a required column is missing (named in the
        message), the pickup times have a non-time type, the window,
        ``sample_fraction``, ``sampling``, ``zone_areas`` or ``date`` is
        invalid, or ``rng`` is missing while sub-sampling.
    """
    import pyarrow.parquet as pq

    if sampling not in SAMPLING_METHODS:
        raise InvalidInputError(
            f"sampling must be one of {SAMPLING_METHODS}, got {sampling!r}."
        )

    start_minute, end_minute = _check_window(start_minute, end_minute)
    fraction = float(sample_fraction)
    if not (0 < fraction <= 1):
        raise InvalidInputError(f"sample_fraction must be in (0, 1], got {sample_fraction!r}.")
    if fraction < 1 and rng is None:
        raise InvalidInputError(
            "rng is required when sample_fraction < 1: pass a numpy Generator or an int seed."
        )
    areas = _check_zone_areas(zone_areas)
    day0 = _parse_date(date)

    schema = pq.read_schema(path)
    missing = [c for c in TLC_COLUMNS if c not in schema.names]
    if missing:
        raise InvalidInputError(
            f"{str(path)!r} lacks the column(s) {missing} needed by load_tlc_parquet; it has "
            f"{schema.names}. Is this a TLC yellow-taxi trip-record file?"
        )
    table = pq.read_table(path, columns=list(TLC_COLUMNS))
    n_rows = table.num_rows

    pickup = _pickup_minutes(table.column(TLC_COLUMNS[0]).to_pandas(), day0, path)
    bad_time = np.isnan(pickup)
    with np.errstate(invalid="ignore"):
        in_window = ~bad_time & (pickup >= start_minute) & (pickup < end_minute)
    outside_window = ~bad_time & ~in_window

    lookup = np.full(MAX_TLC_ZONE + 1, -1, dtype=np.int64)
    for zone_id, area in areas.items():
        lookup[zone_id] = area
    ends = []
    unknown = np.zeros(n_rows, dtype=bool)
    for column in TLC_COLUMNS[1:]:
        zone = _zone_ids(table.column(column).to_pandas())
        valid = (zone >= 1) & (zone <= MAX_TLC_ZONE)
        unknown |= ~valid
        ends.append(np.where(valid, lookup[np.where(valid, zone, 0)], -1))
    origin, destination = ends
    unknown &= in_window
    outside_areas = in_window & ~unknown & ((origin < 0) | (destination < 0))
    candidate = in_window & ~unknown & ~outside_areas

    rows = np.flatnonzero(candidate)
    minutes = pickup[rows].astype(np.int64)
    order = np.argsort(minutes, kind="stable")
    rows, minutes = rows[order], minutes[order]
    if fraction < 1 and sampling == "bernoulli":
        keep = np.flatnonzero(np.random.default_rng(rng).random(rows.size) < fraction)
    elif fraction < 1:
        gen = np.random.default_rng(rng)
        _, first, counts = np.unique(minutes, return_index=True, return_counts=True)
        keep_parts = []
        for lo, n in zip(first.tolist(), counts.tolist(), strict=True):
            k = int(np.round(n * fraction))
            if k:
                keep_parts.append(lo + np.sort(gen.choice(n, size=k, replace=False)))
        keep = np.concatenate(keep_parts) if keep_parts else np.zeros(0, dtype=np.int64)
    else:
        keep = np.arange(rows.size)
    kept_rows = rows[keep]
    demand = Demand(
        minutes[keep],
        origin[kept_rows],
        destination[kept_rows],
        source=f"tlc:{Path(path).name}:{day0.date()}",
    )
    report = DropReport(
        input_rows=n_rows,
        kept=len(demand),
        bad_timestamp=int(bad_time.sum()),
        outside_window=int(outside_window.sum()),
        unknown_zone=int(unknown.sum()),
        outside_areas=int(outside_areas.sum()),
        subsampled=int(rows.size - keep.size),
    )
    return demand, report


def _parse_date(date: str | _dt.date) -> pd.Timestamp:
    try:
        day = pd.Timestamp(date)
    except (TypeError, ValueError):
        raise InvalidInputError(
            f"date must be an ISO date like '2022-03-01', got {date!r}."
        ) from None
    if day is pd.NaT or day != day.normalize():
        raise InvalidInputError(f"date must be a calendar day like '2022-03-01', got {date!r}.")
    return day.tz_localize(None) if day.tzinfo is not None else day


def _pickup_minutes(times: pd.Series, day0: pd.Timestamp, path: object) -> np.ndarray:
    """Minutes since 00:00 of ``day0`` (float, floor), NaN for null/unparseable times."""
    if pd.api.types.is_datetime64_any_dtype(times):
        parsed = times
    elif times.dtype == object or pd.api.types.is_string_dtype(times):
        parsed = pd.to_datetime(times, errors="coerce", format="mixed")
    else:
        raise InvalidInputError(
            f"column {TLC_COLUMNS[0]!r} of {str(path)!r} must hold timestamps or date strings, "
            f"got dtype {times.dtype}."
        )
    if isinstance(parsed.dtype, pd.DatetimeTZDtype):
        parsed = parsed.dt.tz_localize(None)
    delta = (parsed - day0).to_numpy(dtype="timedelta64[ns]")
    valid = ~np.isnat(delta)
    out = np.full(delta.shape, np.nan)
    out[valid] = np.floor_divide(delta[valid], np.timedelta64(1, "m")).astype(float)
    return out


def _zone_ids(values: pd.Series) -> np.ndarray:
    """Zone IDs as int64, -1 where null or not an integer."""
    numeric = pd.to_numeric(values, errors="coerce").to_numpy(dtype=float, na_value=np.nan)
    ok = np.isfinite(numeric) & (numeric == np.round(numeric))
    out = np.full(numeric.shape, -1, dtype=np.int64)
    out[ok] = numeric[ok].astype(np.int64)
    return out


def _check_zone_areas(zone_areas: Mapping[int, int]) -> dict[int, int]:
    if not isinstance(zone_areas, Mapping) or not zone_areas:
        raise InvalidInputError(
            f"zone_areas must be a non-empty mapping LocationID -> area index, got {zone_areas!r}."
        )
    out = {}
    for zone, area in zone_areas.items():
        if not (isinstance(zone, int | np.integer) and 1 <= zone <= MAX_TLC_ZONE):
            raise InvalidInputError(
                f"zone_areas key {zone!r} is not a TLC LocationID in 1..{MAX_TLC_ZONE}."
            )
        if not (isinstance(area, int | np.integer) and area >= 0):
            raise InvalidInputError(
                f"zone_areas[{zone}] = {area!r} must be a 0-based area index (int >= 0)."
            )
        out[int(zone)] = int(area)
    return out


def save_demand_csv(demand: Demand, path: str | PathLike[str]) -> None:
    """Write requests to a CSV file.

    The file has a header and the columns ``minute`` (absolute minutes since
    00:00 of day 0), ``origin`` and ``destination`` — **area labels 1..n**
    (0-based index + 1, the paper's numbering), not 0-based indices.

    Parameters
    ----------
    demand : Demand
    path : str or path-like
    """
    frame = demand.to_frame()
    frame["origin"] += 1
    frame["destination"] += 1
    frame.to_csv(path, index=False)


def load_demand_csv(
    path: str | PathLike[str],
    *,
    n_areas: int | None = None,
    source: str | None = None,
    minute_origin: int | None = None,
) -> Demand:
    """Read requests from a CSV file written by :func:`save_demand_csv`.

    The file's ``minute`` column counts from a time origin: by default
    00:00 of day 0 (absolute minutes, as :class:`Demand` stores them). A file
    counted from another time declares it, either with ``minute_origin``
    or with a ``minute_origin`` column holding one value for every row; the
    requests are then at ``minute + minute_origin``.

    Parameters
    ----------
    path : str or path-like
        CSV with columns ``minute, origin, destination`` (extra columns are
        ignored); origin and destination are area labels ``1..n``. Rows need
        not be sorted: they are sorted by minute (stable).
    n_areas : int, optional
        If given, every label must be in ``1..n_areas``.
    source : str, optional
        Source string; default ``"csv:<file name>"``.
    minute_origin : int, optional
        Absolute minute [min] of the file's minute 0 (e.g. 360 for a file
        counted from 06:00 of day 0). Default: the file's ``minute_origin``
        column if it has one, else 0.

    Returns
    -------
    Demand

    Raises
    ------
    FileNotFoundError
        If ``path`` does not exist.
    InvalidInputError
        If a column is missing (named), a value is missing or not an integer,
        a minute is negative, or a label is below 1 or above ``n_areas``;
        or if the ``minute_origin`` column is not one integer, or disagrees
        with the ``minute_origin`` argument.
    """
    frame = pd.read_csv(path)
    name = str(path)
    columns = ("minute", "origin", "destination")
    missing = [c for c in columns if c not in frame.columns]
    if missing:
        raise InvalidInputError(
            f"{name!r} lacks the column(s) {missing}; a demand CSV has columns {list(columns)} "
            f"(found {list(frame.columns)})."
        )
    values = {}
    for column in columns:
        numeric = pd.to_numeric(frame[column], errors="coerce").to_numpy(dtype=float)
        bad = np.flatnonzero(~np.isfinite(numeric) | (numeric != np.round(numeric)))
        if bad.size:
            raise InvalidInputError(
                f"column {column!r} of {name!r} has a missing or non-integer value "
                f"{frame[column].iloc[bad[0]]!r} at data row {int(bad[0])}."
            )
        # Beyond 2**53 floats are not exact integers, and beyond 2**63 the cast wraps.
        huge = np.flatnonzero(np.abs(numeric) > 2**53)
        if huge.size:
            raise InvalidInputError(
                f"column {column!r} of {name!r} has the out-of-range value "
                f"{numeric[huge[0]]:g} at data row {int(huge[0])}; minutes and "
                "area labels are small integers."
            )
        values[column] = numeric.astype(np.int64)
    for column in ("origin", "destination"):
        labels = values[column]
        low_bad = np.flatnonzero(labels < 1)
        if low_bad.size:
            raise InvalidInputError(
                f"column {column!r} of {name!r} holds area labels 1..n, got "
                f"{int(labels[low_bad[0]])} at data row {int(low_bad[0])}."
            )
        if n_areas is not None:
            high_bad = np.flatnonzero(labels > n_areas)
            if high_bad.size:
                raise InvalidInputError(
                    f"column {column!r} of {name!r}: label {int(labels[high_bad[0]])} at data "
                    f"row {int(high_bad[0])} exceeds n_areas={n_areas}."
                )
    origin = _minute_origin(frame, name, minute_origin)
    minutes = values["minute"] + origin
    negative = np.flatnonzero(minutes < 0)
    if negative.size:
        raise InvalidInputError(
            f"column 'minute' of {name!r}: minute {int(values['minute'][negative[0]])} at data "
            f"row {int(negative[0])} falls before 00:00 of day 0 with minute_origin={origin}.")
    order = np.argsort(minutes, kind="stable")
    return Demand(
        minutes[order],
        values["origin"][order] - 1,
        values["destination"][order] - 1,
        source=source if source is not None else f"csv:{Path(path).name}",
    )


def _minute_origin(frame: pd.DataFrame, name: str, given: int | None) -> int:
    """The file's time origin [absolute min]: the argument, the column, or 0."""
    if given is not None and (isinstance(given, bool) or int(given) != given):
        raise InvalidInputError(f"minute_origin = {given!r} is invalid: expected an integer "
                                "number of minutes (e.g. 360 for 06:00).")
    if "minute_origin" not in frame.columns:
        return 0 if given is None else int(given)
    col = pd.to_numeric(frame["minute_origin"], errors="coerce").to_numpy(dtype=float)
    if col.size == 0:
        return 0 if given is None else int(given)
    if not np.all(np.isfinite(col)) or np.unique(col).size != 1 or col[0] != np.round(col[0]):
        raise InvalidInputError(
            f"column 'minute_origin' of {name!r} must hold one integer for every row (the "
            "absolute minute of the file's minute 0), found "
            f"{sorted(set(frame['minute_origin'].astype(str)))[:5]}.")
    declared = int(col[0])
    if given is not None and int(given) != declared:
        raise InvalidInputError(
            f"minute_origin = {given} disagrees with the file's minute_origin column "
            f"({declared}) in {name!r}; drop one of them.")
    return declared


def _hourly_to_minutes(hourly: tuple[float, ...]) -> np.ndarray:
    """Hourly values placed at mid-hour, interpolated linearly (periodically) to 1440 minutes."""
    values = np.asarray(hourly, dtype=float)
    centres = np.arange(-1, 25) * 60 + 30
    return np.interp(np.arange(MINUTES_PER_DAY), centres, np.r_[values[-1], values, values[0]])


def _apportion(total: int, weights: np.ndarray) -> np.ndarray:
    """Split ``total`` into integers proportional to ``weights`` (largest remainder, ties first)."""
    exact = total * weights / weights.sum()
    counts = np.floor(exact).astype(np.int64)
    rest = total - int(counts.sum())
    counts[np.argsort(counts - exact, kind="stable")[:rest]] += 1
    return counts


def synthetic_minute_weights() -> np.ndarray:
    """Relative request rate of each minute of the day, shape (1440,), sums to 1.

    :data:`SYNTHETIC_HOURLY_WEIGHTS` placed at the middle of each hour and
    interpolated linearly (periodically across midnight) to every minute.
    """
    weights = _hourly_to_minutes(SYNTHETIC_HOURLY_WEIGHTS)
    return weights / weights.sum()


def synthetic_commute_share() -> np.ndarray:
    """Share of commute trips in each minute of the day, shape (1440,), in [0, 1].

    :data:`SYNTHETIC_COMMUTE_SHARE` placed at the middle of each hour and
    interpolated linearly (periodically across midnight) to every minute.
    """
    return _hourly_to_minutes(SYNTHETIC_COMMUTE_SHARE)


def _commute_matrix(evening: bool) -> np.ndarray:
    """Commute OD probabilities of the 9 areas: home -> work, transposed in the evening."""
    od = np.outer(SYNTHETIC_HOME_WEIGHTS, SYNTHETIC_WORK_WEIGHTS)
    np.fill_diagonal(od, 0.0)
    od = od.T if evening else od
    return od / od.sum()


def synthetic_od_matrix(
    network: Network | None = None,
    area_weights: tuple[float, ...] | np.ndarray | None = None,
    hop_decay: float = SYNTHETIC_HOP_DECAY,
    *,
    minute_of_day: int | None = None,
) -> np.ndarray:
    """Origin–destination probabilities of the synthetic day, shape (n, n), sums to 1.

    Without ``minute_of_day``: the symmetric gravity part,
    ``G[o, d] ∝ w_o * w_d * exp(-hop_decay * hops[o, d])``; intra-area
    trips (0 hops) are allowed.

    With ``minute_of_day`` ``m`` on a 9-area network (the paper's areas):
    the mixture ``(1 - c(m)) G + c(m) K(m)`` with ``c`` the commute share
    (:func:`synthetic_commute_share`) and ``K`` the commute trips,
    ``K[o, d] ∝ home_o * work_d`` for ``o != d``
    (:data:`SYNTHETIC_HOME_WEIGHTS`, :data:`SYNTHETIC_WORK_WEIGHTS`; no
    distance decay, no intra-area commute) before 12:00 and its transpose
    (work -> home) from 12:00. Other networks have no commute part.

    Parameters
    ----------
    network : Network, optional
        Default :func:`ridecharge.network.paper_network`.
    area_weights : array_like of float, optional
        Relative volume per area in the gravity part, >= 0 with a positive
        sum. Default :data:`SYNTHETIC_AREA_WEIGHTS` on a 9-area network,
        equal weights on any other network.
    hop_decay : float, default SYNTHETIC_HOP_DECAY
        Decay per hop of the gravity part [1/hop], >= 0.
    minute_of_day : int, optional
        Minute of the day in ``0..1439`` [min] (absolute minutes are taken
        modulo 1440); ``None`` returns the gravity part alone.

    Raises
    ------
    InvalidInputError
        If the weights have the wrong length, a negative or non-finite
        value, or a zero sum, ``hop_decay`` is negative, or
        ``minute_of_day`` is not a non-negative integer.

    Examples
    --------
    >>> morning = synthetic_od_matrix(minute_of_day=8 * 60 + 30)
    >>> bool(morning[:, 0].sum() > morning[0, :].sum())  # area 1 attracts in the morning
    True
    """
    net = paper_network() if network is None else network
    paper_areas = net.n_areas == len(SYNTHETIC_AREA_WEIGHTS)
    if area_weights is None:
        area_weights = SYNTHETIC_AREA_WEIGHTS if paper_areas else np.ones(net.n_areas)
    w = np.asarray(area_weights, dtype=float)
    if w.shape != (net.n_areas,):
        raise InvalidInputError(
            f"area_weights must have one value per area ({net.n_areas}), got shape {w.shape}."
        )
    if not np.all(np.isfinite(w)) or np.any(w < 0) or not w.sum() > 0:
        raise InvalidInputError(
            f"area_weights must be finite, >= 0 and not all 0, got {w.tolist()}."
        )
    if not (np.isfinite(hop_decay) and hop_decay >= 0):
        raise InvalidInputError(f"hop_decay must be >= 0 [1/hop], got {hop_decay!r}.")
    od = np.outer(w, w) * np.exp(-hop_decay * net.hops)
    od /= od.sum()
    if minute_of_day is None:
        return od
    if (
        isinstance(minute_of_day, bool)
        or not isinstance(minute_of_day, int | np.integer)
        or minute_of_day < 0
    ):
        raise InvalidInputError(
            f"minute_of_day must be an integer >= 0 [min], got {minute_of_day!r}."
        )
    if not paper_areas:
        return od
    minute = int(minute_of_day) % MINUTES_PER_DAY
    share = synthetic_commute_share()[minute]
    commute = _commute_matrix(evening=minute >= _COMMUTE_TURN_MINUTE)
    return (1.0 - share) * od + share * commute


def synthetic_day(
    seed: int | np.random.Generator | np.random.SeedSequence = 0,
    *,
    days: int = 1,
    start_minute: int = PAPER_DAY_START_MINUTE,
    end_minute: int = PAPER_DAY_END_MINUTE,
    n_per_day: int = 2480,
    network: Network | None = None,
    area_weights: tuple[float, ...] | np.ndarray | None = None,
) -> Demand:
    """The embedded default demand: a **synthetic**, seeded weekday of ride requests.

    Not TLC data. The rate follows the stylised weekday shape
    :data:`SYNTHETIC_HOURLY_WEIGHTS` (see :func:`synthetic_minute_weights`)
    and trips follow the time-of-day OD model of :func:`synthetic_od_matrix`
    (gravity plus, on the paper's 9 areas, morning and evening commutes).
    The parameters were tuned so that the simulated business-as-usual case
    reproduces the paper's BAU quality of service (module docstring).

    The simulated window is ``[start_minute, end_minute + 1440 * (days - 1))``
    in absolute minutes since 00:00 of day 0 (``days=2`` with the defaults
    is the paper's 42-hour run, 06:00 of day 0 to 24:00 of day 1). The
    window is cut at midnights; the part of day ``k`` gets exactly
    ``round(n_per_day * W_part / W_paper)`` requests, where ``W`` sums the
    minute weights and ``W_paper`` is the weight of 06:00–24:00 — so every
    06:00–24:00 day holds exactly ``n_per_day`` requests and a full
    00:00–24:00 day about 8 % more. Within a part, minutes are a
    multinomial draw with the minute weights; then each request is a commute
    trip with the probability :func:`synthetic_commute_share` of its minute
    (0 on other networks) and draws its (origin, destination) pair from the
    commute or the gravity matrix. Every day uses fresh draws from the same
    generator.

    Parameters
    ----------
    seed : int or numpy.random.Generator or numpy.random.SeedSequence, default 0
        Same seed, same requests, bit for bit.
    days : int, default 1
        Number of days the window spans, >= 1.
    start_minute, end_minute : int, default 360, 1440
        Window start (absolute) and end (absolute for ``days=1``) [min].
    n_per_day : int, default 2480
        Requests between 06:00 and 24:00 of each day (the paper's TLC day
        sub-sampled 1/8 has about 2 480), >= 0.
    network : Network, optional
        Network whose hop distances drive the OD model (default: the paper's).
    area_weights : array_like of float, optional
        Gravity-part weights, see :func:`synthetic_od_matrix`.

    Returns
    -------
    Demand
        Sorted by minute; ``source`` records the call.

    Raises
    ------
    InvalidInputError
        If ``days < 1``, ``n_per_day < 0``, the window is empty or negative,
        or the OD parameters are invalid.

    Examples
    --------
    >>> d = synthetic_day(0)
    >>> len(d), int(d.minute.min()) >= 360, int(d.minute.max()) < 1440
    (2480, True, True)
    """
    if isinstance(days, bool) or not isinstance(days, int | np.integer) or days < 1:
        raise InvalidInputError(f"days must be an integer >= 1, got {days!r}.")
    if isinstance(n_per_day, bool) or not isinstance(n_per_day, int | np.integer) or n_per_day < 0:
        raise InvalidInputError(f"n_per_day must be an integer >= 0, got {n_per_day!r}.")
    start, end = _check_window(start_minute, end_minute + MINUTES_PER_DAY * (int(days) - 1))
    gravity = synthetic_od_matrix(network, area_weights)
    n_areas = gravity.shape[0]
    weights = synthetic_minute_weights()
    reference = weights[PAPER_DAY_START_MINUTE:PAPER_DAY_END_MINUTE].sum()
    gen = np.random.default_rng(seed)

    minute_parts = []
    for day in range(start // MINUTES_PER_DAY, (end - 1) // MINUTES_PER_DAY + 1):
        lo = max(start, day * MINUTES_PER_DAY)
        hi = min(end, (day + 1) * MINUTES_PER_DAY)
        part = weights[lo - day * MINUTES_PER_DAY : hi - day * MINUTES_PER_DAY]
        count = int(np.round(n_per_day * part.sum() / reference))
        # Hour by hour: each clock hour gets its share of the count (largest remainder),
        # so that a day follows the designed shape without Poisson-sized swings at the
        # evening peak; minutes within an hour are a multinomial draw.
        hour = (np.arange(lo, hi) - day * MINUTES_PER_DAY) // 60
        hour_weight = np.bincount(hour - hour[0], weights=part)
        per_hour = _apportion(count, hour_weight)
        per_minute = np.zeros(part.size, dtype=np.int64)
        for k, n_hour in enumerate(per_hour):
            rows = hour - hour[0] == k
            per_minute[rows] = gen.multinomial(n_hour, part[rows] / part[rows].sum())
        minute_parts.append(np.repeat(np.arange(lo, hi), per_minute))
    minute = np.concatenate(minute_parts)

    # Mixture draw: which component (gravity, morning or evening commute), then the pair.
    of_day = minute % MINUTES_PER_DAY
    commute = gen.random(minute.size) < (
        synthetic_commute_share()[of_day] if n_areas == len(SYNTHETIC_AREA_WEIGHTS) else 0.0
    )
    component = np.where(commute, np.where(of_day < _COMMUTE_TURN_MINUTE, 1, 2), 0)
    matrices = [gravity]
    if commute.any():
        matrices += [_commute_matrix(evening=False), _commute_matrix(evening=True)]
    uniform = gen.random(minute.size)
    pair = np.empty(minute.size, dtype=np.int64)
    for k, od in enumerate(matrices):
        rows = component == k
        cumulative = np.cumsum(od.ravel())
        pair[rows] = np.searchsorted(cumulative / cumulative[-1], uniform[rows], side="right")
    return Demand(
        minute,
        pair // n_areas,
        pair % n_areas,
        source=(
            f"synthetic(seed={seed if isinstance(seed, int | np.integer) else 'rng'}, "
            f"days={days}, start_minute={start_minute}, end_minute={end_minute}, "
            f"n_per_day={n_per_day})"
        ),
    )
