"""Algorithm 1 of the paper on one slot: the fast path of :func:`solve_slot`.

Algorithm 1
-----------
Start ``y(0) = (clip(w), 0)``, ``x(0) = RSP(y(0))``. A Gauss–Seidel sweep
updates PUC, then EVs (both respond to ``x(k-1)``), then the RSP (responds
to ``y(k)``). Jacobi updates all three from ``z(k-1)``. The run stops when
``||z(k) - z(k-1)||_inf <= tol max(1, ||z(k)||_inf)`` (assignment and
incentives repeat), reports a cycle when ``z(k)`` repeats an earlier iterate
other than the previous one (the sweep is a map on a finite set of
assignments, so without damping it converges or cycles; cycles are found by
hashing the assignment and confirming the incentives), and stops at
``maxiter``. In every case the last assignment is the one to dispatch; the
status flags the slot. Proximal and damped steps act on the incentives only
(a damped assignment would be fractional). These are exactly the rules of
:func:`gnep.solve`, and ``gnep.solve(slot_game(inst), ...)`` reproduces the
fast path bit for bit (tests; ``solve_slot(..., backend="gnep")`` runs it).
The fast path only skips work whose result is known: an RSP call with the
same incentives as the previous one, and, for plain Gauss–Seidel, the sweep
after ``x(k) = x(k-1)``, which necessarily reproduces ``z(k)`` (both
reported as sweeps, as :func:`gnep.solve` counts them). This is the stop
rule the paper states; the authors' public code instead runs exactly two
iterations and gives the PUC a linear objective (SPEC) -- here the PUC
minimises the squared loss of the paper.

Ties between equal-cost assignments are broken by
:func:`scipy.optimize.linear_sum_assignment` on the ``(m, p + q)`` matrix
``c - y - M`` (0 on infeasible pairs): a deterministic function of the
instance, never of random or noise-sized perturbations, so equal inputs give
equal outputs.

The certificate of each solve comes from :mod:`ridecharge.slot.certificates`;
``backend="gnep"`` runs the same iteration through the :mod:`gnep` adapter
(:mod:`ridecharge.slot.adapter`).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from gnep.exceptions import InvalidInputError
from ridecharge.assignment import assignment_matrix, padded_assignment
from ridecharge.incentives import (
    _feasible_totals,
    puc_best_response,
    puc_linear_response,
    puc_proximal_response,
    puc_response_integral,
)
from ridecharge.slot.adapter import _gnep_run
from ridecharge.slot.certificates import MERIT_SOLVERS, SlotGap, SlotMerit, _ni_gap, slot_merit
from ridecharge.slot.instance import _MAX, SlotInstance, _kernel

__all__ = [
    "BACKENDS",
    "CERTIFICATES",
    "METHODS",
    "PUC_LOSSES",
    "RSP_VARIANTS",
    "STARTS",
    "SlotResult",
    "slot_start",
    "solve_slot",
]

#: Valid ``method`` values of :func:`solve_slot`.
METHODS: tuple[str, ...] = ("gauss-seidel", "jacobi")
#: Valid ``backend`` values of :func:`solve_slot`.
BACKENDS: tuple[str, ...] = ("fast", "gnep")
#: Valid ``certificate`` values of :func:`solve_slot`.
CERTIFICATES: tuple[str, ...] = ("ni", "merit", "none")
#: Valid ``puc_loss`` values of :func:`solve_slot` (paper's first).
PUC_LOSSES: tuple[str, ...] = ("squared", "linear")
#: Valid ``start`` values of :func:`solve_slot` (SPEC's first).
STARTS: tuple[str, ...] = ("best-response", "uniform")
#: Valid ``rsp_variant`` values of :func:`solve_slot` (SPEC's first).
RSP_VARIANTS: tuple[str, ...] = ("lexicographic", "padded-1e5")


@dataclass(frozen=True, eq=False)
class SlotResult:
    """Outcome of :func:`solve_slot`.

    Attributes
    ----------
    ride_ev : ndarray of int, shape (p,)
        EV assigned to each ride request, ``-1`` if unserved.
    charge_ev : ndarray of int, shape (q,)
        EV assigned to each charge request, ``-1`` if unserved.
    ride_incentive : ndarray, shape (p,)
        ``y_ij`` of each assigned ride pair [USD], NaN if unserved.
    charge_incentive : ndarray, shape (q,)
        ``y_ij`` of each assigned charge pair [USD], NaN if unserved.
    nit : int
        Number of sweeps (0 when ``incentives=False``: one assignment, no
        bargaining).
    converged : bool
        Whether assignment and incentives repeated within ``tol``.
    status : str
        ``"converged"``, ``"cycle"`` or ``"maxiter"``.
    cycle_length : int or None
        Period of the detected cycle.
    ni_gap : float
        Nikaido–Isoda gap at the returned point [cost units]; NaN when
        ``certificate="none"``.
    ni_gains : dict of str to float
        Each player's gain from a unilateral best response (``"rsp"``,
        ``"evs"``, ``"puc"``; 0 for a player absent from the game).
    merit : float or None
        Fukushima merit ``u(z)``, the sum of the per-block merits
        (``certificate="merit"`` only).
    certified : bool
        Every player's gain is ``<= certificate_tol * ni_scales[player]``
        and the point is feasible to the same relative tolerance (a
        property of the returned point: it can hold for a slot stopped at
        ``maxiter``).
    x : ndarray, shape (m, p + q)
        0/1 assignment ``[rides | charges]``.
    y : ndarray, shape (m, p + q)
        Incentives ``[y_R | y_C]`` [USD].
    message : str
        Human-readable summary.
    violation : float
        Largest violation of a station bound ``b_min,s <= rho_s <= b_max,s``
        at the returned point [USD].
    scale : float
        Sum of the per-player scales ``ni_scales`` (for reporting; the
        certificate is per player).
    merit_tol : float or None
        Sum of the per-block merit tolerances (``certificate="merit"``);
        ``merit <= merit_tol`` is necessary for ``merit_zero``, not
        sufficient.
    relative_violation : float
        The violation relative to the size of what each bound constrains
        (:class:`SlotGap`).
    ni_scales : dict of str to float
        Each player's own certificate scale (:class:`SlotGap`).
    merit_values, merit_tols : dict of str to float or None
        The merit per player block and its tolerance (:class:`SlotMerit`).
    merit_zero : bool or None
        Whether every block's merit is within its own tolerance: the merit
        certificate (``certificate="merit"`` only).
    played_ni_gap : float
        Nikaido–Isoda gap of the game actually played (the options'
        objectives: linear PUC loss, padded RSP program); equals ``ni_gap``
        with the paper's options. ``ni_gap`` is always the paper's game.
    played_gains : dict of str to float or None
        Per-player gains of the game actually played (``None``: same as
        ``ni_gains``).
    played_certified : bool
        ``certified`` for the game actually played.
    """

    ride_ev: np.ndarray
    charge_ev: np.ndarray
    ride_incentive: np.ndarray
    charge_incentive: np.ndarray
    nit: int
    converged: bool
    status: str
    cycle_length: int | None
    ni_gap: float
    ni_gains: dict[str, float]
    merit: float | None
    certified: bool
    x: np.ndarray
    y: np.ndarray
    message: str = ""
    violation: float = 0.0
    scale: float = 1.0
    merit_tol: float | None = field(default=None)
    played_ni_gap: float = float("nan")
    played_gains: dict[str, float] | None = None
    played_certified: bool = False
    relative_violation: float = 0.0
    ni_scales: dict[str, float] = field(default_factory=dict)
    merit_values: dict[str, float] | None = None
    merit_tols: dict[str, float] | None = None
    merit_zero: bool | None = None


def _check_options(method: str, certificate: str, maxiter: int, tol: float) -> None:
    if method not in METHODS:
        raise ValueError(f"method: unknown {method!r}; valid: {', '.join(METHODS)}")
    if certificate not in CERTIFICATES:
        raise ValueError(f"certificate: unknown {certificate!r}; valid: {', '.join(CERTIFICATES)}")
    if not isinstance(maxiter, int | np.integer) or maxiter < 1:
        raise InvalidInputError(f"maxiter: need an integer >= 1, got {maxiter!r}")
    if not (tol >= 0 and np.isfinite(tol)):
        raise InvalidInputError(f"tol: need a finite value >= 0, got {tol!r}")


def slot_start(
    instance: SlotInstance, *, incentives: bool = True, ev_player: bool = True
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Start point of Algorithm 1 (SPEC, "Decisions we fix").

    Parameters
    ----------
    instance : SlotInstance
    incentives, ev_player : bool
        As in :func:`solve_slot`.

    Returns
    -------
    request_ev : ndarray of int, shape (p + q,)
        ``x(0) = RSP(y(0))`` as one EV index per request (``-1`` unserved).
    y_ride : ndarray, shape (m, p)
        ``clip(w)`` (0 if ``ev_player`` or ``incentives`` is off) [USD].
    y_charge : ndarray, shape (m, q)
        ``clip(0, l_min, l_max)`` everywhere (0 if ``incentives`` is off) [USD].
    """
    m, p, q = instance.n_evs, instance.n_rides, instance.n_charges
    if incentives and ev_player:
        y_ride = instance.ride_best_incentive
    else:
        y_ride = np.zeros((m, p))
    kernel = _kernel(instance)
    # never written to: later iterates are new arrays
    y_charge = kernel.rest_matrix if incentives else np.zeros((m, q))
    # zero incentives (None) leave the assignment matrix as it is: the same matrix
    # without a dense copy minus zeros
    x = kernel.assign(y_ride if incentives and ev_player else None,
                      y_charge if incentives else None)
    return x, y_ride, y_charge


