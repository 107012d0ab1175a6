"""The competing-operators slot as :mod:`gnep` objects: the full game and the operators' sub-game.

Stacked vector (feasible pairs only, row-major per operator, as
:func:`ridecharge.slot.slot_vector`)::

    z = [x^1 | ... | x^K | y_R^1 | ... | y_R^K | y_C^1 ... y_C^K]

``x^k = [x_R^k, x_C^k]`` is operator ``k``'s relaxed assignment, ``y_R^k``
its EVs' ride incentives, and the PUC owns all charge incentives ``y_C``
(every operator's feasible charge pairs, operator by operator). A player
without a variable is left out.

The shared coupling constraint ``X`` (over the operators' assignments)::

    sum_k sum_i x^k_ij <= 1                     every charge request j
    sum_k sum_{i, j at s} x^k_ij <= free_s      every station s with finite free_s

together with each operator's own rows (an EV at most once, a ride request
at most once, ``0 <= x <= 1``). Each operator's own set is the slice of
``X`` given the others (a parametric :class:`gnep.Polyhedron`: right-hand
sides ``1 - others`` and ``free_s - others``), as :class:`gnep.Game`
requires.

- :func:`compete_game`: every player (operators, EVs, PUC). The PUC's own
  constraint ``b_min,s <= rho_s = sum x y <= b_max,s`` is bilinear in
  ``(x, y)``: the full game's coupling is not jointly convex, so it has no
  ``shared_constraint`` and :func:`gnep.verify` reports the variational
  question as "not applicable" (its reason says why).
- :func:`operators_game`: the operators alone with the incentives fixed.
  Each cost is linear, ``X`` is a polyhedron: ``X`` is the game's
  ``shared_constraint`` and the variational equilibrium is one joint LP
  (:func:`ridecharge.compete.variational_point`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING, Any

import numpy as np
import scipy.sparse as sp

from gnep.exceptions import InvalidInputError
from ridecharge.assignment import assignment_matrix
from ridecharge.compete.algorithm import operator_best_response
from ridecharge.compete.instance import CompeteInstance
from ridecharge.incentives import ev_best_response
from ridecharge.slot.adapter import puc_player

if TYPE_CHECKING:
    import gnep

__all__ = ["compete_game", "compete_unstack", "compete_vector", "operators_game"]


@dataclass(frozen=True, eq=False)
class _OperatorPairs:
    evs: np.ndarray  # EV (row) of each feasible pair, rides then charges
    requests: np.ndarray  # column 0..p_k+q-1 of each pair
    n_rides: int  # number of feasible ride pairs (the first ones)
    p: int  # ride requests of the operator

    @property
    def size(self) -> int:
        return int(self.evs.size)

    @cached_property
    def charge_col(self) -> np.ndarray:
        """Charge request 0..q-1 of each charge pair."""
        return self.requests[self.n_rides:] - self.p


class _Layout:
    """Index bookkeeping of the stacked vector (see the module docstring)."""

    def __init__(self, inst: CompeteInstance) -> None:
        self.inst = inst
        self.pairs: list[_OperatorPairs] = []
        for op in inst.operators:
            rr, rj = op.ride_pairs
            cr, cj = op.charge_pairs
            self.pairs.append(_OperatorPairs(
                np.concatenate([rr, cr]).astype(np.intp),
                np.concatenate([rj, cj + op.n_rides]).astype(np.intp), rr.size, op.n_rides))
        start = 0
        self.x: list[slice] = []
        for pr in self.pairs:
            self.x.append(slice(start, start + pr.size))
            start += pr.size
        self.n_x = start
        self.yr: list[slice] = []
        for pr in self.pairs:
            self.yr.append(slice(start, start + pr.n_rides))
            start += pr.n_rides
        self.yc_start = start
        self.yc: list[slice] = []
        for pr in self.pairs:
            n_c = pr.size - pr.n_rides
            self.yc.append(slice(start, start + n_c))
            start += n_c
        self.n = start
        q, S = inst.n_charges, inst.n_stations
        station = inst.charge_station
        # x^k -> charge-request column sums (q x n_k) and station sums (S x n_k)
        self.col_sum: list[sp.csr_array] = []
        self.station_sum: list[sp.csr_array] = []
        for pr in self.pairs:
            idx = np.arange(pr.n_rides, pr.size)
            cols = pr.charge_col
            self.col_sum.append(sp.csr_array(
                (np.ones(idx.size), (cols, idx)), shape=(q, pr.size)))
            self.station_sum.append(sp.csr_array(
                (np.ones(idx.size), (station[cols], idx)), shape=(S, pr.size)))
        self.finite_stations = np.flatnonzero(np.isfinite(inst.free_chargers))

    def own_rows(self, k: int) -> sp.csr_array:
        """Operator ``k``'s rows: EVs, then requests (rides and charges), used ones only."""
        pr = self.pairs[k]
        op = self.inst.operators[k]
        n = pr.size
        ones = np.ones(n)
        a = sp.vstack([
            sp.csr_array((ones, (pr.evs, np.arange(n))), shape=(op.n_evs, n)),
            sp.csr_array((ones[: pr.n_rides], (pr.requests[: pr.n_rides],
                                               np.arange(pr.n_rides))), shape=(op.n_rides, n)),
        ]).tocsr()
        used = np.flatnonzero(np.diff(a.indptr) > 0)
        return a[used]

    def used_charge_rows(self, k: int) -> np.ndarray:
        """Charge requests with a feasible pair of operator ``k``."""
        return np.unique(self.pairs[k].charge_col)

    def used_station_rows(self, k: int) -> np.ndarray:
        """Finite-capacity stations with a feasible pair of operator ``k``."""
        st = np.unique(self.inst.charge_station[self.pairs[k].charge_col])
        return np.intersect1d(st, self.finite_stations)


