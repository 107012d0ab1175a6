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
from dataclasses import dataclass
from typing import Any

import numpy as np

from gnep.exceptions import InvalidInputError
from ridecharge.fleet import AdvanceReport
from ridecharge.slot_builder import SlotArrays

__all__ = ["MinuteState", "SlotDraft", "check_slot_result"]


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
