"""NYC TLC yellow-taxi trip records -> ride requests of the paper's 9 areas.

:func:`load_tlc_parquet` reads a TLC trip-record parquet file, keeps the
trips of a date and window, maps both ends to areas with
:data:`PAPER_ZONE_AREAS`, sub-samples them (:mod:`ridecharge.demand.sampling`)
and counts every dropped trip, by reason, in a :class:`DropReport`.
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
from ridecharge.demand.core import (
    PAPER_DAY_END_MINUTE,
    PAPER_DAY_START_MINUTE,
    Demand,
    _check_window,
)
from ridecharge.demand.sampling import _check_fraction, _check_method, subsample

__all__ = ["MAX_TLC_ZONE", "PAPER_ZONE_AREAS", "TLC_COLUMNS", "DropReport", "load_tlc_parquet"]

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

#: Columns :func:`load_tlc_parquet` reads.
TLC_COLUMNS: tuple[str, str, str] = ("tpep_pickup_datetime", "PULocationID", "DOLocationID")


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

    _check_method(sampling)
    start_minute, end_minute = _check_window(start_minute, end_minute)
    fraction = _check_fraction(sample_fraction, rng)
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
    keep = subsample(minutes, fraction, rng, sampling)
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