def compete_vector(
    inst: CompeteInstance,
    request_evs: Sequence[np.ndarray],
    y_rides: Sequence[np.ndarray],
    y_charges: Sequence[np.ndarray],
) -> np.ndarray:
    """Stack an integral point into :func:`compete_game`'s vector.

    Parameters
    ----------
    inst : CompeteInstance
    request_evs : sequence of ndarray of int, shape (p_k + q,)
        Per operator, EV per request ``[rides | charges]`` (``-1`` unserved).
    y_rides, y_charges : sequences of ndarray, shapes (m_k, p_k) and (m_k, q)
        Per operator, ride and charge incentives [USD].

    Returns
    -------
    ndarray, shape (n,)

    Raises
    ------
    InvalidInputError
        If an assignment uses an infeasible pair.
    """
    lay = _Layout(inst)
    z = np.zeros(lay.n)
    for k, (op, pr) in enumerate(zip(inst.operators, lay.pairs, strict=True)):
        x = assignment_matrix(np.asarray(request_evs[k]), op.n_evs)
        if (x[~op.feasible] != 0).any():
            raise InvalidInputError(
                f"request_evs[{k}]: assigns an infeasible pair; use -1 (unserved)")
        z[lay.x[k]] = x[pr.evs, pr.requests]
        z[lay.yr[k]] = np.asarray(y_rides[k], dtype=float)[pr.evs[: pr.n_rides],
                                                           pr.requests[: pr.n_rides]]
        z[lay.yc[k]] = np.asarray(y_charges[k], dtype=float)[pr.evs[pr.n_rides:],
                                                             pr.charge_col]
    return z


def compete_unstack(
    inst: CompeteInstance, z: np.ndarray
) -> tuple[list[np.ndarray], list[np.ndarray], list[np.ndarray]]:
    """Inverse of :func:`compete_vector` (any ``z``, fractional allowed).

    Returns
    -------
    xs : list of ndarray, shape (m_k, p_k + q)
        Assignments (0 off the feasible pairs).
    y_rides : list of ndarray, shape (m_k, p_k)
        ``clip(w)`` off the feasible pairs [USD].
    y_charges : list of ndarray, shape (m_k, q)
        ``clip(0, l_min, l_max)`` off the feasible pairs [USD].
    """
    lay = _Layout(inst)
    z = np.asarray(z, dtype=float)
    xs, yrs, ycs = [], [], []
    for k, (op, pr) in enumerate(zip(inst.operators, lay.pairs, strict=True)):
        x = np.zeros((op.n_evs, op.n_rides + op.n_charges))
        x[pr.evs, pr.requests] = z[lay.x[k]]
        yr = op.ride_best_incentive.copy()
        yr[pr.evs[: pr.n_rides], pr.requests[: pr.n_rides]] = z[lay.yr[k]]
        yc = np.full((op.n_evs, op.n_charges), op.charge_rest)
        yc[pr.evs[pr.n_rides:], pr.charge_col] = z[lay.yc[k]]
        xs.append(x)
        yrs.append(yr)
        ycs.append(yc)
    return xs, yrs, ycs


