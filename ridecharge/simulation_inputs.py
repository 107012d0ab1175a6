"""Inputs of a simulation: network, PV profile and the window's ride requests, checked.

Split out of :mod:`ridecharge.simulation` (issue 14); the rules are those of
its module docstring.
"""

from __future__ import annotations

import warnings
from typing import Any

import numpy as np

from gnep.exceptions import InvalidInputError
from ridecharge.network import Network, paper_network
from ridecharge.scenario import Scenario

__all__ = ["build_network", "check_window", "pv_per_minute", "window_rides"]


def build_network(scenario: Scenario) -> Network:
    """The scenario's network: the paper's 9 areas, or its ``network_edges``."""
    if scenario.network_edges is None:
        return paper_network(edge_minutes=float(scenario.edge_minutes))
    return Network(scenario.n_areas, scenario.network_edges, float(scenario.edge_minutes))


def pv_per_minute(pv: np.ndarray, minutes: np.ndarray) -> np.ndarray:
    """The normalized PV value of each simulated minute (1440 values repeat daily).

    Raises
    ------
    gnep.exceptions.InvalidInputError
        If ``pv`` is not a 1-D profile in [0, 1] covering the window.
    """
    pv = np.asarray(pv, dtype=float)
    if pv.ndim != 1:
        raise InvalidInputError(f"pv must be 1-D (per-minute profile), got shape {pv.shape}.")
    if not np.all(np.isfinite(pv)) or pv.min(initial=0.0) < 0 or pv.max(initial=0.0) > 1:
        raise InvalidInputError(
            "pv must be a normalized profile with finite values in [0, 1]; scale it by its peak.")
    if pv.size == 1440:
        return pv[minutes % 1440]
    if pv.size >= minutes[-1] + 1:
        return pv[minutes]
    raise InvalidInputError(
        f"pv has {pv.size} values: pass 1440 (one day, repeated) or at least "
        f"end_minute = {minutes[-1] + 1} (absolute minutes).")


def check_window(minute: np.ndarray, keep: np.ndarray, sc: Scenario) -> None:
    """No request in the window is an error; requests outside it a warning with counts."""
    n = minute.size
    inside = int(np.count_nonzero(keep))
    if n == 0 or inside == n:
        return
    before = int(np.count_nonzero(minute < sc.start_minute))
    after = n - inside - before
    where = (f"requests span absolute minutes {int(minute.min())}..{int(minute.max())}, the "
             f"window is [{sc.start_minute}, {sc.end_minute})")
    if inside == 0:
        raise InvalidInputError(
            f"demand: none of the {n} requests falls in the simulated window ({where}). If the "
            "file counts minutes from another time than 00:00 of day 0, declare it "
            "(--minute-origin HH:MM, or a minute_origin column), or move the window.")
    warnings.warn(
        f"demand: {n - inside} of {n} requests fall outside the simulated window and are "
        f"not simulated ({before} before, {after} after; {where}).", stacklevel=4)


def window_rides(demand: Any, scenario: Scenario,
                 n_areas: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The window's ride requests, checked, in (minute, origin, destination) order.

    Parameters
    ----------
    demand : Demand
        Sorted absolute ``minute`` [min], ``origin``, ``destination`` (area
        indices ``0..n_areas-1``).
    scenario : Scenario
        Its ``[start_minute, end_minute)`` window.
    n_areas : int
        Areas of the network.

    Returns
    -------
    minute, origin, destination : ndarray of int
        The requests inside the window.

    Raises
    ------
    gnep.exceptions.InvalidInputError
        On malformed or unsorted demand, areas outside the network, or no
        request in the window (requests outside it only warn).
    """
    sc = scenario
    minute = np.asarray(demand.minute, dtype=np.int64)
    origin = np.asarray(demand.origin, dtype=np.int64)
    dest = np.asarray(demand.destination, dtype=np.int64)
    if not (minute.shape == origin.shape == dest.shape) or minute.ndim != 1:
        raise InvalidInputError("demand.minute, origin and destination must be 1-D of equal "
                                "length.")
    if minute.size and np.any(np.diff(minute) < 0):
        raise InvalidInputError("demand.minute must be sorted (non-decreasing).")
    for name, arr in (("origin", origin), ("destination", dest)):
        if arr.size and (arr.min() < 0 or arr.max() >= n_areas):
            raise InvalidInputError(
                f"demand.{name} holds areas outside 0..{n_areas - 1}; map zones to "
                "area indices first.")
    keep = (minute >= sc.start_minute) & (minute < sc.end_minute)
    check_window(minute, keep, sc)
    # Rides in (minute, origin, destination) order: per-request random draws
    # (bids, willingness) and the slot's ride order then depend on the
    # requests, not on the order of rows within a minute of the input.
    order = np.lexsort((dest[keep], origin[keep], minute[keep]))
    return minute[keep][order], origin[keep][order], dest[keep][order]