def _puc_step(
    instance: SlotInstance,
    charge_ev: np.ndarray,
    y_charge: np.ndarray,
    proximal: float,
    damping: float,
) -> np.ndarray:
    lo, hi = instance.charge_bounds
    if proximal > 0:
        new = puc_proximal_response(
            assignment_matrix(charge_ev, instance.n_evs),
            y_charge,
            proximal,
            instance.charge_station,
            instance.loss_target,
            instance.rho_min,
            instance.rho_max,
            lo,
            hi,
        )
    else:
        new = puc_response_integral(
            charge_ev,
            instance.charge_station,
            instance.loss_target,
            instance.rho_min,
            instance.rho_max,
            lo,
            hi,
            instance.n_evs,
        )
    if damping != 1.0:
        new = (1.0 - damping) * y_charge + damping * new
    return new


@dataclass
class _Run:
    request_ev: np.ndarray
    y_ride: np.ndarray
    y_charge: np.ndarray
    nit: int
    status: str
    cycle_length: int | None
    x_is_response: bool  # request_ev = RSP(current y), bit for bit
    played_response: bool | None = None  # the same for the RSP actually played (None: as above)


def _algorithm1(
    instance: SlotInstance,
    method: str,
    maxiter: int,
    tol: float,
    incentives: bool,
    ev_player: bool,
    proximal: float,
    damping: float,
) -> _Run:
    x, y_ride, y_charge = slot_start(instance, incentives=incentives, ev_player=ev_player)
    if not incentives:
        return _Run(x, y_ride, y_charge, 0, "converged", None, True)
    kernel = _kernel(instance)
    p = instance.n_rides
    jacobi = method == "jacobi"
    if not kernel.has_charge_pairs:
        # the PUC has no variable: the sweep reproduces y(0) and x(0) exactly
        return _Run(x, y_ride, y_charge, 1, "converged", None, True)
    plain = proximal == 0.0 and damping == 1.0
    fc = None if kernel.rest_is_zero else instance.charge_feasible

    def feasible_part(y: np.ndarray) -> np.ndarray:
        return y if fc is None else y[fc]

    yc_old = feasible_part(y_charge)
    seen: dict[bytes, list[tuple[int, np.ndarray]]] = {x.tobytes(): [(0, yc_old)]}
    # memo of the last RSP call: equal incentives give the same assignment
    last_y, last_x = y_charge, x
    lo_c, hi_c = instance.charge_bounds
    puc_scale = max(hi_c - lo_c, float(_MAX(np.abs(y_charge), None, initial=0.0)))
    for k in range(1, maxiter + 1):
        if plain:
            new_y_charge = kernel.puc(x[p:])
        else:
            new_y_charge = _puc_step(instance, x[p:], y_charge, proximal, damping)
        y_for_rsp = y_charge if jacobi else new_y_charge
        if y_for_rsp is last_y or (y_for_rsp == last_y).all():
            new_x = last_x
        else:
            new_x = kernel.assign(y_ride, y_for_rsp)
            last_y, last_x = y_for_rsp, new_x
        yc_new = feasible_part(new_y_charge)
        # gnep.solve's per-block scale of the PUC's incentives (bound width, magnitudes seen)
        puc_scale = max(puc_scale, float(_MAX(np.abs(new_y_charge), None, initial=0.0)))
        threshold = tol * puc_scale
        same_x = new_x is x or bool((new_x == x).all())
        step = float(_MAX(np.abs(yc_new - yc_old), None, initial=0.0))
        x, y_charge, yc_old = new_x, new_y_charge, yc_new
        if same_x and step <= threshold:
            return _Run(x, y_ride, y_charge, k, "converged", None, not jacobi)
        if same_x and plain and not jacobi and k < maxiter:
            # sweep k + 1 is determined: y = PUC(x(k)) = PUC(x(k-1)) = y(k) and
            # x = RSP(y(k)) = x(k); it converges (and no cycle can close first)
            return _Run(x, y_ride, y_charge, k + 1, "converged", None, True)
        earlier = seen.setdefault(x.tobytes(), [])
        for j, yc_j in reversed(earlier):
            if j < k - 1 and float(np.max(np.abs(yc_new - yc_j), initial=0.0)) <= threshold:
                return _Run(x, y_ride, y_charge, k, "cycle", k - j, not jacobi)
        earlier.append((k, yc_new))
    return _Run(x, y_ride, y_charge, maxiter, "maxiter", None, not jacobi)


