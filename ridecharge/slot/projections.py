"""The merit's projection QPs, block by block (used by :func:`ridecharge.slot.slot_merit`).

Split out of :mod:`ridecharge.slot.certificates`: the projection onto the
assignment polytope (EV classes and a working set of pairs, Clarabel), the
PUC's set (closed form per station, Clarabel as the fallback), and the
cached cvxpy variant used for cross-checks. The merit's RSP block is first
bounded by assignment duals (:mod:`ridecharge.slot.dual`); these exact
projections run when that bound does not prove the block.
"""

from __future__ import annotations

import hashlib
from collections import OrderedDict
from typing import Any

import numpy as np

from gnep.exceptions import SolverError
from ridecharge.slot.instance import SlotInstance
from ridecharge.slot.vector import _pair_incidence

__all__: list[str] = []

#: Clarabel tolerances of the merit's projection QP.
_TIGHT: dict[str, float] = {
    "tol_gap_abs": 1e-11,
    "tol_gap_rel": 1e-11,
    "tol_feas": 1e-11,
    "tol_ktratio": 1e-9,
}


_MERIT_CACHE: OrderedDict[bytes, _MeritProblem] = OrderedDict()
_MERIT_CACHE_SIZE = 16


class _MeritProblem:
    """Projections onto ``X`` and ``Y_C(x)`` as parametrized cvxpy problems.

    One problem per block (the set ``S(z)`` is a product of the players'
    sets, so the projection separates, and each block is solved to its own
    accuracy rather than to that of the big-M-sized assignment target).
    Built once per slot structure (sizes, feasibility masks, stations,
    incentive bounds); later calls only update the Parameters (target
    point, the charge assignment in the coupling constraint, station
    bounds) and re-solve with Clarabel. The ride-incentive box is projected
    in closed form.
    """

    def __init__(self, instance: SlotInstance, with_charge: bool) -> None:
        import cvxpy as cp
        import scipy.sparse as sp

        m, p, q = instance.n_evs, instance.n_rides, instance.n_charges
        r_ev, r_req = instance.ride_pairs
        c_ev, c_req = instance.charge_pairs
        evs = np.concatenate([r_ev, c_ev])
        requests = np.concatenate([r_req, c_req + p])
        n_x, n_c = evs.size, c_ev.size
        self.n_x, self.n_c = n_x, n_c
        self.hx = cp.Variable(n_x)
        self.vx = cp.Parameter(n_x)
        constraints = []
        if n_x:
            constraints += [self.hx >= 0, _pair_incidence(m, p + q, evs, requests) @ self.hx <= 1.0]
        self.x_problem = cp.Problem(cp.Minimize(cp.sum_squares(self.hx - self.vx)), constraints)
        self.with_charge = with_charge and n_c > 0
        if self.with_charge:
            S = instance.n_stations
            lo, hi = instance.charge_bounds
            station = instance.charge_station[c_req]
            G = sp.csr_array((np.ones(n_c), (station, np.arange(n_c))), shape=(S, n_c))
            self.hc = cp.Variable(n_c)
            self.vc = cp.Parameter(n_c)
            self.px = cp.Parameter(n_c, nonneg=True)
            self.bmin = cp.Parameter(S)
            self.bmax = cp.Parameter(S)
            rho = G @ cp.multiply(self.px, self.hc)
            self.c_problem = cp.Problem(
                cp.Minimize(cp.sum_squares(self.hc - self.vc)),
                [self.hc >= lo, self.hc <= hi, rho >= self.bmin, rho <= self.bmax],
            )

    @staticmethod
    def _solve(problem: Any, variable: Any) -> np.ndarray:
        import cvxpy as cp

        status = "not solved"
        # tight tolerances first (merit values near 0 need them); Clarabel's defaults
        # as the fallback, where an "inaccurate" optimum is accepted
        for options, accepted in (
            (_TIGHT, (cp.OPTIMAL,)),
            ({}, (cp.OPTIMAL, cp.OPTIMAL_INACCURATE)),
        ):
            try:
                problem.solve(solver=cp.CLARABEL, **options)
            except cp.error.SolverError as exc:
                status = f"solver error: {exc}"
                continue
            status = str(problem.status)
            if problem.status in accepted and variable.value is not None:
                return np.asarray(variable.value, dtype=float)
        raise SolverError(
            f"slot_merit: projection QP returned status {status!r} with Clarabel; "
            "the point may be far outside the feasible set"
        )

    def project(
        self,
        vx: np.ndarray,
        vc: np.ndarray,
        xc: np.ndarray,
        bmin: np.ndarray,
        bmax: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray]:
        hx = np.zeros(0)
        if self.n_x:
            self.vx.value = vx
            hx = self._solve(self.x_problem, self.hx)
        if not self.with_charge:
            return hx, vc.copy()
        self.vc.value = vc
        self.px.value = np.maximum(xc, 0.0)
        self.bmin.value = bmin
        self.bmax.value = bmax
        return hx, self._solve(self.c_problem, self.hc)


