"""Demand files as a run uses them: one loader and one check for ``run`` and sweeps.

``ridecharge run`` and :func:`ridecharge.analysis.sweep.run_sweep` read a demand file
with :func:`load_demand_file` and check it with :func:`check_demand`, so a
bad file is rejected with the same message by both, before anything is
simulated or written. The checks are kept apart from the CSV and parquet
readers of :mod:`ridecharge.demand` on purpose: the readers turn a file into
a :class:`~ridecharge.demand.Demand`, the checks decide whether that demand
makes sense for the simulated window.
"""

from __future__ import annotations

from os import PathLike
from pathlib import Path
from typing import Any

import numpy as np

from gnep.exceptions import InvalidInputError
from ridecharge.demand import SAMPLING_METHODS, Demand, load_demand_csv, load_tlc_parquet

__all__ = [
    "DEFAULT_SAMPLE_FRACTION",
    "MAX_WINDOW_MINUTES",
    "MIN_REQUESTS",
    "check_demand",
    "check_window",
    "is_parquet",
    "load_demand_file",
]

#: Share of the TLC trips kept by default: the paper's 1/8.
DEFAULT_SAMPLE_FRACTION = 1 / 8

#: Fewest requests a demand file must give in the window (else it is an
#: error unless empty days are allowed): a "day" of fewer requests is almost
#: surely a wrong date, window or file, and its QoS means nothing.
MIN_REQUESTS = 5

#: Longest simulated window [min]: 31 days. The per-minute series and the
#: per-EV state grow with the window; a longer run is almost surely a typo
#: (e.g. an end minute given in seconds).
MAX_WINDOW_MINUTES = 31 * 1440


def is_parquet(path: str | PathLike[str]) -> bool:
    """True for a ``.parquet`` / ``.pq`` file name (a TLC trip-record file)."""
    return Path(path).suffix.lower() in (".parquet", ".pq")


def check_window(start_minute: int, end_minute: int, *,
                 max_minutes: int = MAX_WINDOW_MINUTES) -> None:
    """Raise if the simulated window is empty, negative or implausibly long.

    Parameters
    ----------
    start_minute, end_minute : int
        Window ``[start_minute, end_minute)`` in absolute minutes [min].
    max_minutes : int, default MAX_WINDOW_MINUTES
        Longest accepted window [min].

    Raises
    ------
    InvalidInputError
        Naming ``end_minute`` and the fix.
    """
    if end_minute <= start_minute:
        raise InvalidInputError(
            f"end_minute = {end_minute} must be after start_minute = {start_minute} [min]; "
            "give an end after the start."
        )
    if end_minute - start_minute > max_minutes:
        raise InvalidInputError(
            f"end_minute = {end_minute}: the window of {end_minute - start_minute} min is "
            f"longer than {max_minutes} min ({max_minutes // 1440} days); give an end "
            "within that (e.g. 48:00 for the paper's 42-hour run)."
        )


