"""Best responses and the Gauss–Seidel / Jacobi iteration of the competing-operators slot.

Players
-------
- Operator ``k`` (an RSP): its lexicographic assignment (serve as many of
  its ride requests and of the charge requests as possible, then minimise
  ``sum (c_ij - y_ij) x_ij``), restricted to what the others leave: charge
  requests not served by another operator, and at most
  ``free_s - (EVs of the other operators sent to s)`` of its EVs sent to
  station ``s``. :func:`operator_best_response` solves it exactly with one
  :func:`scipy.optimize.linear_sum_assignment`: a station whose remaining
  capacity ``c_s`` is below the number ``n_s`` of its open charge requests
  that the operator can reach gets ``n_s - c_s`` *blocker* rows, which take
  a request of that station at a gain ``B`` larger than any assignment's
  total; the optimum then uses every blocker and leaves exactly ``c_s`` of
  the station's requests to the operator's EVs, the best ``c_s`` for its
  objective (the blockers choose jointly with the EVs). Stations with
  ``c_s = 0`` are simply closed. Without a restriction (``K = 1``,
  unlimited chargers) the call *is* the single-operator kernel's
  (:mod:`ridecharge.slot.instance`), so ties break identically.
- The EVs of operator ``k``: ``clip(w)`` (their response does not depend
  on anything else).
- The power utility (PUC): the canonical best response of SPEC over the
  pairs of all operators at a station together: ``k_s`` the assigned
  charge pairs of every operator at ``s``, ``rho*_s = clip(L_s, max(b_min,s,
  k_s l_min), min(b_max,s, k_s l_max))`` split equally.

Iteration
---------
Start ``y(0) = (clip(w) per operator, clip(0, l_min, l_max))`` and
``x(0)``: operators best-respond to ``y(0)`` one after the other in
``order`` (the first one sees free chargers only). A Gauss–Seidel sweep
updates the PUC (to ``x(k-1)``), then the operators in ``order``, each to
``y(k)`` and the others' latest assignments. Jacobi updates everyone from
``z(k-1)``; two operators may then grab the same request or the same free
charger: the sweep's point is infeasible, the run stops with status
``"conflict"`` and is never dispatched (:func:`ridecharge.compete.solve_compete_slot`
falls back). Stop, cycle and ``maxiter`` rules are those of
:func:`ridecharge.slot.solve_slot` (and :func:`gnep.solve`), so that with
``K = 1`` and unlimited chargers both return the same point, status and
number of sweeps (tested).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.optimize import linear_sum_assignment

from gnep.exceptions import InfeasibleError, InvalidInputError
from ridecharge.compete.instance import CompeteInstance
from ridecharge.incentives import puc_best_totals
from ridecharge.slot.instance import _MAX, _kernel

__all__ = [
    "COMPETE_METHODS",
    "combined_puc_response",
    "joint_violation",
    "operator_best_response",
    "operator_cost",
]

#: Valid ``method`` values of the iteration.
COMPETE_METHODS: tuple[str, ...] = ("gauss-seidel", "jacobi")


def _others_usage(
    inst: CompeteInstance, k: int, charge_evs: Sequence[np.ndarray | None]
) -> tuple[np.ndarray, np.ndarray]:
    """Charge requests taken by operators other than ``k`` and their EVs per station."""
    q, S = inst.n_charges, inst.n_stations
    taken = np.zeros(q, dtype=bool)
    for ell, ce in enumerate(charge_evs):
        if ell != k and ce is not None:
            taken |= ce >= 0
    used = np.bincount(inst.charge_station[taken], minlength=S)
    return taken, used


def _effective_matrix(
    inst: CompeteInstance, k: int, y_ride: np.ndarray | None, y_charge: np.ndarray | None
) -> np.ndarray:
    """``c - y - M`` on operator ``k``'s feasible pairs, 0 elsewhere (the kernel's matrix)."""
    op = inst.operators[k]
    p = op.n_rides
    matrix = inst.bases[k].copy()
    if y_ride is not None and p:
        matrix[:, :p] -= np.where(op.ride_feasible, y_ride, 0.0)
    if y_charge is not None and op.n_charges:
        matrix[:, p:] -= np.where(op.charge_feasible, y_charge, 0.0)
    return matrix


def operator_best_response(
    inst: CompeteInstance,
    k: int,
    y_ride: np.ndarray | None,
    y_charge: np.ndarray | None,
    charge_evs: Sequence[np.ndarray | None],
) -> np.ndarray:
    """Operator ``k``'s lexicographic assignment given the others' (exact, deterministic).

    Parameters
    ----------
    inst : CompeteInstance
    k : int
        The operator.
    y_ride : ndarray, shape (m_k, p_k), or None
        Its ride incentives [USD] (None: 0).
    y_charge : ndarray, shape (m_k, q), or None
        The charge incentives on its pairs [USD] (None: 0).
    charge_evs : sequence of (ndarray of int, shape (q,)) or None
        Every operator's charge assignment (EV per charge request, ``-1``
        unserved); entry ``k`` is ignored.

    Returns
    -------
    ndarray of int, shape (p_k + q,)
        EV of operator ``k`` per request ``[its rides | charges]``, ``-1``
        unserved; never a request another operator serves, never more
        than the remaining free chargers of a station.

    Raises
    ------
    InfeasibleError
        If the others already use more chargers than a station has (the
        operator's set is empty).
    """
    op = inst.operators[k]
    kernel = _kernel(op)
    m, p, q = op.n_evs, op.n_rides, op.n_charges
    taken, used = _others_usage(inst, k, charge_evs)
    cap = inst.free_chargers - used
    if (cap < 0).any():
        s = int(np.flatnonzero(cap < 0)[0])
        raise InfeasibleError(
            f"operator {inst.names[k]!r}: the other operators send {used[s]} EVs to station "
            f"{s}, which has {inst.free_chargers[s]:g} free chargers; no feasible assignment"
        )
    open_feasible = op.charge_feasible & ~taken[None, :]
    reachable = open_feasible.any(axis=0)
    n_open = np.bincount(inst.charge_station[reachable], minlength=inst.n_stations)
    short = cap < n_open
    if not taken.any() and not short.any() and inst.bases[k] is kernel.base:
        return kernel.assign(y_ride, y_charge)
    request_ev = np.full(p + q, -1, dtype=np.intp)
    feas = kernel.feasible.copy()
    feas[:, p:] &= ~taken[None, :]
    closed = np.flatnonzero(short & (cap == 0))
    if closed.size:
        feas[:, p:] &= ~np.isin(inst.charge_station, closed)[None, :]
    if not feas.any():
        return request_ev
    matrix = np.where(feas, _effective_matrix(inst, k, y_ride, y_charge), 0.0)
    partial = np.flatnonzero(short & (cap > 0))
    if partial.size:
        open_cols = reachable & feas[:, p:].any(axis=0)
        # B beats any assignment's total: |total| <= min(m, p + q) * max|entry|
        gain = 2.0 * (min(m, p + q) + 1) * (float(np.abs(matrix).max()) + 1.0)
        rows = []
        for st in partial:
            cols = np.flatnonzero(open_cols & (inst.charge_station == st))
            row = np.zeros(p + q)
            row[p + cols] = -gain
            rows.extend([row] * int(cols.size - cap[st]))
        matrix = np.vstack([matrix, np.array(rows)])
    r, c = linear_sum_assignment(matrix)
    real = r < m
    r, c = r[real], c[real]
    keep = feas[r, c]
    request_ev[c[keep]] = r[keep]
    return request_ev


def combined_puc_response(
    inst: CompeteInstance, charge_evs: Sequence[np.ndarray]
) -> list[np.ndarray]:
    """The PUC's canonical best response to all operators' charge assignments.

    Parameters
    ----------
    inst : CompeteInstance
    charge_evs : sequence of ndarray of int, shape (q,)
        Per operator, its EV per charge request (``-1`` unserved); a
        request is served by at most one operator.

    Returns
    -------
    list of ndarray, shape (m_k, q)
        Per operator, the charge incentives on its pairs [USD]:
        ``rho*_s / k_s`` on its assigned pairs, ``k_s`` the assigned pairs
        of *all* operators at ``s``; ``clip(0, l_min, l_max)`` elsewhere.

    Raises
    ------
    InfeasibleError
        If a station's bounds exclude every reachable total.
    """
    station = inst.charge_station
    served_any = np.zeros(inst.n_charges, dtype=bool)
    for ce in charge_evs:
        served_any |= ce >= 0
    counts = np.bincount(station[served_any], minlength=inst.n_stations)
    first = inst.operators[0]
    lo, hi = first.charge_bounds
    rho = puc_best_totals(counts, first.loss_target, first.rho_min, first.rho_max, lo, hi)
    out = []
    for op, ce in zip(inst.operators, charge_evs, strict=True):
        y = _kernel(op).rest_matrix.copy()
        served = np.flatnonzero(ce >= 0)
        st = station[served]
        y[ce[served], served] = rho[st] / counts[st]
        out.append(y)
    return out


def joint_violation(inst: CompeteInstance, charge_evs: Sequence[np.ndarray]) -> tuple[int, int]:
    """Violations of the shared constraint by integral charge assignments.

    Returns
    -------
    (int, int)
        Charge requests served by more than one operator, and the total
        excess of EVs sent over the free chargers, summed over stations.
    """
    served = np.zeros(inst.n_charges, dtype=int)
    for ce in charge_evs:
        served += ce >= 0
    double = int((served > 1).sum())
    per_station = np.bincount(inst.charge_station, weights=served, minlength=inst.n_stations)
    excess = np.maximum(per_station - inst.free_chargers, 0.0)
    return double, int(excess.sum())


def operator_cost(
    inst: CompeteInstance,
    k: int,
    request_ev: np.ndarray,
    y_ride: np.ndarray | None,
    y_charge: np.ndarray | None,
) -> float:
    """Operator ``k``'s cost ``sum (c_ij - y_ij - M) x_ij`` [hops and USD, with M per request].

    ``M`` is :attr:`CompeteInstance.big_m`: a served request lowers the cost by
    ``M`` minus its effective cost.
    """
    matrix = _effective_matrix(inst, k, y_ride, y_charge)
    served = np.flatnonzero(request_ev >= 0)
    return float(matrix[request_ev[served], served].sum())


@dataclass
class _Run:
    request_evs: list[np.ndarray]
    y_rides: list[np.ndarray]
    y_charges: list[np.ndarray]
    nit: int
    status: str
    cycle_length: int | None
    conflict: tuple[int, int] = (0, 0)


def _check_order(order: Sequence[int] | None, n: int) -> list[int]:
    if order is None:
        return list(range(n))
    out = [int(o) for o in order]
    if sorted(out) != list(range(n)):
        raise InvalidInputError(
            f"order: need a permutation of 0..{n - 1} (operator indices), got {list(order)!r}"
        )
    return out


def _iterate(
    inst: CompeteInstance,
    method: str,
    maxiter: int,
    tol: float,
    incentives: bool,
    order: Sequence[int] | None,
) -> _Run:
    K = inst.n_operators
    seq = _check_order(order, K)
    jacobi = method == "jacobi"
    if incentives:
        y_rides = [op.ride_best_incentive for op in inst.operators]
        y_charges = [_kernel(op).rest_matrix for op in inst.operators]
    else:
        y_rides = [np.zeros((op.n_evs, op.n_rides)) for op in inst.operators]
        y_charges = [np.zeros((op.n_evs, op.n_charges)) for op in inst.operators]
    p = [op.n_rides for op in inst.operators]
    xs: list[np.ndarray | None] = [None] * K

    def charges(x: Sequence[np.ndarray | None]) -> list[np.ndarray | None]:
        return [None if a is None else a[p[i]:] for i, a in enumerate(x)]

    for k in seq:
        xs[k] = operator_best_response(inst, k, y_rides[k], y_charges[k], charges(xs))
    x: list[np.ndarray] = [a for a in xs if a is not None]
    if not incentives:
        return _Run(x, y_rides, y_charges, 0, "converged", None)
    if not any(_kernel(op).has_charge_pairs for op in inst.operators):
        return _Run(x, y_rides, y_charges, 1, "converged", None)
    fcs = [None if _kernel(op).rest_is_zero else op.charge_feasible for op in inst.operators]

    def feasible_part(ys: Sequence[np.ndarray]) -> np.ndarray:
        return np.concatenate([
            (y if fc is None else y[fc]).ravel() for y, fc in zip(ys, fcs, strict=True)])

    def key(xx: Sequence[np.ndarray]) -> bytes:
        return b"|".join(a.tobytes() for a in xx)

    yc_old = feasible_part(y_charges)
    seen: dict[bytes, list[tuple[int, np.ndarray]]] = {key(x): [(0, yc_old)]}
    lo_c, hi_c = inst.charge_bounds
    puc_scale = max(hi_c - lo_c, max(float(_MAX(np.abs(y), None, initial=0.0))
                                     for y in y_charges))
    for it in range(1, maxiter + 1):
        new_y = combined_puc_response(inst, [a[p[i]:] for i, a in enumerate(x)])
        y_for_rsp = y_charges if jacobi else new_y
        new_x: list[np.ndarray | None] = [None] * K if jacobi else list(x)
        for k in seq:
            source = x if jacobi else new_x
            new_x[k] = operator_best_response(inst, k, y_rides[k], y_for_rsp[k],
                                              charges(source))
        nx: list[np.ndarray] = [a for a in new_x if a is not None]
        yc_new = feasible_part(new_y)
        puc_scale = max(puc_scale, max(float(_MAX(np.abs(y), None, initial=0.0))
                                       for y in new_y))
        threshold = tol * puc_scale
        same_x = all(bool((a == b).all()) for a, b in zip(nx, x, strict=True))
        step = float(_MAX(np.abs(yc_new - yc_old), None, initial=0.0))
        x, y_charges, yc_old = nx, new_y, yc_new
        if jacobi:
            conflict = joint_violation(inst, [a[p[i]:] for i, a in enumerate(x)])
            if conflict != (0, 0):
                return _Run(x, y_rides, y_charges, it, "conflict", None, conflict)
        if same_x and step <= threshold:
            return _Run(x, y_rides, y_charges, it, "converged", None)
        if same_x and not jacobi and it < maxiter:
            # sweep it + 1 is determined: y = PUC(x(it)) = y(it), and every operator's
            # response to y(it) and the others' x(it) is its x(it)
            return _Run(x, y_rides, y_charges, it + 1, "converged", None)
        earlier = seen.setdefault(key(x), [])
        for j, yc_j in reversed(earlier):
            if j < it - 1 and float(np.max(np.abs(yc_new - yc_j), initial=0.0)) <= threshold:
                return _Run(x, y_rides, y_charges, it, "cycle", it - j)
        earlier.append((it, yc_new))
    return _Run(x, y_rides, y_charges, maxiter, "maxiter", None)
