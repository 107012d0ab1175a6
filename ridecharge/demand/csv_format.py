"""The demand CSV format: one request per row, area labels 1..n.

:func:`save_demand_csv` writes a :class:`~ridecharge.demand.Demand` as
columns ``minute, origin, destination`` with the paper's area labels
``1..n``; :func:`load_demand_csv` reads such a file back (also files counted
from another time origin, declared by a ``minute_origin`` column or
argument) and checks every value, naming the column and the data row.
"""

from __future__ import annotations

from os import PathLike
from pathlib import Path

import numpy as np
import pandas as pd

from gnep.exceptions import InvalidInputError
from ridecharge.demand.core import Demand

__all__ = ["load_demand_csv", "save_demand_csv"]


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