def _integral_charge_evs(lay: _Layout, z: np.ndarray) -> list[np.ndarray] | None:
    """Each operator's EV per charge request if every ``x^k`` in ``z`` is 0/1, else None."""
    out = []
    for k, pr in enumerate(lay.pairs):
        xk = z[lay.x[k]]
        if not np.all((xk == 0.0) | (xk == 1.0)):
            return None
        ce = np.full(lay.inst.n_charges, -1, dtype=np.intp)
        sel = np.flatnonzero(xk[pr.n_rides:] == 1.0)
        ce[pr.charge_col[sel]] = pr.evs[pr.n_rides:][sel]
        out.append(ce)
    return out


def _operator_players(lay: _Layout, incentive_of: Any) -> list[gnep.Player]:
    """One ``rsp:<name>`` player per operator with a feasible pair."""
    import gnep
    from ridecharge.compete.prices import _own_lp

    inst = lay.inst
    big_m = inst.big_m
    players = []
    for k, (op, pr) in enumerate(zip(inst.operators, lay.pairs, strict=True)):
        if pr.size == 0:
            continue
        base = np.concatenate([
            op.ride_cost[pr.evs[: pr.n_rides], pr.requests[: pr.n_rides]],
            op.charge_cost[pr.evs[pr.n_rides:], pr.charge_col]]) - big_m
        rows = lay.own_rows(k)
        charge_rows = lay.used_charge_rows(k)
        station_rows = lay.used_station_rows(k)
        cols = lay.col_sum[k][charge_rows]
        stations = lay.station_sum[k][station_rows]
        A = sp.vstack([rows, cols, stations]).tocsr().toarray()
        n_own = rows.shape[0]
        others = [ell for ell in range(inst.n_operators) if ell != k]
        free = inst.free_chargers[station_rows]

        def rhs(z: np.ndarray, k: int = k, n_own: int = n_own, charge_rows: np.ndarray =
                charge_rows, station_rows: np.ndarray = station_rows, free: np.ndarray = free,
                others: list[int] = others) -> np.ndarray:
            col_use = np.zeros(inst.n_charges)
            st_use = np.zeros(inst.n_stations)
            for ell in others:
                xl = z[lay.x[ell]]
                col_use += lay.col_sum[ell] @ xl
                st_use += lay.station_sum[ell] @ xl
            return np.concatenate([np.ones(n_own), 1.0 - col_use[charge_rows],
                                   free - st_use[station_rows]])

        def grad(z: np.ndarray, k: int = k, base: np.ndarray = base) -> np.ndarray:
            return base - incentive_of(z, k)

        def cost(z: np.ndarray, k: int = k, base: np.ndarray = base) -> float:
            return float((base - incentive_of(z, k)) @ z[lay.x[k]])

        def response(z: np.ndarray, k: int = k, base: np.ndarray = base) -> np.ndarray:
            charge_evs = _integral_charge_evs(lay, z)
            y = incentive_of(z, k)
            if charge_evs is None:
                # the others' assignment is fractional: the exact LP (HiGHS simplex)
                return _own_lp(lay, k, base - y, z).x
            pr_k = lay.pairs[k]
            op_k = inst.operators[k]
            y_dense = np.zeros((op_k.n_evs, op_k.n_rides + op_k.n_charges))
            y_dense[pr_k.evs, pr_k.requests] = y
            request_ev = operator_best_response(
                inst, k, y_dense[:, : op_k.n_rides], y_dense[:, op_k.n_rides:], charge_evs)
            return assignment_matrix(request_ev, op_k.n_evs)[pr_k.evs, pr_k.requests]

        def cvx(var: Any, z: np.ndarray, k: int = k, base: np.ndarray = base) -> Any:
            return (base - incentive_of(z, k)) @ var

        players.append(gnep.Player(
            f"rsp:{inst.names[k]}", pr.size, cost,
            gnep.Polyhedron(A, rhs, lower=0.0, upper=1.0),
            grad=grad, best_response=response, cvxpy_cost=cvx,
            # linear in the operator's x over a polyhedron (its LP relaxation is exact:
            # the rows are a bipartite matching plus capacities on groups of columns)
            convex=True,
        ))
    return players


