"""The :class:`Demand` container: ride requests as aligned, checked integer arrays.

A :class:`Demand` is three aligned integer arrays -- the minute each ride is
requested (absolute minutes since 00:00 of day 0, sorted), its origin area
and its destination area (0-based area indices) -- plus a ``source`` string
saying where the requests came from. The arrays are validated and stored
read-only; :meth:`Demand.window`, :meth:`Demand.counts_per_minute` and
:meth:`Demand.to_frame` are the views the simulation and the outputs use.

Also here: the day length and the paper's simulated day (06:00-24:00), and
the window check shared by the loaders of this package.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from gnep.exceptions import InvalidInputError

__all__ = ["MINUTES_PER_DAY", "PAPER_DAY_END_MINUTE", "PAPER_DAY_START_MINUTE", "Demand"]

#: Minutes in a day [min].
MINUTES_PER_DAY = 1440

#: The paper's simulated day, 06:00–24:00 [minute of day].
PAPER_DAY_START_MINUTE = 360
PAPER_DAY_END_MINUTE = 1440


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
