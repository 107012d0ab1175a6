"""Ride demand: requests as arrays, the TLC loader, a CSV format and the embedded day.

A :class:`Demand` is three aligned integer arrays — the minute each ride is
requested (absolute minutes since 00:00 of day 0, sorted), its origin area
and its destination area (0-based area indices) — plus a ``source`` string
saying where the requests came from.

Sources:

* :func:`synthetic_day` — the **embedded default day**. It is *synthetic*,
  not TLC data: a stylised weekday model (:mod:`ridecharge.demand.synthetic`)
  calibrated to the paper, about 2 480 requests 06:00–24:00 in the 9 areas
  (about 2 676 on a full second day of the 42-hour run) and the paper's
  business-as-usual quality of service. Use :func:`load_tlc_parquet` with the TLC's
  ``yellow_tripdata_2022-03.parquet`` to reproduce the paper itself.
* :func:`load_tlc_parquet` — NYC TLC yellow-taxi trip records, filtered to
  a date and window, mapped to areas with :data:`PAPER_ZONE_AREAS` and
  sub-sampled (an unbiased per-trip draw by default, the authors' per-minute
  rounding on request); every dropped trip is counted in a
  :class:`DropReport`.
* :func:`load_demand_csv` / :func:`save_demand_csv` — a plain CSV format.

The synthetic day's model and its calibration are described in
:mod:`ridecharge.demand.synthetic`.

Where things live
-----------------
- :mod:`ridecharge.demand.core` -- the :class:`Demand` container and its
  checks, the paper's day (:data:`PAPER_DAY_START_MINUTE`,
  :data:`PAPER_DAY_END_MINUTE`);
- :mod:`ridecharge.demand.synthetic` -- the embedded synthetic day and its
  parts (minute weights, commute shares, OD matrices, ``SYNTHETIC_*``
  parameters);
- :mod:`ridecharge.demand.tlc` -- the TLC parquet loader, the zone -> area
  table, :class:`DropReport`;
- :mod:`ridecharge.demand.sampling` -- the sub-sampling rules
  (:data:`SAMPLING_METHODS`, :func:`subsample`);
- :mod:`ridecharge.demand.csv_format` -- the demand CSV format (area labels
  ``1..n``).

Every public name is importable from ``ridecharge.demand`` itself.
"""

from __future__ import annotations

from ridecharge.demand.core import (
    MINUTES_PER_DAY,
    PAPER_DAY_END_MINUTE,
    PAPER_DAY_START_MINUTE,
    Demand,
)
from ridecharge.demand.csv_format import load_demand_csv, save_demand_csv
from ridecharge.demand.sampling import SAMPLING_METHODS, subsample
from ridecharge.demand.synthetic import (
    SYNTHETIC_AREA_WEIGHTS,
    SYNTHETIC_COMMUTE_SHARE,
    SYNTHETIC_HOME_WEIGHTS,
    SYNTHETIC_HOP_DECAY,
    SYNTHETIC_HOURLY_WEIGHTS,
    SYNTHETIC_WORK_WEIGHTS,
    synthetic_commute_share,
    synthetic_day,
    synthetic_minute_weights,
    synthetic_od_matrix,
)
from ridecharge.demand.tlc import (
    MAX_TLC_ZONE,
    PAPER_ZONE_AREAS,
    TLC_COLUMNS,
    DropReport,
    load_tlc_parquet,
)

__all__ = [
    "MAX_TLC_ZONE",
    "MINUTES_PER_DAY",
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
    "subsample",
    "synthetic_commute_share",
    "synthetic_day",
    "synthetic_minute_weights",
    "synthetic_od_matrix",
]