def compete_game(inst: CompeteInstance) -> gnep.Game:
    """The full slot game: operators ``rsp:<name>``, their EVs ``evs:<name>`` and ``puc``.

    - ``rsp:<name>``: cost ``sum (c_ij - y_ij - M) x_ij`` (``M`` =
      :attr:`CompeteInstance.big_m`) over its feasible pairs; set the slice
      of ``X`` (module docstring), a parametric :class:`gnep.Polyhedron`;
      closed-form best response :func:`operator_best_response`.
    - ``evs:<name>``: cost ``sum (y_ij - w_ij)^2`` over the box
      ``[r_min, r_max]``; best response ``clip(w)``.
    - ``puc``: cost ``sum_s (L_s - rho_s)^2``, ``rho_s`` over every
      operator's pairs at ``s``; set ``{l_min <= y <= l_max, b_min,s <=
      rho_s <= b_max,s}`` (parametric in ``x``); canonical best response.

    Every player is convex in its own block (``convex=True``). The game has
    no ``shared_constraint``: the PUC's bilinear rows are part of the
    coupling and are not jointly convex (module docstring); the operators'
    ``X`` is the shared constraint of :func:`operators_game`.

    Parameters
    ----------
    inst : CompeteInstance

    Returns
    -------
    gnep.Game

    Raises
    ------
    InvalidInputError
        If no operator has a feasible pair (nothing to play).
    """
    import cvxpy as cp

    import gnep

    lay = _Layout(inst)
    if lay.n_x == 0:
        raise InvalidInputError(
            "inst: no operator has a feasible pair, so no player has a variable")

    def incentive_of(z: np.ndarray, k: int) -> np.ndarray:
        return np.concatenate([z[lay.yr[k]], z[lay.yc[k]]])

    players = _operator_players(lay, incentive_of)
    for k, (op, pr) in enumerate(zip(inst.operators, lay.pairs, strict=True)):
        if pr.n_rides == 0:
            continue
        sl = lay.yr[k]
        w = op.ride_fixed_incentive[pr.evs[: pr.n_rides], pr.requests[: pr.n_rides]]
        r_lo, r_hi = op.ride_bounds
        target = ev_best_response(w, r_lo, r_hi)

        def ev_cost(z: np.ndarray, sl: slice = sl, w: np.ndarray = w) -> float:
            d = z[sl] - w
            return float(d @ d)

        def ev_grad(z: np.ndarray, sl: slice = sl, w: np.ndarray = w) -> np.ndarray:
            return 2.0 * (z[sl] - w)

        def ev_response(z: np.ndarray, t: np.ndarray = target) -> np.ndarray:
            return t.copy()

        def ev_cvxpy(var: Any, z: np.ndarray, w: np.ndarray = w) -> Any:
            return cp.sum_squares(var - w)

        players.append(gnep.Player(
            f"evs:{inst.names[k]}", pr.n_rides, ev_cost,
            gnep.Box(np.full(pr.n_rides, r_lo), np.full(pr.n_rides, r_hi)),
            grad=ev_grad, best_response=ev_response, cvxpy_cost=ev_cvxpy,
            convex=True,  # a sum of squares over a box
        ))
    n_c = lay.n - lay.yc_start
    if n_c:
        first = inst.operators[0]
        L, bmin, bmax = first.loss_target, first.rho_min, first.rho_max
        charge_x = np.concatenate([np.arange(lay.x[k].start + pr.n_rides, lay.x[k].stop)
                                   for k, pr in enumerate(lay.pairs)]).astype(np.intp)
        charge_col = np.concatenate([pr.charge_col for pr in lay.pairs]).astype(np.intp)
        charge_row = np.concatenate([pr.evs[pr.n_rides:] for pr in lay.pairs]).astype(np.intp)
        offsets = np.cumsum([0] + [op.n_evs for op in inst.operators])
        op_of = np.concatenate([np.full(pr.size - pr.n_rides, k)
                                for k, pr in enumerate(lay.pairs)]).astype(np.intp)
        players.append(puc_player(
            charge_x, slice(lay.yc_start, lay.n), inst.charge_station[charge_col], L, bmin,
            bmax, first.charge_bounds, (int(offsets[-1]), inst.n_charges),
            offsets[op_of] + charge_row, charge_col, inst.charge_station))
    sizes = [op.n_evs for op in inst.operators]
    return gnep.Game(players, name=f"compete(K={inst.n_operators}, m={sizes}, "
                                   f"q={inst.n_charges})")


