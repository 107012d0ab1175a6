"""The slot game's certificates: Nikaido–Isoda gap and Fukushima merit, per player.

Certificate
-----------
The Nikaido–Isoda gap is ``sum_i [cost_i(z) - min_v cost_i(v, z_-i)]``; each
gain uses the player's exact best response (the RSP's by one assignment, the
others in closed form). A Gauss–Seidel fixed point has gap 0 by construction
(up to the round-off of splitting ``rho_s`` into ``k_s`` equal parts; SPEC,
"Subtleties"): the informative slots are those that cycle or hit
``maxiter``, where the gap measures how far from an equilibrium the
dispatched point is. ``certified`` judges the dispatched point, not the run:
the PUC's minimisers are not unique (it ignores incentives on unassigned
pairs), so the iteration can reach an equilibrium whose incentives differ
from the canonical response and leave it again; a point returned at
``maxiter`` can therefore be certified.

Tolerances are per player, each relative to that player's own scale and
never to another player's magnitudes (no absolute floor in the user's
units either). The scale ``s_i(z)`` is the range of player ``i``'s cost
*linearized at z* over its set, ``max_v <F_i(z), v> - min_v <F_i(z), v>``:
exactly for the RSP (its cost is linear; ``F_x = c - y - M < 0`` on every
feasible pair, so the range is ``-min_x <F_x, x>``, one assignment), and
over the incentive box containing the set for the EVs
(``(r_max - r_min) sum |2 (y - w)|``) and the PUC
(``(l_max - l_min) sum |2 (L_s - rho_s) x_ij|``). For a convex player the
gain is at most ``<F_i(z), z_i - v>``, so ``gain_i <= certificate_tol *
s_i`` says that the best deviation gains less than that fraction of the
first-order bound; ``gain_i / s_i`` is unchanged when a player's cost is
scaled or shifted or its variables are rescaled with their bounds. For the
PUC at an interior optimum (``rho*_s = L_s``) the gain is
``sum_s (rho_s - L_s)^2`` and the scale ``2 (l_max - l_min) sum_s k_s
|rho_s - L_s|``: at one station the test reads ``|rho_s - L_s| <=
2 certificate_tol k_s (l_max - l_min)``: the total within ``2
certificate_tol`` of the range of totals it can take, whatever the size of
``L_s``. With
the ``M``-sized assignment block in a shared scale, a PUC at the paper's
``c_RER = 1e-5`` (``L_s`` about ``1e-4``) could set its incentives to 0 and
still pass; per player it cannot (tests). ``certified`` also needs the
point feasible: every station-bound violation at most ``certificate_tol``
times ``k_s (l_max - l_min)``, the size of the total it bounds.

The merit (:func:`slot_merit`) is Fukushima's regularized gap of the QVI
with ``H = I`` (the ``- 1/2`` sign, as in Fukushima 1992; the paper prints
``+ 1/2``, both are ``>= 0`` and vanish at the same points). ``S(z)`` is a
product of the players' sets, so the merit is a sum of one nonnegative term
per player block; each is judged against ``relative_tol * s_i`` (the same
scales) and each block's projection is solved on its own. The
variational-equilibrium notion does not apply to this game (the coupling
constraint belongs to the PUC alone and is bilinear in ``(x, y)``).

Both functions take any integral point (the merit also a fractional
stacked vector); :func:`ridecharge.slot.solve_slot` calls them on the
point it dispatches.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from gnep.exceptions import InvalidInputError, SolverError
from ridecharge.incentives import puc_best_totals
from ridecharge.slot.adapter import slot_game
from ridecharge.slot.dual import assignment_potentials, rsp_merit_bound
from ridecharge.slot.instance import SlotInstance, _Kernel, _kernel

# the projections live in their own module; the private names stay reachable here
from ridecharge.slot.projections import _assignment_projection as _assignment_projection
from ridecharge.slot.projections import _clarabel_projection as _clarabel_projection
from ridecharge.slot.projections import (
    _direct_projection,
    _DirectProjection,
    _merit_problem,
    _MeritProblem,
)
from ridecharge.slot.projections import _ev_classes as _ev_classes
from ridecharge.slot.projections import _station_projection as _station_projection
from ridecharge.slot.vector import _slot_blocks, slot_unstack, slot_vector

__all__ = ["MERIT_SOLVERS", "SlotGap", "SlotMerit", "slot_merit", "slot_ni_gap"]

#: Valid ``solver`` values of :func:`slot_merit`.
MERIT_SOLVERS: tuple[str, ...] = ("clarabel", "cvxpy", "gnep")


@dataclass(frozen=True)
class SlotGap:
    """Nikaido–Isoda gap of one slot point, per player (:func:`slot_ni_gap`).

    Attributes
    ----------
    gap : float
        Sum of the gains [each player's cost units; a sum for reporting
        only: the certificate is per player].
    gains : dict of str to float
        ``cost_i(z) - min_v cost_i(v, z_-i)`` for ``"rsp"``, ``"evs"``,
        ``"puc"`` (0 for a player absent from the game).
    scales : dict of str to float
        Each player's own scale ``s_i(z)`` (module docstring,
        "Certificate"): the range of the player's cost linearized at ``z``
        over its set (the RSP's assignment polytope exactly, the
        incentive boxes for the EVs and the PUC). 0 for an absent player.
    violation : float
        Largest violation of a station bound or an incentive bound [USD].
    relative_violation : float
        The same, each violation divided by the size of what it bounds:
        ``k_s (l_max - l_min)`` for station ``s`` with ``k_s`` assigned
        pairs, the box width for an incentive.
    """

    gap: float
    gains: dict[str, float]
    scales: dict[str, float]
    violation: float
    relative_violation: float

    def certified(self, tol: float = 1e-8) -> bool:
        """Whether every gain is ``<= tol * scale`` of its player and the point is feasible.

        Feasible means ``relative_violation <= tol``. Each player is judged
        on its own scale, never on another player's magnitudes.
        """
        return bool(
            all(self.gains[k] <= tol * self.scales[k] for k in self.gains)
            and self.relative_violation <= tol
        )


def _relative_excess(excess: np.ndarray, size: np.ndarray | float) -> float:
    """``max(excess / size)`` over positive excesses (``inf`` if the size is 0)."""
    excess = np.asarray(excess, dtype=float)
    bad = excess > 0
    if not bad.any():
        return 0.0
    size = np.broadcast_to(np.asarray(size, dtype=float), excess.shape)[bad]
    with np.errstate(divide="ignore"):
        return float(np.max(np.where(size > 0, excess[bad] / np.where(size > 0, size, 1.0),
                                     np.inf)))


def slot_ni_gap(
    instance: SlotInstance,
    request_ev: np.ndarray,
    y_ride: np.ndarray,
    y_charge: np.ndarray,
    *,
    incentives: bool = True,
    ev_player: bool = True,
    x_is_response: bool = False,
) -> SlotGap:
    """Nikaido–Isoda gap of an integral point, with each player's gain and scale.

    Parameters
    ----------
    instance : SlotInstance
    request_ev : ndarray of int, shape (p + q,)
        Assignment as one EV index per request ``[rides | charges]``
        (``-1`` unserved); pairs must be feasible.
    y_ride : ndarray, shape (m, p)
        Ride incentives [USD] (only feasible pairs matter).
    y_charge : ndarray, shape (m, q)
        Charge incentives [USD] (only feasible pairs matter).
    incentives, ev_player : bool
        Which players take part (as in :func:`solve_slot`); an absent player
        has gain 0.
    x_is_response : bool, default False
        Set when ``request_ev`` was computed by the RSP's best response to
        exactly these incentives; its gain is then 0 without a new
        assignment.

    Returns
    -------
    SlotGap
        ``gains["rsp"]`` is ``f(x, y) - min_x' f(x', y)`` with
        ``f = sum (c - y - M) x`` (exact, via one assignment); the EVs' and
        the PUC's gains use their closed-form best responses.
        ``.certified(tol)`` is the per-player test.

    Raises
    ------
    InvalidInputError
        On wrong shapes, or an assignment that uses an infeasible pair or an
        EV twice.
    InfeasibleError
        If the PUC has no feasible response to the assignment.
    """
    kernel = _kernel(instance)
    p = instance.n_rides
    request_ev = np.asarray(request_ev, dtype=np.intp)
    y_ride = np.asarray(y_ride, dtype=float)
    y_charge = np.asarray(y_charge, dtype=float)
    m, n = kernel.feasible.shape
    if request_ev.shape != (n,):
        raise InvalidInputError(f"request_ev: need shape (p + q,) = ({n},), got {request_ev.shape}")
    if y_ride.shape != (m, p) or y_charge.shape != (m, n - p):
        raise InvalidInputError(
            f"y_ride, y_charge: need shapes ({m}, {p}) and ({m}, {n - p}), got "
            f"{y_ride.shape} and {y_charge.shape}"
        )
    served = np.flatnonzero(request_ev >= 0)
    if (
        np.unique(request_ev[served]).size != served.size
        or not kernel.feasible[request_ev[served], served].all()
    ):
        raise InvalidInputError(
            "request_ev: must use feasible pairs and each EV at most once; use -1 (unserved)"
        )
    # only feasible pairs are variables: the others take their canonical values
    fr, fc = instance.ride_feasible, instance.charge_feasible
    if incentives and ev_player:
        y_ride = np.where(fr, y_ride, instance.ride_best_incentive)
    y_charge = np.where(fc, y_charge, kernel.rest)
    result = _ni_gap(
        instance,
        kernel,
        request_ev,
        y_ride,
        y_charge,
        np.hstack([y_ride, y_charge]),
        incentives,
        ev_player,
        x_is_response,
    )
    r_lo, r_hi = instance.ride_bounds
    excess = [result.violation]
    relative = [result.relative_violation]
    if incentives and ev_player and fr.any():
        box = np.maximum(r_lo - y_ride[fr], y_ride[fr] - r_hi)
        excess.append(float(np.max(box)))
        relative.append(_relative_excess(box, r_hi - r_lo))
    if incentives and fc.any():
        box = np.maximum(kernel.l_lo - y_charge[fc], y_charge[fc] - kernel.l_hi)
        excess.append(float(np.max(box)))
        relative.append(_relative_excess(box, kernel.l_hi - kernel.l_lo))
    return replace(result, violation=max(0.0, *excess), relative_violation=max(relative))


def _ni_gap(
    instance: SlotInstance,
    kernel: _Kernel,
    request_ev: np.ndarray,
    y_ride: np.ndarray,
    y_charge: np.ndarray,
    y: np.ndarray,
    incentives: bool,
    ev_player: bool,
    x_is_response: bool,
) -> SlotGap:
    """:func:`slot_ni_gap` without input checks (``y = [y_ride | y_charge]``).

    Only the station bounds enter the violation here (the incentives of the
    fast path lie in their boxes by construction).
    """
    p = kernel.p

    def rsp_value(assignment: np.ndarray) -> tuple[int, float]:
        served = np.flatnonzero(assignment >= 0)
        evs = assignment[served]
        return served.size, float(np.sum(kernel.values[evs, served] - y[evs, served]))

    n_served, value = rsp_value(request_ev)
    rsp_gain = 0.0
    n_best, best_value = n_served, value
    if not x_is_response:
        n_best, best_value = rsp_value(kernel.assign(y_ride, y_charge))
        rsp_gain = kernel.big_m * (n_best - n_served) + (value - best_value)
    # the RSP's gradient c - y - M is < 0 on every feasible pair, so its linear
    # cost ranges over [min, 0] on the assignment polytope: the scale is -min
    scales = {"rsp": kernel.big_m * n_best - best_value, "evs": 0.0, "puc": 0.0}
    ev_gain = 0.0
    if incentives and ev_player:
        if y_ride is instance.ride_best_incentive:
            # at their own best response the EVs gain nothing: their best cost (a dense
            # (m, p) sum) is only needed below
            ev_gain = 0.0
            scales["evs"] = instance.ride_best_scale
        else:
            fr = instance.ride_feasible
            d_now = y_ride[fr] - instance.ride_fixed_incentive[fr]
            ev_gain = float(d_now @ d_now) - instance.ride_best_cost
            r_lo, r_hi = instance.ride_bounds
            scales["evs"] = 2.0 * (r_hi - r_lo) * float(np.abs(d_now).sum())
    puc_gain = 0.0
    violation = relative_violation = 0.0
    if incentives and kernel.n_stations:
        charge_ev = request_ev[p:]
        served, k = kernel.station_counts(charge_ev)
        st = kernel.station[served]
        rho = np.bincount(
            st, weights=y_charge[charge_ev[served], served], minlength=kernel.n_stations
        )
        rho_best = puc_best_totals(
            k, kernel.loss, kernel.rho_min, kernel.rho_max, kernel.l_lo, kernel.l_hi
        )
        d_now = kernel.loss - rho
        d_best = kernel.loss - rho_best
        puc_gain = float(d_now @ d_now) - float(d_best @ d_best)
        width = kernel.l_hi - kernel.l_lo
        # gradient -2 (L_s - rho_s) x_ij: nonzero on the k_s assigned pairs only
        scales["puc"] = 2.0 * width * float(k @ np.abs(d_now))
        excess = np.maximum(kernel.rho_min - rho, rho - kernel.rho_max)
        violation = max(0.0, float(np.max(excess)))
        relative_violation = _relative_excess(excess, k * width)
    gains = {"rsp": float(rsp_gain), "evs": float(ev_gain), "puc": float(puc_gain)}
    return SlotGap(
        float(rsp_gain + ev_gain + puc_gain), gains, scales, violation, relative_violation
    )


@dataclass(frozen=True)
class SlotMerit:
    """Fukushima's merit of one slot point, per player block (:func:`slot_merit`).

    Attributes
    ----------
    value : float
        ``u(z)``, the sum of the block merits.
    values : dict of str to float
        ``u_i(z) = -<F_i, d_i> - 1/2 ||d_i||^2`` with ``d_i = h_i(z) - z_i``
        for each player block present (``"rsp"``, ``"evs"``, ``"puc"``).
        Each is ``>= 0`` at a feasible point and 0 exactly where the block
        solves its own VI given the others (for these convex players: is a
        best response).
    tols : dict of str to float
        ``relative_tol * s_i(z)`` with ``s_i`` the player's own scale (the
        same as :class:`SlotGap`'s): a block's merit counts as zero below
        its own tolerance, never below another block's.
    bounded : tuple of str
        Blocks whose value is an upper bound from assignment duals
        (``slot_merit(rsp_dual=True)``, :mod:`ridecharge.slot.dual`), not
        the projection's value: the exact merit lies in ``[0, value]``.

    Notes
    -----
    With ``H = I`` the projection's target ``z - F(z)`` adds variables and
    gradients, so the merit changes when one player's cost alone is
    multiplied by a constant; a block's verdict is unchanged under a change
    of units that scales a quadratic player's cost as the square of its
    variables (tested for the PUC in cents). The Nikaido–Isoda test of
    :class:`SlotGap` is invariant under both and is the certificate
    :func:`ridecharge.slot.solve_slot` reports as ``certified``.
    """

    value: float
    values: dict[str, float]
    tols: dict[str, float]
    bounded: tuple[str, ...] = ()

    @property
    def tol(self) -> float:
        """Sum of the block tolerances (``value <= tol`` is implied by :attr:`zero`)."""
        return float(sum(self.tols.values()))

    @property
    def zero(self) -> bool:
        """Whether every block's merit is within its own tolerance (the certificate).

        One-sided: a block merit below ``-tol`` is round-off or a sign of an
        infeasible point, which the feasibility test of :func:`slot_ni_gap`
        judges.
        """
        return all(self.values[k] <= self.tols[k] for k in self.values)


def _merit_scales(
    instance: SlotInstance, z: np.ndarray, F: np.ndarray, blocks: dict[str, Any],
    rsp_scale: float | None = None,
) -> dict[str, float]:
    """Each block's scale ``s_i(z)``, as in :func:`_ni_gap` but for any (fractional) ``z``.

    ``rsp_scale`` replaces the RSP's (one assignment) when given.
    """
    kernel = _kernel(instance)
    scales: dict[str, float] = {}
    sr, sc = blocks["yr"], blocks["yc"]
    if rsp_scale is not None:
        scales["rsp"] = rsp_scale
    elif kernel.any_pair:
        _, y_ride, y_charge = slot_unstack(
            instance, z, incentives=blocks["with_charge"], ev_player=sr is not None
        )
        best = kernel.assign(y_ride, y_charge)
        chosen = np.flatnonzero(best >= 0)
        # the columns of F_x in the (m, p + q) matrix are c - y - M < 0: the
        # linear cost ranges over [min, 0] on the assignment polytope
        matrix = kernel.values - np.hstack([y_ride, y_charge]) - kernel.big_m
        scales["rsp"] = -float(matrix[best[chosen], chosen].sum())
    if sr is not None:
        r_lo, r_hi = instance.ride_bounds
        scales["evs"] = (r_hi - r_lo) * float(np.abs(F[sr]).sum())
    if sc is not None:
        l_lo, l_hi = instance.charge_bounds
        scales["puc"] = (l_hi - l_lo) * float(np.abs(F[sc]).sum())
    return scales


def slot_merit(
    instance: SlotInstance,
    request_ev: np.ndarray | None = None,
    y_ride: np.ndarray | None = None,
    y_charge: np.ndarray | None = None,
    *,
    z: np.ndarray | None = None,
    incentives: bool = True,
    ev_player: bool = True,
    relative_tol: float = 1e-8,
    solver: str = "clarabel",
    rsp_dual: bool = True,
) -> SlotMerit:
    """Fukushima's regularized gap of the slot's QVI, with ``H = I``, per player block.

    ``u(z) = -<F(z), h(z) - z> - 1/2 ||h(z) - z||^2`` with
    ``h(z) = proj_{S(z)}(z - F(z))`` (SPEC; Fukushima 1992). The variables
    are those of :func:`slot_game` (feasible pairs only, so no big-M entry
    of an infeasible pair enters ``F``; no ``exclude`` is needed). ``u >= 0``
    for ``z`` in ``S(z)``, and ``u = 0`` exactly at solutions of the QVI.
    The value equals ``gnep.regularized_gap(slot_game(instance), z).value``
    (tests) at a fraction of its cost.

    ``S(z) = X x [r_min, r_max]^R x Y_C(x)`` is a product of the players'
    sets (the PUC's depends on the RSP's ``x`` at ``z``, which is data for
    the projection), so ``h`` and ``u`` split into one term per player
    block, each ``>= 0``, and the certificate judges each block against its
    own scale (:class:`SlotMerit`): the assignment block's ``M``-sized
    entries no longer set the tolerance of the PUC's incentives. The
    projections are Clarabel QPs for ``X`` and for the PUC's set (the ride
    box is a clip), status checked. The cvxpy variant caches its
    parametrized problems per slot structure (sizes, feasibility masks,
    stations, charge bounds; the 16 most recent). See
    ``benchmarks/RESULTS.md`` for timings.

    Parameters
    ----------
    instance : SlotInstance
    request_ev : ndarray of int, shape (p + q,), optional
        Integral assignment (EV per request, ``-1`` unserved).
    y_ride, y_charge : ndarray, shapes (m, p) and (m, q), optional
        Incentives [USD].
    z : ndarray, optional
        Instead of the three above: a stacked vector in :func:`slot_game`'s
        layout (may be fractional).
    incentives, ev_player : bool
        Which players take part (as in :func:`solve_slot`).
    relative_tol : float, default 1e-8
        Each block's tolerance relative to its own scale.
    solver : {"clarabel", "cvxpy", "gnep"}, default "clarabel"
        ``"clarabel"``: the QPs assembled as sparse matrices and passed to
        Clarabel directly (no modelling layer: every call costs the same,
        a new slot structure included); ``"cvxpy"``: parametrized cvxpy
        problems cached per slot structure (first call builds them). Both
        use tight Clarabel tolerances, retried with the defaults.
        ``"gnep"``: the generic :func:`gnep.regularized_gap` on
        :func:`slot_game` (per-player projections, polished; much slower
        for large slots), split into blocks from its ``h``.
    rsp_dual : bool, default True
        With ``solver="clarabel"``: bound the RSP block first by assignment
        duals (:mod:`ridecharge.slot.dual`, no QP). When the bound is within
        the block's tolerance -- taken on the conservative scale
        ``-<F_x, x>`` of the point, at most the exact scale -- the block is
        certified with that bound as its value (``SlotMerit.bounded``);
        otherwise the exact projection runs as with ``rsp_dual=False``.

    Returns
    -------
    SlotMerit
        ``.value`` the merit, ``.values`` / ``.tols`` per block,
        ``.zero`` the certificate and ``.bounded`` the blocks whose value is
        a dual upper bound.

    Raises
    ------
    InvalidInputError
        If neither ``z`` nor the three arrays are given, or ``z`` has the
        wrong shape.
    ValueError
        Unknown ``solver`` (lists the valid ones).
    SolverError
        If a projection QP does not solve to optimality.
    """
    blocks = _slot_blocks(instance, incentives, ev_player)
    if z is None:
        if request_ev is None or y_ride is None or y_charge is None:
            raise InvalidInputError(
                "slot_merit: give either z or all of request_ev, y_ride, y_charge"
            )
        z = slot_vector(
            instance, request_ev, y_ride, y_charge, incentives=incentives, ev_player=ev_player
        )
    z = np.asarray(z, dtype=float)
    if z.shape != (blocks["n"],):
        raise InvalidInputError(f"z: need shape ({blocks['n']},) for this instance, got {z.shape}")
    if solver not in MERIT_SOLVERS:
        raise ValueError(f"solver: unknown {solver!r}; valid: {', '.join(MERIT_SOLVERS)}")
    F = _pseudo_gradient(instance, z, blocks)
    v = z - F
    sx, sr, sc = blocks["x"], blocks["yr"], blocks["yc"]
    bound = None
    if rsp_dual and solver == "clarabel" and _kernel(instance).any_pair:
        bound = _rsp_dual_bound(instance, z[sx], F[sx], relative_tol)
    tols = {k: relative_tol * s for k, s in _merit_scales(
        instance, z, F, blocks, None if bound is None else bound[1]).items()}
    n_rx = instance.ride_pairs[0].size
    xc = z[sx][n_rx:]
    if not _kernel(instance).any_pair:
        return SlotMerit(0.0, dict.fromkeys(tols, 0.0), tols)
    if solver == "gnep":
        import gnep

        merit = gnep.regularized_gap(
            slot_game(instance, incentives=incentives, ev_player=ev_player), z
        )
        if merit.status == "failed":
            raise SolverError(f"slot_merit: gnep.regularized_gap failed: {merit.message}")
        h = np.asarray(merit.h, dtype=float)
    else:
        if solver == "cvxpy":
            problem: _MeritProblem | _DirectProjection = _merit_problem(
                instance, blocks["with_charge"]
            )
        else:
            problem = _direct_projection(instance, blocks["with_charge"])
        vc = v[sc] if sc is not None else np.zeros(0)
        if isinstance(problem, _DirectProjection):
            hx, hc = problem.project(
                v[sx], vc, xc, instance.rho_min, instance.rho_max, x=z[sx],
                skip_x=bound is not None,
            )
        else:
            hx, hc = problem.project(v[sx], vc, xc, instance.rho_min, instance.rho_max)
        h = z.copy()
        h[sx] = hx
        if sr is not None:
            h[sr] = np.clip(v[sr], *instance.ride_bounds)
        if sc is not None:
            h[sc] = hc
    d = h - z
    values = {}
    for name, part in (("rsp", sx), ("evs", sr), ("puc", sc)):
        if part is not None:
            values[name] = -_dot(F[part], d[part]) - 0.5 * _dot(d[part], d[part])
    if bound is not None:
        values["rsp"] = bound[0]
    return SlotMerit(float(sum(values.values())), values, tols,
                     ("rsp",) if bound is not None else ())


def _dot(a: np.ndarray, b: np.ndarray) -> float:
    """``a . b`` by a pairwise sum, not BLAS: a multithreaded ``ddot`` on a loaded
    machine cost milliseconds per call on 10^5 entries (``benchmarks/RESULTS.md``)."""
    return float(np.add.reduce(a * b))


def _rsp_dual_bound(
    instance: SlotInstance, x: np.ndarray, F: np.ndarray, relative_tol: float
) -> tuple[float, float] | None:
    """``(U, scale)`` when assignment duals certify the RSP block's merit, else ``None``.

    ``scale = -<F, x>`` is at most the block's exact scale ``-min_X <F, .>``
    (``F < 0`` and ``x`` in ``X``), so ``U <= relative_tol * scale`` implies
    the exact block test; ``U`` bounds the block's merit from above
    (:func:`ridecharge.slot.dual.rsp_merit_bound`).
    """
    p = instance.n_rides
    r_ev, r_req = instance.ride_pairs
    c_ev, c_req = instance.charge_pairs
    evs = np.concatenate([r_ev, c_ev])
    requests = np.concatenate([r_req, c_req + p])
    n_requests = p + instance.n_charges
    found = assignment_potentials(evs, requests, F, x, instance.n_evs, n_requests)
    if found is None:
        return None
    lam, mu, _, _ = found
    value = rsp_merit_bound(evs, requests, F, x, lam, mu)
    scale = -_dot(F, x)
    if not (np.isfinite(value) and value <= relative_tol * scale):
        return None
    return value, scale


def _pseudo_gradient(instance: SlotInstance, z: np.ndarray, blocks: dict[str, Any]) -> np.ndarray:
    """``F(z)``: each player's gradient with respect to its own block."""
    rr, rj = instance.ride_pairs
    cr, cj = instance.charge_pairs
    n_r = rr.size
    F = np.empty_like(z)
    x = z[blocks["x"]]
    yr = z[blocks["yr"]] if blocks["yr"] is not None else np.zeros(n_r)
    yc = z[blocks["yc"]] if blocks["yc"] is not None else np.zeros(cr.size)
    M = instance.big_m
    F[blocks["x"]] = np.concatenate(
        [instance.ride_cost[rr, rj] - yr - M, instance.charge_cost[cr, cj] - yc - M]
    )
    if blocks["yr"] is not None:
        F[blocks["yr"]] = 2.0 * (yr - instance.ride_fixed_incentive[rr, rj])
    if blocks["yc"] is not None:
        xc = x[n_r:]
        station = instance.charge_station[cj]
        rho = np.bincount(station, weights=xc * yc, minlength=instance.n_stations)
        F[blocks["yc"]] = -2.0 * (instance.loss_target - rho)[station] * xc
    return F