def _variant_run(
    instance: SlotInstance,
    method: str,
    maxiter: int,
    tol: float,
    incentives: bool,
    ev_player: bool,
    proximal: float,
    damping: float,
    puc_loss: str,
    fixed_passes: int | None,
    start: str,
    start_weight: float,
    rsp_variant: str,
) -> _Run:
    """Algorithm 1 with the options of the authors' code (issue 7).

    The same sweep, stop and cycle rules as :func:`_algorithm1` (and the
    same result with the paper's options, tested), with pluggable PUC
    objective, start point and RSP program. With ``fixed_passes`` the loop
    runs exactly that many passes; the status then only *reports* whether
    the last pass repeated the iterate (``"converged"``), closed a cycle
    (``"cycle"``) or neither (``"maxiter"``).
    """
    kernel = _kernel(instance)
    m, p, q = instance.n_evs, instance.n_rides, instance.n_charges
    padded = rsp_variant == "padded-1e5"
    fr, fc = instance.ride_feasible, instance.charge_feasible

    def assign(y_ride: np.ndarray, y_charge: np.ndarray) -> np.ndarray:
        if not padded:
            return kernel.assign(y_ride, y_charge)
        cost = kernel.values.copy()
        cost[:, :p] -= np.where(fr, y_ride, 0.0)
        cost[:, p:] -= np.where(fc, y_charge, 0.0)
        return padded_assignment(cost, kernel.feasible)[0]

    y_ride = instance.ride_best_incentive if incentives and ev_player else np.zeros((m, p))
    y_charge = kernel.rest_matrix if incentives else np.zeros((m, q))
    lexi = not padded
    if not incentives:
        return _Run(assign(y_ride, y_charge), y_ride, y_charge, 0, "converged", None, lexi, True)
    jacobi = method == "jacobi"
    passes = maxiter if fixed_passes is None else fixed_passes
    if not kernel.has_charge_pairs:
        # the PUC has no variable: every pass reproduces y(0) and RSP(y(0))
        x = assign(y_ride, y_charge)
        return _Run(x, y_ride, y_charge, 1 if fixed_passes is None else passes, "converged",
                    None, lexi, True)
    plain = proximal == 0.0 and damping == 1.0
    linear = puc_loss == "linear"
    lo, hi = instance.charge_bounds
    station, loss = instance.charge_station, instance.loss_target
    b_lo, b_hi = instance.rho_min, instance.rho_max
    fmask = None if kernel.rest_is_zero else fc
    ride_norm = instance.ride_incentive_norm if ev_player else 0.0

    def feasible_part(y: np.ndarray) -> np.ndarray:
        return y if fmask is None else y[fmask]

    def puc(x_state: np.ndarray, y_prev: np.ndarray) -> np.ndarray:
        if x_state.ndim == 1:
            if plain and not linear:
                return kernel.puc(x_state[p:])
            xc = assignment_matrix(x_state[p:], m)
        else:
            xc = x_state[:, p:]
        if linear:
            new = puc_linear_response(xc, station, b_lo, b_hi, lo, hi)
        elif proximal > 0:
            new = puc_proximal_response(xc, y_prev, proximal, station, loss, b_lo, b_hi, lo, hi)
        else:
            new = puc_best_response(xc, station, loss, b_lo, b_hi, lo, hi)
        if damping != 1.0:
            new = (1.0 - damping) * y_prev + damping * new
        return new

    seen: dict[bytes, list[tuple[int, np.ndarray]]] = {}
    yc_old = feasible_part(y_charge)
    if start == "uniform":
        # the authors' fractional start: x_ij = 1/m on every feasible pair
        x = np.where(kernel.feasible, start_weight, 0.0)
    else:
        x = assign(y_ride, y_charge)
        seen[x.tobytes()] = [(0, yc_old)]
    status, cycle = "maxiter", None
    for k in range(1, passes + 1):
        new_y_charge = puc(x, y_charge)
        new_x = assign(y_ride, y_charge if jacobi else new_y_charge)
        yc_new = feasible_part(new_y_charge)
        threshold = tol * max(1.0, ride_norm, float(_MAX(np.abs(yc_new), None, initial=0.0)))
        same_x = x.ndim == 1 and bool((new_x == x).all())
        step = float(_MAX(np.abs(yc_new - yc_old), None, initial=0.0))
        x, y_charge, yc_old = new_x, new_y_charge, yc_new
        status, cycle = "maxiter", None
        if same_x and step <= threshold:
            status = "converged"
            if fixed_passes is None:
                return _Run(x, y_ride, y_charge, k, status, None, lexi and not jacobi,
                            not jacobi)
            continue
        if fixed_passes is None and same_x and plain and not jacobi and k < maxiter:
            # as in _algorithm1: sweep k + 1 reproduces z(k)
            return _Run(x, y_ride, y_charge, k + 1, "converged", None, lexi, True)
        earlier = seen.setdefault(x.tobytes(), [])
        for j, yc_j in reversed(earlier):
            if j < k - 1 and float(np.max(np.abs(yc_new - yc_j), initial=0.0)) <= threshold:
                status, cycle = "cycle", k - j
                break
        if status == "cycle" and fixed_passes is None:
            return _Run(x, y_ride, y_charge, k, status, cycle, lexi and not jacobi, not jacobi)
        earlier.append((k, yc_new))
    return _Run(x, y_ride, y_charge, passes, status, cycle, lexi and not jacobi, not jacobi)


