"""Capacity prices (LP duals with HiGHS) and the variational equilibrium's joint LP.

Prices
------
Operator ``k``'s best response, relaxed, is the LP ``min sum (c - y - M) x``
over its own set given the others (:mod:`ridecharge.compete.game`): EV
rows, ride rows, charge rows ``<= 1 - others``, station rows
``<= free_s - others``. Its *capacity price* at station ``s`` is minus the
HiGHS dual (``ineqlin.marginals``) of the station row: what one more
charger would lower its cost by [the operator's cost units per charger]. It
is ``>= 0``; 0 at a station whose row does not bind (or unlimited, or where
the operator has no pair).

Units and the big-M: the cost counts ``-M`` per served request (the
lexicographic objective, :attr:`CompeteInstance.big_m`), and costs in hops
minus incentives in USD (the paper adds them). A charger that lets the
operator serve one more request is worth about ``M`` plus the net saving.
We report the raw dual (``price``) and its split
``price = requests * M + net``: ``requests = round(price / M)`` (the extra
requests one charger serves, 0 or 1 in practice) and ``net`` the rest in
hops/USD. The split is exact when ``|net| < M / 2``, which holds whenever
the extra charger moves fewer than about ``K/2`` assignments (``M`` exceeds
``K`` times the range of the effective costs).

Duals of degenerate LPs are not unique (a charger that just suffices is
worth anything between the loss of one fewer and the gain of one more);
HiGHS's dual simplex returns one vertex of the dual set. Whether a point
is a *variational* equilibrium (common multipliers exist) is therefore
decided by :func:`gnep.verify` on :func:`operators_game`, not by comparing
the reported prices.

Variational equilibrium
-----------------------
With the incentives fixed the operators' costs are linear and ``X`` is a
polyhedron: a variational equilibrium solves ``min sum_k (c^k - y^k - M)
x^k`` over ``X`` (the VI of a linear map over a polyhedron is this LP). Its
constraint matrix is a bipartite matching plus capacities on disjoint
groups of columns, a network matrix: totally unimodular, so the simplex
vertex is integral (checked). The station rows' duals are the common
capacity prices.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import scipy.sparse as sp
from scipy.optimize import linprog

from gnep.exceptions import InfeasibleError, SolverError
from ridecharge.compete.instance import CompeteInstance

if TYPE_CHECKING:
    from ridecharge.compete.game import _Layout

__all__ = ["LPPoint", "operator_prices", "split_price", "variational_point"]

#: Entries of an LP vertex within this of 0 or 1 count as integral.
INTEGRAL_TOL: float = 1e-9


@dataclass(frozen=True)
class LPPoint:
    """An LP solution of :func:`operator_prices` or :func:`variational_point`.

    Attributes
    ----------
    x : ndarray
        The vertex (over the player's or all operators' feasible pairs).
    value : float
        Optimal value [the operators' cost units].
    station_price : ndarray, shape (S,)
        Capacity price per station [cost units per charger], ``>= 0``.
    request_price : ndarray, shape (q,)
        Price of each charge-request row (one more "copy" of the request).
    integral : bool
        Whether ``x`` is 0/1 within :data:`INTEGRAL_TOL`.
    """

    x: np.ndarray
    value: float
    station_price: np.ndarray
    request_price: np.ndarray
    integral: bool


def _linprog(c: np.ndarray, A: sp.csr_array, b: np.ndarray, what: str) -> tuple:
    res = linprog(c, A_ub=A, b_ub=b, bounds=(0.0, None), method="highs-ds")
    if res.status != 0:
        raise SolverError(f"{what}: HiGHS returned status {res.status}: {res.message}")
    return res.x, float(res.fun), -np.asarray(res.ineqlin.marginals, dtype=float)


def _own_lp(lay: _Layout, k: int, cost: np.ndarray, z: np.ndarray) -> LPPoint:
    """Operator ``k``'s relaxed best response given the others' ``x`` in ``z``."""
    inst = lay.inst
    rows = lay.own_rows(k)
    charge_rows = lay.used_charge_rows(k)
    station_rows = lay.used_station_rows(k)
    col_use = np.zeros(inst.n_charges)
    st_use = np.zeros(inst.n_stations)
    for ell in range(inst.n_operators):
        if ell != k:
            xl = np.asarray(z[lay.x[ell]], dtype=float)
            col_use += lay.col_sum[ell] @ xl
            st_use += lay.station_sum[ell] @ xl
    b = np.concatenate([np.ones(rows.shape[0]), 1.0 - col_use[charge_rows],
                        inst.free_chargers[station_rows] - st_use[station_rows]])
    if (b < -INTEGRAL_TOL).any():
        raise InfeasibleError(
            f"operator {inst.names[k]!r}: the others exceed a charge request or a station's "
            "free chargers; its set is empty")
    A = sp.vstack([rows, lay.col_sum[k][charge_rows], lay.station_sum[k][station_rows]]).tocsr()
    x, value, duals = _linprog(cost, A, np.maximum(b, 0.0), f"operator {inst.names[k]!r} LP")
    n0 = rows.shape[0]
    request_price = np.zeros(inst.n_charges)
    request_price[charge_rows] = duals[n0: n0 + charge_rows.size]
    station_price = np.zeros(inst.n_stations)
    station_price[station_rows] = duals[n0 + charge_rows.size:]
    integral = bool(np.all(np.minimum(np.abs(x), np.abs(x - 1.0)) <= INTEGRAL_TOL))
    return LPPoint(x, value, station_price, request_price, integral)


def operator_prices(
    inst: CompeteInstance,
    request_evs: list[np.ndarray],
    y_rides: list[np.ndarray],
    y_charges: list[np.ndarray],
) -> list[LPPoint]:
    """Each operator's own LP at a point: its best-response value and capacity prices.

    Parameters
    ----------
    inst : CompeteInstance
    request_evs, y_rides, y_charges : lists, one entry per operator
        The point (as :func:`ridecharge.compete.compete_vector` takes it).

    Returns
    -------
    list of LPPoint
        Per operator (an operator without a feasible pair gets an empty
        point with value 0 and prices 0).

    Raises
    ------
    InfeasibleError
        If the point violates the shared constraint.
    SolverError
        If HiGHS fails.
    """
    from ridecharge.compete.game import _Layout, compete_vector

    lay = _Layout(inst)
    z = compete_vector(inst, request_evs, y_rides, y_charges)
    out = []
    for k, pr in enumerate(lay.pairs):
        if pr.size == 0:
            out.append(LPPoint(np.zeros(0), 0.0, np.zeros(inst.n_stations),
                               np.zeros(inst.n_charges), True))
            continue
        y = np.concatenate([z[lay.yr[k]], z[lay.yc[k]]])
        cost = _pair_cost(inst, lay, k) - y
        out.append(_own_lp(lay, k, cost, z))
    return out


def _pair_cost(inst: CompeteInstance, lay: _Layout, k: int) -> np.ndarray:
    op, pr = inst.operators[k], lay.pairs[k]
    return np.concatenate([
        op.ride_cost[pr.evs[: pr.n_rides], pr.requests[: pr.n_rides]],
        op.charge_cost[pr.evs[pr.n_rides:], pr.charge_col]]) - inst.big_m


def variational_point(
    inst: CompeteInstance, y_rides: list[np.ndarray], y_charges: list[np.ndarray]
) -> tuple[list[np.ndarray], LPPoint]:
    """The operators' variational equilibrium for fixed incentives: one joint LP (HiGHS).

    Parameters
    ----------
    inst : CompeteInstance
    y_rides, y_charges : lists of ndarray, shapes (m_k, p_k) and (m_k, q)
        The fixed incentives [USD].

    Returns
    -------
    request_evs : list of ndarray of int, shape (p_k + q,)
        The VE's assignment per operator (rounded from the vertex; check
        ``point.integral``).
    point : LPPoint
        The joint vertex over the stacked ``x``, the potential's value and
        the common capacity prices ``station_price``.

    Raises
    ------
    SolverError
        If HiGHS fails.
    """
    from ridecharge.compete.game import _Layout, shared_polyhedron

    lay = _Layout(inst)
    request_evs = [np.full(op.n_rides + op.n_charges, -1, dtype=np.intp)
                   for op in inst.operators]
    if lay.n_x == 0:
        return request_evs, LPPoint(np.zeros(0), 0.0, np.zeros(inst.n_stations),
                                    np.zeros(inst.n_charges), True)
    cost = np.concatenate([
        _pair_cost(inst, lay, k) - np.concatenate([
            np.asarray(y_rides[k])[pr.evs[: pr.n_rides], pr.requests[: pr.n_rides]],
            np.asarray(y_charges[k])[pr.evs[pr.n_rides:], pr.charge_col]])
        for k, pr in enumerate(lay.pairs)])
    A, b, n_cols, n_st = shared_polyhedron(lay)
    x, value, duals = _linprog(cost, A, b, "variational equilibrium LP")
    n0 = A.shape[0] - n_cols - n_st
    request_price = duals[n0: n0 + n_cols]
    station_price = np.zeros(inst.n_stations)
    station_price[lay.finite_stations] = duals[n0 + n_cols:]
    integral = bool(np.all(np.minimum(np.abs(x), np.abs(x - 1.0)) <= INTEGRAL_TOL))
    for k, pr in enumerate(lay.pairs):
        sel = np.flatnonzero(x[lay.x[k]] > 0.5)
        request_evs[k][pr.requests[sel]] = pr.evs[sel]
    return request_evs, LPPoint(x, value, station_price, request_price, integral)


def split_price(price: np.ndarray, big_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Split a capacity price into ``requests * M + net`` (module docstring).

    Parameters
    ----------
    price : ndarray
        Prices [cost units per charger].
    big_m : float
        ``M`` of the instance.

    Returns
    -------
    requests : ndarray of int
        ``round(price / M)``: extra requests one more charger serves.
    net : ndarray
        ``price - requests * M`` [hops and USD per charger].
    """
    price = np.asarray(price, dtype=float)
    requests = np.rint(price / big_m).astype(int)
    return requests, price - requests * big_m
