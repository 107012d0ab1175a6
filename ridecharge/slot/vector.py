"""The slot game's stacked vector ``z = [x_R, x_C | y_R | y_C]`` over feasible pairs.

Shared by the certificates (:mod:`ridecharge.slot.certificates`) and the
:mod:`gnep` adapter (:mod:`ridecharge.slot.adapter`): blocks of absent
players are omitted, infeasible pairs carry no variable (module docstring
of :mod:`ridecharge.slot`, "Variables of the game").
"""

from __future__ import annotations

from typing import Any

import numpy as np

from gnep.exceptions import InvalidInputError
from ridecharge.assignment import assignment_matrix
from ridecharge.slot.instance import SlotInstance

__all__ = ["slot_unstack", "slot_vector"]


def _pair_incidence(m: int, n_requests: int, evs: np.ndarray, requests: np.ndarray) -> Any:
    import scipy.sparse as sp

    k = evs.size
    ones = np.ones(k)
    return sp.vstack(
        [
            sp.csr_array((ones, (evs, np.arange(k))), shape=(m, k)),
            sp.csr_array((ones, (requests, np.arange(k))), shape=(n_requests, k)),
        ]
    ).tocsr()


def _slot_blocks(instance: SlotInstance, incentives: bool, ev_player: bool) -> dict[str, Any]:
    """Slices of the stacked vector ``z = [x_R, x_C | y_R | y_C]`` (feasible pairs)."""
    n_r = instance.ride_pairs[0].size
    n_c = instance.charge_pairs[0].size
    n_x = n_r + n_c
    start = n_x
    yr = yc = None
    if incentives and ev_player:
        yr = slice(start, start + n_r)
        start += n_r
    if incentives:
        yc = slice(start, start + n_c)
        start += n_c
    return {
        "x": slice(0, n_x),
        "yr": yr,
        "yc": yc,
        "n": start,
        "with_charge": bool(incentives),
    }


def slot_vector(
    instance: SlotInstance,
    request_ev: np.ndarray,
    y_ride: np.ndarray,
    y_charge: np.ndarray,
    *,
    incentives: bool = True,
    ev_player: bool = True,
) -> np.ndarray:
    """Stack an integral point into :func:`slot_game`'s vector.

    Parameters
    ----------
    instance : SlotInstance
    request_ev : ndarray of int, shape (p + q,)
        EV per request ``[rides | charges]``, ``-1`` unserved.
    y_ride, y_charge : ndarray, shapes (m, p) and (m, q)
        Incentives [USD].
    incentives, ev_player : bool
        Which players take part.

    Returns
    -------
    ndarray
        ``z = [x_R, x_C, y_R, y_C]`` over feasible pairs in row-major order
        (blocks of absent players omitted).

    Raises
    ------
    InvalidInputError
        If the assignment uses an infeasible pair.
    """
    m, p = instance.n_evs, instance.n_rides
    rr, rj = instance.ride_pairs
    cr, cj = instance.charge_pairs
    ev = np.asarray(request_ev, dtype=np.intp)
    if ev.shape == (p + instance.n_charges,) and (ev.size == 0 or ev.max() < m):
        # straight from the request vector (no dense (m, p + q) matrix): the same values
        served = np.flatnonzero(ev >= 0)
        if not instance.feasible[ev[served], served].all():
            raise InvalidInputError("request_ev: assigns an infeasible pair; use -1 (unserved)")
        parts = [(ev[rj] == rr).astype(float), (ev[cj + p] == cr).astype(float)]
    else:
        x = assignment_matrix(request_ev, m)
        if (x[~instance.feasible] != 0).any():
            raise InvalidInputError("request_ev: assigns an infeasible pair; use -1 (unserved)")
        parts = [x[rr, rj], x[cr, cj + p]]
    if incentives and ev_player:
        parts.append(np.asarray(y_ride, dtype=float)[rr, rj])
    if incentives:
        parts.append(np.asarray(y_charge, dtype=float)[cr, cj])
    return np.concatenate(parts)


def slot_unstack(
    instance: SlotInstance, z: np.ndarray, *, incentives: bool = True, ev_player: bool = True
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Inverse of :func:`slot_vector` for a general (possibly fractional) ``z``.

    Returns
    -------
    x : ndarray, shape (m, p + q)
        Assignment, 0 on infeasible pairs.
    y_ride : ndarray, shape (m, p)
        Ride incentives; ``clip(w)`` on infeasible pairs (0 without the EV
        player) [USD].
    y_charge : ndarray, shape (m, q)
        Charge incentives; ``clip(0, l_min, l_max)`` off the vector [USD].
    """
    blocks = _slot_blocks(instance, incentives, ev_player)
    m, p, q = instance.n_evs, instance.n_rides, instance.n_charges
    rr, rj = instance.ride_pairs
    cr, cj = instance.charge_pairs
    z = np.asarray(z, dtype=float)
    x = np.zeros((m, p + q))
    xz = z[blocks["x"]]
    x[rr, rj] = xz[: rr.size]
    x[cr, cj + p] = xz[rr.size :]
    if blocks["yr"] is not None:
        y_ride = instance.ride_best_incentive.copy()
        y_ride[rr, rj] = z[blocks["yr"]]
    else:
        y_ride = np.zeros((m, p))
    y_charge = np.full((m, q), instance.charge_rest if incentives else 0.0)
    if blocks["yc"] is not None:
        y_charge[cr, cj] = z[blocks["yc"]]
    return x, y_ride, y_charge