def _played_gains(
    instance: SlotInstance,
    run: _Run,
    gains: dict[str, float],
    incentives: bool,
    puc_loss: str,
    rsp_variant: str,
    scales: dict[str, float],
) -> tuple[dict[str, float], dict[str, float]]:
    """Gains and scales of the game actually played (``gains``, ``scales``: the paper's game).

    The padded RSP keeps the lexicographic RSP's scale (the same costs with
    a larger constant on unserved requests, so a stricter test); the
    linear PUC's gradient is ``-1`` on each assigned pair, so its scale is
    ``(l_max - l_min)`` times their number.
    """
    played = dict(gains)
    played_scales = dict(scales)
    kernel = _kernel(instance)
    p = instance.n_rides
    request_ev = run.request_ev
    if rsp_variant == "padded-1e5":
        if run.played_response:
            played["rsp"] = 0.0
        else:
            cost = kernel.values - np.hstack([
                np.where(instance.ride_feasible, run.y_ride, 0.0),
                np.where(instance.charge_feasible, run.y_charge, 0.0),
            ])
            best = padded_assignment(cost, kernel.feasible)[1]
            served = np.flatnonzero(request_ev >= 0)
            size = max(kernel.feasible.shape)
            now = float(cost[request_ev[served], served].sum()) + 1e5 * (size - served.size)
            played["rsp"] = now - best
    if puc_loss == "linear" and incentives and kernel.n_stations:
        charge_ev = request_ev[p:]
        served, k = kernel.station_counts(charge_ev)
        rho = np.bincount(kernel.station[served], weights=run.y_charge[charge_ev[served], served],
                          minlength=kernel.n_stations)
        _, top = _feasible_totals(k.astype(float), kernel.rho_min, kernel.rho_max,
                                  kernel.l_lo, kernel.l_hi)
        # the authors' PUC maximises sum_s rho_s for an integral assignment (x^2 = x)
        played["puc"] = float(np.sum(top - rho))
        played_scales["puc"] = float(served.size * (kernel.l_hi - kernel.l_lo))
    return played, played_scales