def _direct_projection(instance: SlotInstance, with_charge: bool) -> _DirectProjection:
    key = "_direct_projection" if with_charge else "_direct_projection_x"
    problem = instance.__dict__.get(key)
    if problem is None:
        problem = _DirectProjection(instance, with_charge)
        instance.__dict__[key] = problem
    return problem


def _merit_problem(instance: SlotInstance, with_charge: bool) -> _MeritProblem:
    digest = hashlib.sha1(usedforsecurity=False)
    for part in (
        np.array(
            [
                instance.n_evs,
                instance.n_rides,
                instance.n_charges,
                instance.n_stations,
                int(with_charge),
            ]
        ),
        np.packbits(instance.feasible),
        instance.charge_station,
        np.array(instance.charge_bounds),
    ):
        digest.update(np.ascontiguousarray(part).tobytes())
    key = digest.digest()
    problem = _MERIT_CACHE.get(key)
    if problem is None:
        problem = _MeritProblem(instance, with_charge)
        _MERIT_CACHE[key] = problem
        if len(_MERIT_CACHE) > _MERIT_CACHE_SIZE:
            _MERIT_CACHE.popitem(last=False)
    else:
        _MERIT_CACHE.move_to_end(key)
    return problem


def _clarabel_projection(
    target: np.ndarray, A: Any, b: np.ndarray, weight: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """``argmin sum w (h - target)^2`` s.t. ``A h <= b`` with Clarabel, status checked.

    ``weight`` ``w`` defaults to ones. Returns the minimizer and the
    multipliers ``z >= 0`` of the rows of ``A`` (Clarabel's form:
    ``2 w (h - target) + A' z = 0`` at the optimum).
    """
    import clarabel
    import scipy.sparse as sp

    w = np.ones(target.size) if weight is None else weight
    P = sp.diags_array(2.0 * w, format="csc")
    status = "not solved"
    for options, accepted in ((_TIGHT, ("Solved",)), ({}, ("Solved", "AlmostSolved"))):
        settings = clarabel.DefaultSettings()
        settings.verbose = False
        for key, value in options.items():
            setattr(settings, key, value)
        solver = clarabel.DefaultSolver(
            P, -2.0 * w * target, A, b, [clarabel.NonnegativeConeT(b.size)], settings
        )
        solution = solver.solve()
        status = str(solution.status)
        if status in accepted:
            return np.asarray(solution.x, dtype=float), np.asarray(solution.z, dtype=float)
    raise SolverError(
        f"slot_merit: projection QP returned status {status!r} with Clarabel; "
        "the point may be far outside the feasible set"
    )


#: Pairs per request that start the working set of the assignment projection.
_WORKING_TOP = 3


def _top_per_group(values: np.ndarray, group: np.ndarray, top: int) -> np.ndarray:
    """Mask of the ``top`` largest ``values`` within each ``group`` (ties: lower index)."""
    order = np.lexsort((-values, group))
    sorted_group = group[order]
    starts = np.flatnonzero(np.r_[True, sorted_group[1:] != sorted_group[:-1]])
    rank = np.arange(order.size) - np.repeat(starts, np.diff(np.r_[starts, order.size]))
    mask = np.zeros(values.size, dtype=bool)
    mask[order[rank < top]] = True
    return mask


def _ev_classes(
    target: np.ndarray, evs: np.ndarray, requests: np.ndarray
) -> tuple[np.ndarray, np.ndarray] | None:
    """Group EVs with identical pairs (same requests, same targets).

    Returns ``(rep_pair, count)``: for each pair, the index of the pair of its
    class representative with the same request, and for each pair the number
    of EVs in its class; ``None`` if no two EVs share a class. Classes are
    found by hashing each EV's row and then verified pair by pair, so a hash
    collision can only lose a grouping, never merge different EVs.
    """
    m, n_req = int(evs.max()) + 1, int(requests.max()) + 1
    # fixed draws: only a hash; identical rows sum bit for bit (pairs are in request order)
    gen = np.random.default_rng(0x5EED)
    r1, r2 = gen.random(n_req), gen.random(n_req)
    key = np.stack(
        [
            np.bincount(evs, weights=(target + 1.0) * r1[requests], minlength=m),
            np.bincount(evs, weights=(target * r2[requests] + r1[requests]), minlength=m),
            np.bincount(evs, minlength=m).astype(float),
        ],
        axis=1,
    )
    present = np.unique(evs)
    _, first, cls = np.unique(key[present], axis=0, return_index=True, return_inverse=True)
    if first.size == present.size:
        return None
    rep_of = np.full(m, -1)
    rep_of[present] = present[first][cls.ravel()]
    code = evs.astype(np.int64) * n_req + requests
    order = np.argsort(code, kind="stable")
    wanted = rep_of[evs].astype(np.int64) * n_req + requests
    pos = np.minimum(np.searchsorted(code[order], wanted), code.size - 1)
    rep_pair = order[pos]
    if not (np.array_equal(code[rep_pair], wanted) and np.array_equal(target[rep_pair], target)):
        return None  # a hash collision: group nothing rather than merge different rows
    size = np.bincount(rep_of[present], minlength=m)
    return rep_pair, size[rep_of[evs]]


def _assignment_projection(
    target: np.ndarray, evs: np.ndarray, requests: np.ndarray, x: np.ndarray
) -> np.ndarray:
    """Projection onto ``X = {h >= 0, row and column sums <= 1}`` by classes and a working set.

    The exact QP over all pairs costs seconds at city scale (10^5 pairs).
    Two exact reductions make it cheap:

    - **EVs with identical pairs** (same requests, same targets; at scale
      most idle EVs of an area) get identical rows in the projection (it is
      unique and the problem is symmetric in them), so a class of ``k`` EVs
      is one row with weight ``k``: ``min sum_c k_c ||h_c - v_c||^2`` with
      request sums ``sum_c k_c h_cj <= 1`` (:func:`_ev_classes`).
    - **A working set of pairs**: the QP is solved over each request's
      ``_WORKING_TOP`` largest targets, each row's largest and the pairs of
      the point ``x``; a pair left out is at its optimal value 0 exactly when
      its reduced cost ``lambda_c + k_c mu_j - 2 k_c v_cj`` (multipliers of
      its row and its request) is ``>= 0``. The most violating pairs join
      and the QP is solved again, until none violates: the result satisfies
      the KKT conditions of the full QP (to Clarabel's accuracy). The set
      only grows, so the loop ends (at worst with every pair).
    """
    import scipy.sparse as sp

    k = target.size
    classes = _ev_classes(target, evs, requests)
    if classes is None:
        keep, weight = np.arange(k), np.ones(k)
    else:
        rep_pair, size = classes
        keep = np.flatnonzero(rep_pair == np.arange(k))
        weight = size[keep].astype(float)
    v, e, r = target[keep], evs[keep], requests[keep]
    active = _top_per_group(v, e, 1) | _top_per_group(v, r, _WORKING_TOP) | (x[keep] > 0)
    slack = 1e-10 * max(1.0, float(np.abs(target).max()))
    lam = np.zeros(int(evs.max()) + 1)
    mu = np.zeros(int(requests.max()) + 1)
    while True:
        sub = np.flatnonzero(active)
        ev_ids, ev_row = np.unique(e[sub], return_inverse=True)
        rq_ids, rq_row = np.unique(r[sub], return_inverse=True)
        n = sub.size
        A = sp.vstack(
            [
                -sp.eye_array(n, format="csr"),
                sp.csr_array((np.ones(n), (ev_row, np.arange(n))), shape=(ev_ids.size, n)),
                sp.csr_array((weight[sub], (rq_row, np.arange(n))), shape=(rq_ids.size, n)),
            ]
        ).tocsc()
        b = np.concatenate([np.zeros(n), np.ones(ev_ids.size + rq_ids.size)])
        h_sub, z = _clarabel_projection(v[sub], A, b, weight[sub])
        lam[:] = 0.0
        mu[:] = 0.0
        lam[ev_ids] = z[n : n + ev_ids.size]
        mu[rq_ids] = z[n + ev_ids.size :]
        reduced = lam[e] + weight * (mu[r] - 2.0 * v)
        violated = ~active & (reduced < -slack * weight)
        if not violated.any():
            h_keep = np.zeros(keep.size)
            h_keep[sub] = h_sub
            if classes is None:
                return h_keep
            h = np.zeros(k)
            h[keep] = h_keep
            return h[classes[0]]
        # the most violating pairs of each request join; the rest wait for the next round
        worst = np.flatnonzero(violated)
        chosen = _top_per_group(-reduced[worst] / weight[worst], r[worst], _WORKING_TOP)
        active[worst[chosen]] = True


def _station_projection(
    target: np.ndarray,
    x: np.ndarray,
    station: np.ndarray,
    box: tuple[float, float],
    bmin: np.ndarray,
    bmax: np.ndarray,
) -> np.ndarray | None:
    """Projection onto the PUC's set in closed form, station by station; ``None`` if empty.

    The set is a product over stations of ``{l_min <= h_j <= l_max,
    b_min,s <= sum_{j in C_s} x_j h_j <= b_max,s}``. A pair with ``x_j = 0``
    is only clipped to the box. For a station, the projection is
    ``h_j(tau) = clip(v_j - tau x_j)`` with the multiplier ``tau`` of the
    violated bound (0 if none is); ``g(tau) = sum x_j h_j(tau)`` is
    nonincreasing and linear between the breakpoints ``(v_j - l)/x_j``, so
    evaluating ``g`` there and interpolating gives ``tau`` exactly. Returns
    ``None`` when a station's bounds cannot be met (the caller then lets
    Clarabel report the infeasible QP).
    """
    lo, hi = box
    h = np.clip(target, lo, hi)
    weight = np.maximum(x, 0.0)
    order = np.flatnonzero(weight > 0)
    used = np.zeros(bmin.size, dtype=bool)
    used[station[order]] = True
    if np.any(~used & ((bmin > 0) | (bmax < 0))):
        return None
    for s in np.unique(station[order]):
        idx = order[station[order] == s]
        a, v = weight[idx], target[idx]
        total = float(a @ h[idx])
        if bmin[s] <= total <= bmax[s]:
            continue
        bound = bmax[s] if total > bmax[s] else bmin[s]
        taus = np.unique(np.concatenate([(v - hi) / a, (v - lo) / a]))
        values = np.clip(v[None, :] - taus[:, None] * a[None, :], lo, hi) @ a
        if not values[-1] <= bound <= values[0]:
            return None
        # values is nonincreasing in tau: the first breakpoint at or below the bound
        k = int(np.argmax(values <= bound))
        if k == 0 or values[k] == bound:
            tau = taus[k]
        else:
            share = (values[k - 1] - bound) / (values[k - 1] - values[k])
            tau = taus[k - 1] + share * (taus[k] - taus[k - 1])
        h[idx] = np.clip(v - tau * a, lo, hi)
    return h


class _DirectProjection:
    """The same projections as :class:`_MeritProblem`, built for Clarabel directly.

    Two QPs, one per block: ``min ||h_x - v_x||^2`` over ``h_x >= 0`` with
    row and column sums at most 1 (solved over a working set of pairs,
    :func:`_assignment_projection`), and ``min ||h_C - v_C||^2`` over
    ``l_min <= h_C <= l_max`` and ``b_min,s <= sum_{j in C_s} x_j h_j <=
    b_max,s`` (in closed form per station, :func:`_station_projection`;
    Clarabel, finite bounds only, when that finds the set empty), each as ``1/2 h' (2 I) h - 2 v' h``
    with linear inequalities in Clarabel's standard form. Solving the
    blocks apart is exact (``S(z)`` is a product set) and keeps the PUC's
    small target from being solved to the accuracy of the assignment's
    ``M``-sized one. The sparse data are assembled per call (no modelling
    layer to compile), so a new slot structure costs no more than a known
    one.
    """

    def __init__(self, instance: SlotInstance, with_charge: bool) -> None:
        import scipy.sparse as sp

        p = instance.n_rides
        r_ev, r_req = instance.ride_pairs
        c_ev, c_req = instance.charge_pairs
        self.evs = np.concatenate([r_ev, c_ev])
        self.requests = np.concatenate([r_req, c_req + p])
        self.n_x, self.n_c = self.evs.size, (c_ev.size if with_charge else 0)
        if self.n_c:
            lo, hi = instance.charge_bounds
            station = instance.charge_station[c_req]
            self.station, self.bounds = station, (float(lo), float(hi))
            S = instance.n_stations
            self.G = sp.csr_array(
                (np.ones(self.n_c), (station, np.arange(self.n_c))), shape=(S, self.n_c)
            )
            self.upper = np.flatnonzero(np.isfinite(instance.rho_max))
            self.lower = np.flatnonzero(np.isfinite(instance.rho_min))
            eye = sp.eye_array(self.n_c, format="csr")
            self.box = sp.vstack([eye, -eye]).tocsr()
            self.box_rhs = np.concatenate([np.full(self.n_c, hi), np.full(self.n_c, -lo)])

    def project(
        self,
        vx: np.ndarray,
        vc: np.ndarray,
        xc: np.ndarray,
        bmin: np.ndarray,
        bmax: np.ndarray,
        x: np.ndarray | None = None,
        skip_x: bool = False,
    ) -> tuple[np.ndarray, np.ndarray]:
        import scipy.sparse as sp

        hx = np.zeros(0)
        if skip_x:
            hx = np.zeros(self.n_x) if x is None else x
        elif self.n_x:
            point = np.zeros(self.n_x) if x is None else x
            hx = _assignment_projection(vx, self.evs, self.requests, point)
        if not self.n_c:
            return hx, vc.copy()
        closed = _station_projection(
            vc[: self.n_c], xc, self.station, self.bounds, bmin, bmax
        )
        if closed is not None:
            return hx, closed
        coupling = self.G * np.maximum(xc, 0.0)[None, :]
        A = sp.vstack([self.box, coupling[self.upper], -coupling[self.lower]]).tocsc()
        b = np.concatenate([self.box_rhs, bmax[self.upper], -bmin[self.lower]])
        return hx, _clarabel_projection(vc[: self.n_c], A, b)[0]
