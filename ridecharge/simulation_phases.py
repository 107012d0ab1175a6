"""The records passed between the phases of a simulated minute.

:class:`MinuteState` (the minute in progress) and :class:`SlotDraft` (one
fleet's slot game of the minute and its dispatch bookkeeping) are what
:meth:`ridecharge.simulation.Simulation.begin_minute`,
:meth:`~ridecharge.simulation.Simulation.build_slot`,
:meth:`~ridecharge.simulation.Simulation.finish_slot` and
:meth:`~ridecharge.simulation.Simulation.end_minute` exchange (re-exported
by :mod:`ridecharge.simulation`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd

from gnep.exceptions import InvalidInputError
from ridecharge.fleet import CHARGING, AdvanceReport, Fleet
from ridecharge.slot_builder import SlotArrays

__all__ = [
    "Dispatched",
    "MinuteState",
    "RideOutcomes",
    "SlotDraft",
    "check_slot_result",
    "dispatch_slot",
]


@dataclass(frozen=True, eq=False)
class SlotDraft:
    """One fleet's slot game of one minute, with what its dispatch needs.

    Built by :meth:`ridecharge.simulation.Simulation.build_slot`; pass it,
    with a :class:`~ridecharge.slot.SlotResult` of ``instance``, to
    :meth:`~ridecharge.simulation.Simulation.finish_slot`.

    Attributes
    ----------
    minute : int
        Absolute minute [min].
    row : int
        Row of the minute in the simulation's window.
    rides : ndarray of int, shape (p,)
        Ride ids of the instance's ride columns (in column order).
    instance : SlotInstance
        The slot game (rows: ``evs``; columns: ``rides``, then the charge
        requests ``req_station``).
    arrays : SlotArrays
        Candidates, rows, sharing detours and kept charge requests.
    """

    minute: int
    row: int
    rides: np.ndarray
    instance: Any
    arrays: SlotArrays

    @property
    def evs(self) -> np.ndarray:
        """EV index of each instance row (shape (m,))."""
        return self.arrays.cand[self.arrays.rows]

    @property
    def req_station(self) -> np.ndarray:
        """Station of each charge column of the instance (shape (q,))."""
        return self.arrays.req_station

    @property
    def n_rides(self) -> int:
        """Ride columns ``p``."""
        return int(self.rides.size)

    @property
    def n_charges(self) -> int:
        """Charge columns ``q``."""
        return int(self.arrays.req_station.size)

    @property
    def shared_rows(self) -> np.ndarray:
        """Bool per instance row: a busy EV that may take a shared rider."""
        return self.arrays.rows >= self.arrays.n_base


@dataclass(eq=False)
class MinuteState:
    """The minute in progress of a :class:`Simulation`, filled in by its phases.

    Returned by :meth:`Simulation.begin_minute` and passed back to the later
    phases; a working record (not frozen: :meth:`Simulation.build_slot`,
    :meth:`Simulation.finish_slot` fill it in), read it but do not set it.

    Attributes
    ----------
    row : int
        Row of the minute in the window.
    minute : int
        Absolute minute [min].
    rides : ndarray of int
        Ride ids of the minute: re-offered declined rides, then new ones.
    new_rides : int
        New ride requests of the minute.
    advance : AdvanceReport
        The fleet's advance of the minute.
    charge_requests : int
        Charge requests given to :meth:`Simulation.build_slot`.
    served, missed, charges : int
        Rides served and missed, charges assigned (after
        :meth:`Simulation.finish_slot`).
    mean_ride_incentive, mean_charge_incentive : float
        Mean incentive of the assigned requests [-] (nan if none).
    built, finished : bool
        Whether the slot was built / finished.
    draft : SlotDraft or None
        The draft :meth:`Simulation.build_slot` returned.
    """

    row: int
    minute: int
    rides: np.ndarray
    new_rides: int
    advance: AdvanceReport
    charge_requests: int = 0
    served: int = 0
    missed: int = 0
    charges: int = 0
    mean_ride_incentive: float = math.nan
    mean_charge_incentive: float = math.nan
    built: bool = False
    finished: bool = False
    draft: SlotDraft | None = None


#: Fields of a slot result that finish_slot reads (dispatch and the slots table).
_RECORDED = ("ride_ev", "charge_ev", "ride_incentive", "charge_incentive", "nit", "converged",
             "status", "certified", "ni_gap")


def check_slot_result(draft: SlotDraft, result: Any) -> None:
    """Check that a slot result fits the draft's instance (what finish_slot reads).

    Parameters
    ----------
    draft : SlotDraft
    result : SlotResult
        ``ride_ev`` (p,) and ``charge_ev`` (q,) with instance rows or -1,
        ``ride_incentive`` (p,), ``charge_incentive`` (q,).

    Raises
    ------
    gnep.exceptions.InvalidInputError
        Naming the field whose shape or rows do not fit.
    """
    missing = [name for name in _RECORDED if not hasattr(result, name)]
    if missing:
        raise InvalidInputError(
            f"finish_slot: result has no {', '.join(missing)}; pass a SlotResult (or an "
            "object with its fields: the slots table records them).")
    m = int(draft.arrays.rows.size)
    for name, size in (("ride_ev", draft.n_rides), ("charge_ev", draft.n_charges)):
        value = np.asarray(getattr(result, name))
        if value.shape != (size,):
            raise InvalidInputError(
                f"finish_slot: result.{name} has shape {value.shape}, the draft's instance "
                f"needs ({size},); pass the SlotResult of draft.instance.")
        if value.size and (value.min() < -1 or value.max() >= m):
            raise InvalidInputError(
                f"finish_slot: result.{name} holds rows outside -1..{m - 1} of the instance.")
    for name, size in (("ride_incentive", draft.n_rides),
                       ("charge_incentive", draft.n_charges)):
        if np.shape(getattr(result, name)) != (size,):
            raise InvalidInputError(
                f"finish_slot: result.{name} has shape {np.shape(getattr(result, name))}, "
                f"need ({size},).")


def _finite_mean(values: np.ndarray) -> float:
    """Mean of the finite entries (nan if none)."""
    total = float(np.add.reduce(values))
    if math.isfinite(total):
        return total / values.size
    finite = values[np.isfinite(values)]
    return float(np.add.reduce(finite)) / finite.size if finite.size else math.nan


@dataclass(frozen=True, eq=False)
class RideOutcomes:
    """Outcome of each ride request of the window (arrays filled as the minutes run).

    Attributes
    ----------
    served : ndarray of bool
    ev : ndarray of int
        EV that serves the ride (-1: not served).
    assigned_minute : ndarray of int
        Absolute minute of the assignment [min] (-1: not served).
    incentive : ndarray
        Ride incentive of the assignment [USD] (nan: not served).
    shared : ndarray of bool
        Picked up by an EV already carrying riders.
    declines : ndarray of int
        Times an assigned EV declined the ride (compliance).
    assignments : ndarray of int
        Accepted assignments (at most 1).
    """

    served: np.ndarray
    ev: np.ndarray
    assigned_minute: np.ndarray
    incentive: np.ndarray
    shared: np.ndarray
    declines: np.ndarray
    assignments: np.ndarray

    @classmethod
    def empty(cls, n_rides: int) -> RideOutcomes:
        """Outcomes of ``n_rides`` rides, none served yet."""
        return cls(
            served=np.zeros(n_rides, dtype=bool),
            ev=np.full(n_rides, -1, dtype=np.int64),
            assigned_minute=np.full(n_rides, -1, dtype=np.int64),
            incentive=np.full(n_rides, np.nan),
            shared=np.zeros(n_rides, dtype=bool),
            declines=np.zeros(n_rides, dtype=np.int64),
            assignments=np.zeros(n_rides, dtype=np.int64),
        )

    def frame(self, n: int, minute: np.ndarray, origin: np.ndarray, dest: np.ndarray,
              willing: np.ndarray, bid: np.ndarray) -> pd.DataFrame:
        """The rides table of the first ``n`` rides (columns ``RIDE_COLUMNS``)."""
        return pd.DataFrame({
            "ride": np.arange(n),
            "minute": minute[:n],
            "origin": origin[:n],
            "destination": dest[:n],
            "willing": willing[:n],
            "bid": bid[:n],
            "served": self.served[:n],
            "ev": self.ev[:n],
            "assigned_minute": self.assigned_minute[:n],
            "incentive": self.incentive[:n],
            "shared": self.shared[:n],
            "declines": self.declines[:n],
        })  # fmt: skip


@dataclass(frozen=True, eq=False)
class Dispatched:
    """What :func:`dispatch_slot` did.

    Attributes
    ----------
    served, charges : int
        Rides and charge requests accepted and dispatched.
    mean_ride_incentive, mean_charge_incentive : float
        Mean incentive of the dispatched requests [USD] (nan if none).
    declined : ndarray of int
        Ride ids whose assigned EV declined (compliance).
    """

    served: int
    charges: int
    mean_ride_incentive: float
    mean_charge_incentive: float
    declined: np.ndarray


def dispatch_slot(fleet: Fleet, draft: SlotDraft, result: Any,
                  comply: Callable[[int], np.ndarray | None], outcomes: RideOutcomes,
                  ride_origin: np.ndarray, ride_dest: np.ndarray, ride_willing: np.ndarray,
                  station_area: np.ndarray, interrupt: bool) -> Dispatched:
    """Dispatch a solved slot: rides (fresh or shared pickups), then charge requests.

    Parameters
    ----------
    fleet : Fleet
        Updated in place (assignments, shared pickups, charge trips).
    draft : SlotDraft
    result : SlotResult
        For ``draft.instance`` (``ride_ev``, ``charge_ev``: instance rows or -1).
    comply : callable
        ``comply(n)``: acceptance draws of ``n`` assignments (``None``: all
        accept); called for the rides, then for the charges.
    outcomes : RideOutcomes
        Updated in place for the accepted rides.
    ride_origin, ride_dest, ride_willing : ndarray
        The window's rides (by ride id).
    station_area : ndarray of int
        Area of each station.
    interrupt : bool
        ``Scenario.interrupt_charging``: an assigned charging EV stops charging.

    Returns
    -------
    Dispatched
    """
    rides = draft.rides
    arrays = draft.arrays
    rows, cand, n_base = arrays.rows, arrays.cand, arrays.n_base
    mean_ride = mean_charge = math.nan
    charges = 0
    declined = np.zeros(0, dtype=np.int64)
    ride_row = result.ride_ev
    assigned = (ride_row >= 0).nonzero()[0]
    accept = comply(assigned.size)
    if accept is not None:
        declined = rides[assigned[~accept]]
        assigned = assigned[accept]
    if assigned.size:
        pos = rows[ride_row[assigned]]
        evs = cand[pos]
        ids = rides[assigned]
        incentive = result.ride_incentive[assigned]
        shared = pos >= n_base
        if np.count_nonzero(shared):
            detour = arrays.detour
            if detour is None:  # rows past n_base exist only with sharing rows
                raise RuntimeError("a shared pickup was assigned without sharing detours")
            fresh = ~shared
            s_pos = pos[shared] - n_base
            fleet.join_ride(evs[shared], detour[s_pos, assigned[shared]], ride_willing[ids[shared]])
            outcomes.shared[ids] = shared
            ev_f, id_f = evs[fresh], ids[fresh]
        else:
            ev_f, id_f = evs, ids
        if ev_f.size:
            if interrupt:
                fleet.stop_charging(ev_f[fleet.status[ev_f] == CHARGING])
            fleet.assign_ride(ev_f, ride_origin[id_f], ride_dest[id_f], ride_willing[id_f])
        outcomes.served[ids] = True
        outcomes.ev[ids] = evs
        outcomes.assigned_minute[ids] = draft.minute
        outcomes.incentive[ids] = incentive
        outcomes.assignments[ids] += 1
        mean_ride = _finite_mean(incentive)
    charge_row = result.charge_ev
    if charge_row.size:
        got = (charge_row >= 0).nonzero()[0]
        accept = comply(got.size)
        if accept is not None:
            got = got[accept]
        if got.size:
            evs = cand[rows[charge_row[got]]]
            st = arrays.req_station[got]
            fleet.assign_charge(evs, st, station_area[st])
            charges = int(got.size)
            mean_charge = _finite_mean(result.charge_incentive[got])
    return Dispatched(int(assigned.size), charges, mean_ride, mean_charge, declined)