def solve_slot(
    instance: SlotInstance,
    *,
    method: str = "gauss-seidel",
    maxiter: int = 50,
    tol: float = 1e-9,
    incentives: bool = True,
    ev_player: bool = True,
    certificate: str = "ni",
    proximal: float = 0.0,
    damping: float = 1.0,
    certificate_tol: float = 1e-8,
    backend: str = "fast",
    merit_solver: str = "clarabel",
    puc_loss: str = "squared",
    fixed_passes: int | None = None,
    start: str = "best-response",
    start_weight: float | None = None,
    rsp_variant: str = "lexicographic",
) -> SlotResult:
    """Run Algorithm 1 on one slot and certify the outcome.

    Parameters
    ----------
    instance : SlotInstance
        The slot's data.
    method : {"gauss-seidel", "jacobi"}, default "gauss-seidel"
        Sweep order. Gauss–Seidel: PUC, EVs, then RSP (paper, Algorithm 1);
        Jacobi: all from the previous iterate. With two effective blocks
        (the EVs' response does not depend on ``x``) Jacobi is two
        interleaved Gauss–Seidel runs and its 2-cycles can be artefacts.
    maxiter : int, default 50
        Maximum number of sweeps.
    tol : float, default 1e-9
        Stop when ``||z(k) - z(k-1)||_inf <= tol max(1, ||z(k)||_inf)``.
    incentives : bool, default True
        ``False``: business-as-usual / fossil fleet; one assignment on cost
        alone, all incentives 0, no bargaining.
    ev_player : bool, default True
        ``False``: autonomous fleet; ride incentives fixed at 0 and no EV
        player.
    certificate : {"ni", "merit", "none"}, default "ni"
        ``"ni"``: Nikaido–Isoda gap and gains; ``"merit"``: also the
        Fukushima merit (:func:`slot_merit`, a QP solve); ``"none"``: no
        certificate (``ni_gap`` NaN, ``certified`` False).
    proximal : float, default 0.0
        Proximal weight ``tau >= 0`` on the PUC's incentives (exact
        proximal best response, :func:`ridecharge.incentives.puc_proximal_response`).
        The EVs' response is already at its fixed point and unaffected.
    damping : float, default 1.0
        Step ``theta in (0, 1]`` on the incentives:
        ``y <- (1 - theta) y + theta BR(y)``. The assignment is never damped.
    certificate_tol : float, default 1e-8
        Relative tolerance of ``certified`` (module docstring).
    backend : {"fast", "gnep"}, default "fast"
        ``"fast"``: closed forms and one assignment per sweep in numpy (what
        the simulation uses); ``"gnep"``: :func:`gnep.solve` on
        :func:`slot_game` with the same start, order, stop and cycle rules
        (slower; gives the same result, bit for bit without ``proximal``;
        with ``proximal`` the generic solver's cvxpy answers differ from
        the exact proximal step by solver round-off). Without a feasible
        pair or with ``incentives=False`` there is nothing to iterate and
        both backends return the RSP's assignment directly.
    merit_solver : {"clarabel", "cvxpy", "gnep"}, default "clarabel"
        ``solver`` of :func:`slot_merit` for ``certificate="merit"``.
    puc_loss : {"squared", "linear"}, default "squared"
        The PUC's objective: the paper's ``sum_s (L_s - rho_s)^2``, or the
        authors' code's ``L_s c_RER - sum y_ij x_ij^2``
        (:func:`ridecharge.incentives.puc_linear_response`; it pushes the
        assigned incentives to ``min(l_max, b_max,s / k_s)``). Not combined
        with ``proximal``.
    fixed_passes : int or None, default None
        ``None``: iterate to the stop rule (``maxiter`` caps it). An integer
        ``n``: exactly ``n`` Gauss–Seidel (or Jacobi) passes, no convergence
        test, the assignment after the last pass dispatched (authors' code:
        2); ``status`` then reports whether the last pass repeated the
        iterate.
    start : {"best-response", "uniform"}, default "best-response"
        ``x(0) = RSP(y(0))`` (SPEC), or the authors' fractional
        ``x(0) = start_weight`` on every feasible pair, so the first PUC
        step sees a fractional assignment.
    start_weight : float, optional
        ``x_ij(0)`` of the uniform start, in ``(0, 1]``; default ``1 / m``
        (the simulation passes ``1 / n_evs`` of the whole fleet, the
        authors' 0.01).
    rsp_variant : {"lexicographic", "padded-1e5"}, default "lexicographic"
        The RSP's program: the lexicographic assignment (SPEC), or the
        authors' square-padded program with cost ``1e5`` on infeasible
        pairs, unserved above ``1e4``
        (:func:`ridecharge.assignment.padded_assignment`).

    Returns
    -------
    SlotResult

    Raises
    ------
    ValueError
        Unknown ``method`` or ``certificate`` (lists the valid ones).
    InvalidInputError
        Bad ``maxiter``, ``tol``, ``proximal`` or ``damping``.
    InfeasibleError
        If the PUC's problem is infeasible for some assignment (a station
        bound that excludes every reachable total).
    SolverError
        If the merit's QP fails (``certificate="merit"`` only).

    Notes
    -----
    The certificate (``ni_gap``, ``ni_gains``, ``certified``, ``merit``)
    always judges the dispatched point in the *paper's* game (squared PUC
    loss, lexicographic RSP), so that a run with the authors' options can be
    asked whether it dispatched an equilibrium of the game the paper
    states; ``played_ni_gap``, ``played_gains`` and ``played_certified``
    judge it in the game actually played (equal to the former with the
    paper's options).

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> inst = random_slot_instance(rng, n_evs=20, n_rides=3, n_charges=2)
    >>> res = solve_slot(inst)
    >>> res.status, res.certified
    ('converged', True)
    """
    _check_options(method, certificate, maxiter, tol)
    for name, value, valid in (
        ("puc_loss", puc_loss, PUC_LOSSES),
        ("start", start, STARTS),
        ("rsp_variant", rsp_variant, RSP_VARIANTS),
    ):
        if value not in valid:
            raise ValueError(f"{name}: unknown {value!r}; valid: {', '.join(valid)}")
    if fixed_passes is not None and (
        not isinstance(fixed_passes, int | np.integer) or fixed_passes < 1
    ):
        raise InvalidInputError(
            f"fixed_passes: need an integer >= 1 or None (stop rule), got {fixed_passes!r}"
        )
    weight = 1.0 / max(instance.n_evs, 1) if start_weight is None else float(start_weight)
    if not 0 < weight <= 1:
        raise InvalidInputError(f"start_weight: need 0 < start_weight <= 1, got {start_weight!r}")
    if puc_loss == "linear" and proximal > 0:
        raise InvalidInputError(
            "proximal: the proximal step is defined for puc_loss='squared' only; use proximal=0"
        )
    variant = (puc_loss, fixed_passes, start, rsp_variant) != (
        "squared", None, "best-response", "lexicographic")
    if variant and backend != "fast":
        raise ValueError(
            "backend: 'gnep' runs the paper's Algorithm 1 only; use backend='fast' with "
            "puc_loss, fixed_passes, start or rsp_variant"
        )
    if not (proximal >= 0 and np.isfinite(proximal)):
        raise InvalidInputError(f"proximal: need a finite value >= 0, got {proximal!r}")
    if not (0 < damping <= 1):
        raise InvalidInputError(f"damping: need 0 < damping <= 1, got {damping!r}")
    if backend not in BACKENDS:
        raise ValueError(f"backend: unknown {backend!r}; valid: {', '.join(BACKENDS)}")
    args = (instance, method, maxiter, tol, incentives, ev_player, float(proximal), float(damping))
    if merit_solver not in MERIT_SOLVERS:
        raise ValueError(
            f"merit_solver: unknown {merit_solver!r}; valid: {', '.join(MERIT_SOLVERS)}"
        )
    if variant:
        run = _variant_run(*args, puc_loss, fixed_passes, start, weight, rsp_variant)
    else:
        run = _algorithm1(*args) if backend == "fast" else _generic_run(*args)
    result = _result(
        instance, run, incentives, ev_player, certificate, certificate_tol, merit_solver
    )
    if not variant or certificate == "none":
        return replace(result, played_ni_gap=result.ni_gap, played_gains=None,
                       played_certified=result.certified)
    played, scales = _played_gains(instance, run, result.ni_gains, incentives, puc_loss,
                                   rsp_variant, result.ni_scales)
    gap = float(sum(played.values()))
    played_gap = SlotGap(gap, played, scales, result.violation, result.relative_violation)
    return replace(result, played_ni_gap=gap, played_gains=played,
                   played_certified=played_gap.certified(certificate_tol))