def load_demand_file(
    path: str | PathLike[str],
    *,
    start_minute: int,
    end_minute: int,
    n_areas: int,
    date: str | None = None,
    seed: int | None = None,
    sample_fraction: float | None = None,
    sampling: str | None = None,
    minute_origin: int | None = None,
) -> tuple[Demand, dict[str, Any]]:
    """Read a demand CSV or a TLC parquet file for the window of a run.

    Parameters
    ----------
    path : str or path-like
        A demand CSV (:func:`~ridecharge.demand.load_demand_csv`) or a TLC
        trip-record parquet (:func:`~ridecharge.demand.load_tlc_parquet`).
    start_minute, end_minute : int
        Window of the TLC trips kept [absolute min]; a CSV is read whole.
    n_areas : int
        Areas of the network (CSV labels must be in ``1..n_areas``).
    date : str, optional
        Day 0 of a TLC parquet (required for one).
    seed : int, optional
        Seed of the TLC sub-sampling (required unless ``sample_fraction`` is 1).
    sample_fraction : float, optional
        Share of TLC trips kept (default :data:`DEFAULT_SAMPLE_FRACTION`).
        Only for a parquet file.
    sampling : {"bernoulli", "paper-rounding"}, optional
        Sub-sampling rule of a parquet file (default ``"bernoulli"``).
    minute_origin : int, optional
        Clock minute of the CSV's minute 0 [min after 00:00 of day 0]
        (:func:`~ridecharge.demand.load_demand_csv`); only for a CSV file.

    Returns
    -------
    demand : Demand
    info : dict
        JSON-able description: ``source``, ``requests``; for a parquet also
        ``date``, ``sample_seed``, ``sample_fraction``, ``sampling`` and
        ``drops`` (the :class:`~ridecharge.demand.DropReport`).

    Raises
    ------
    FileNotFoundError
        If ``path`` is not a file.
    InvalidInputError
        If the file cannot be read as demand (the message names the column
        or the option), ``date`` is missing for a parquet file, or a
        sampling option is given for a CSV file.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"no such file {str(path)!r}; give a demand CSV or a TLC "
                                ".parquet file")
    if not is_parquet(path):
        if sample_fraction is not None or sampling is not None:
            raise InvalidInputError(
                f"sample_fraction/sampling apply to a TLC parquet demand, but {str(path)!r} is "
                "a demand CSV (its rows are the requests); leave them out."
            )
        demand = _read(load_demand_csv, path, n_areas=n_areas, minute_origin=minute_origin)
        return demand, {"source": demand.source, "requests": len(demand)}
    if date is None:
        raise InvalidInputError(f"a TLC parquet demand ({str(path)!r}) needs its date: day 0 "
                                "of the window as YYYY-MM-DD (e.g. 2022-03-01).")
    fraction = DEFAULT_SAMPLE_FRACTION if sample_fraction is None else float(sample_fraction)
    rule = "bernoulli" if sampling is None else sampling
    if rule not in SAMPLING_METHODS:
        raise InvalidInputError(f"sampling = {rule!r} is invalid; choose one of "
                                f"{', '.join(SAMPLING_METHODS)}.")
    demand, report = _read(
        load_tlc_parquet, path, date=date, start_minute=start_minute, end_minute=end_minute,
        sample_fraction=fraction, sampling=rule,
        rng=None if seed is None else np.random.default_rng(seed),
    )  # fmt: skip
    info = {"source": f"tlc:{path.name}", "date": str(date), "sample_seed": seed,
            "sample_fraction": fraction, "sampling": rule, "requests": len(demand),
            "drops": report.to_dict()}  # fmt: skip
    return demand, info


def _read(reader: Any, path: Path, **kwargs: Any) -> Any:
    """Call a reader; errors of the file format become one InvalidInputError."""
    import pandas as pd
    import pyarrow as pa

    try:
        return reader(path, **kwargs)
    except InvalidInputError:
        raise
    except (pa.ArrowException, pd.errors.ParserError, pd.errors.EmptyDataError,
            UnicodeDecodeError, ValueError) as error:  # fmt: skip
        raise InvalidInputError(f"cannot read {str(path)!r}: {error}") from None


def check_demand(
    demand: Demand,
    start_minute: int,
    end_minute: int,
    *,
    min_requests: int = MIN_REQUESTS,
    allow_empty: bool = False,
    source: str = "the demand",
    drops: dict[str, int] | None = None,
) -> None:
    """Raise if a loaded demand does not fit the simulated window.

    Parameters
    ----------
    demand : Demand
        As loaded (before the simulation crops it to its window).
    start_minute, end_minute : int
        Simulated window ``[start_minute, end_minute)`` [absolute min].
    min_requests : int, default MIN_REQUESTS
        Fewest requests accepted unless ``allow_empty``.
    allow_empty : bool, default False
        Accept a demand with fewer than ``min_requests`` requests.
    source : str
        How to name the demand in the message (e.g. the file name).
    drops : dict, optional
        The loader's drop report, quoted in the message of an empty day.

    Raises
    ------
    InvalidInputError
        If no request lies in the window (a file counted from another time
        origin, or a wrong window) or the window holds fewer than
        ``min_requests`` requests; the message names the field and the fix.
        Requests partly outside the window are not an error here: the
        simulation warns with their counts and ``summary.json`` reports the
        requests read, in the window and simulated.
    """
    check_window(start_minute, end_minute)
    outside = (demand.minute < start_minute) | (demand.minute >= end_minute)
    n_inside = len(demand) - int(outside.sum())
    if len(demand) and n_inside == 0:
        raise InvalidInputError(
            f"{source}: none of the {len(demand)} requests lies in the simulated window "
            f"[{start_minute}, {end_minute}) (they span minutes {int(demand.minute.min())}.."
            f"{int(demand.minute.max())}); if the file counts minutes from another time than "
            "00:00 of day 0, declare it (--minute-origin HH:MM or a minute_origin column), "
            "or move the window (--start/--end)."
        )
    if n_inside < min_requests and not allow_empty:
        detail = ""
        if drops is not None:
            reasons = {k: v for k, v in drops.items() if v and k not in ("input_rows", "kept",
                                                                           "dropped")}
            detail = f" (of {drops.get('input_rows', 0)} input rows, dropped: {reasons or 'none'})"
        raise InvalidInputError(
            f"{source}: only {n_inside} requests in the window [{start_minute}, "
            f"{end_minute}){detail}, fewer than {min_requests}; check the date, the window "
            "and the file (a sparse TLC file needs a larger sample_fraction), or allow an "
            "empty day explicitly (--allow-empty)."
        )