def shared_polyhedron(lay: _Layout) -> tuple[sp.csr_array, np.ndarray, int, int]:
    """``X`` as ``A x <= b`` over the stacked ``x`` (own rows, charge rows, station rows).

    Returns ``(A, b, n_charge_rows, n_station_rows)``; the last rows are
    the charge-request rows, then the finite stations' rows.
    """
    inst = lay.inst
    blocks = []
    for k in range(inst.n_operators):
        rows = lay.own_rows(k)
        left = sp.csr_array((rows.shape[0], lay.x[k].start))
        right = sp.csr_array((rows.shape[0], lay.n_x - lay.x[k].stop))
        blocks.append(sp.hstack([left, rows, right]))
    cols = sp.hstack(lay.col_sum)
    stations = sp.hstack(lay.station_sum)[lay.finite_stations]
    own = sp.vstack(blocks) if blocks else sp.csr_array((0, lay.n_x))
    A = sp.vstack([own, cols, stations]).tocsr()
    b = np.concatenate([np.ones(own.shape[0] + cols.shape[0]),
                        inst.free_chargers[lay.finite_stations]])
    return A, b, int(cols.shape[0]), int(lay.finite_stations.size)


def operators_game(
    inst: CompeteInstance, y_rides: Sequence[np.ndarray], y_charges: Sequence[np.ndarray]
) -> gnep.Game:
    """The operators' sub-game with every incentive fixed, ``X`` as its shared constraint.

    Players ``rsp:<name>`` as in :func:`compete_game`, over the stacked
    ``[x^1 | ... | x^K]`` only, with the incentives ``y`` given. The costs
    are linear and ``X`` (module docstring) is a polyhedron, so the game
    is a potential game with a jointly convex shared constraint: its
    variational equilibria are the solutions of the joint LP
    ``min sum_k (c^k - y^k - M) x^k`` over ``X``
    (:func:`ridecharge.compete.variational_point`).

    Parameters
    ----------
    inst : CompeteInstance
    y_rides, y_charges : sequences of ndarray, shapes (m_k, p_k) and (m_k, q)
        Per operator, the fixed incentives [USD].

    Returns
    -------
    gnep.Game
        With ``shared_constraint`` the :class:`gnep.Polyhedron` ``X``.

    Raises
    ------
    InvalidInputError
        If no operator has a feasible pair.
    """
    import gnep

    lay = _Layout(inst)
    if lay.n_x == 0:
        raise InvalidInputError(
            "inst: no operator has a feasible pair, so no player has a variable")
    fixed = []
    for k, pr in enumerate(lay.pairs):
        y = np.concatenate([
            np.asarray(y_rides[k], dtype=float)[pr.evs[: pr.n_rides], pr.requests[: pr.n_rides]],
            np.asarray(y_charges[k], dtype=float)[pr.evs[pr.n_rides:], pr.charge_col]])
        fixed.append(y)

    def incentive_of(z: np.ndarray, k: int) -> np.ndarray:
        return fixed[k]

    players = _operator_players(lay, incentive_of)
    A, b, _, _ = shared_polyhedron(lay)
    keep = [k for k, pr in enumerate(lay.pairs) if pr.size]
    # players without variables are absent: their (empty) columns are absent too
    return gnep.Game(
        players,
        shared_constraint=gnep.Polyhedron(A.toarray(), b, lower=0.0, upper=1.0),
        name=f"operators(K={len(keep)}, q={inst.n_charges})",
    )