def _generic_run(
    instance: SlotInstance,
    method: str,
    maxiter: int,
    tol: float,
    incentives: bool,
    ev_player: bool,
    proximal: float,
    damping: float,
) -> _Run:
    """Algorithm 1 by :func:`gnep.solve` (:func:`ridecharge.slot.adapter._gnep_run`)."""
    if not incentives or not _kernel(instance).any_pair:
        # one assignment (business as usual) or nothing to play: no iteration
        return _algorithm1(instance, method, maxiter, tol, incentives, ev_player, 0.0, 1.0)
    start = slot_start(instance, incentives=incentives, ev_player=ev_player)
    request_ev, y_ride, y_charge, nit, status, cycle = _gnep_run(
        instance, start, method, maxiter, tol, incentives, ev_player, proximal, damping
    )
    return _Run(request_ev, y_ride, y_charge, nit, status, cycle, False)


def _result(
    instance: SlotInstance,
    run: _Run,
    incentives: bool,
    ev_player: bool,
    certificate: str,
    certificate_tol: float,
    merit_solver: str = "clarabel",
) -> SlotResult:
    p = instance.n_rides
    request_ev = run.request_ev
    y = np.hstack([run.y_ride, run.y_charge])
    served = np.flatnonzero(request_ev >= 0)
    incentive = np.full(request_ev.size, np.nan)
    incentive[served] = y[request_ev[served], served]
    merit: SlotMerit | None = None
    if certificate == "none":
        nan = float("nan")
        ni = SlotGap(nan, dict.fromkeys(("rsp", "evs", "puc"), nan),
                     dict.fromkeys(("rsp", "evs", "puc"), nan), nan, nan)
        certified = False
    else:
        ni = _ni_gap(
            instance,
            _kernel(instance),
            request_ev,
            run.y_ride,
            run.y_charge,
            y,
            incentives,
            ev_player,
            run.x_is_response,
        )
        certified = ni.certified(certificate_tol)
        if certificate == "merit":
            merit = slot_merit(
                instance,
                request_ev,
                run.y_ride,
                run.y_charge,
                incentives=incentives,
                ev_player=ev_player,
                solver=merit_solver,
            )
    x = np.zeros(y.shape)
    x[request_ev[served], served] = 1.0
    message = f"{run.status} after {run.nit} sweep(s)"
    if run.cycle_length is not None:
        message += f" (cycle of length {run.cycle_length}; last assignment dispatched)"
    elif run.status == "maxiter":
        message += " (no repeat; last assignment dispatched)"
    return SlotResult(
        ride_ev=request_ev[:p],
        charge_ev=request_ev[p:],
        ride_incentive=incentive[:p],
        charge_incentive=incentive[p:],
        nit=run.nit,
        converged=run.status == "converged",
        status=run.status,
        cycle_length=run.cycle_length,
        ni_gap=ni.gap,
        ni_gains=ni.gains,
        merit=None if merit is None else merit.value,
        certified=certified,
        x=x,
        y=y,
        message=message,
        violation=ni.violation,
        scale=float(sum(ni.scales.values())),
        merit_tol=None if merit is None else merit.tol,
        relative_violation=ni.relative_violation,
        ni_scales=ni.scales,
        merit_values=None if merit is None else merit.values,
        merit_tols=None if merit is None else merit.tols,
        merit_zero=None if merit is None else merit.zero,
    )
