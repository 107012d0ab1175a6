"""Solve and certify one competing-operators slot: :func:`solve_compete_slot`.

What is dispatched
------------------
``method="gauss-seidel"`` dispatches the Gauss–Seidel point. With
``method="jacobi"`` the Jacobi run's point is dispatched when it is
feasible; when two operators grabbed the same request or more chargers
than are free (status ``"conflict"``), the slot is flagged
(``fallback=True``) and the Gauss–Seidel point, feasible by construction,
is dispatched instead. The dispatched point is checked against the shared
constraint every time (``InfeasibleError`` otherwise: never reached,
tested by mutation).

Certificate
-----------
``certificate="verify"`` runs :func:`gnep.verify` twice:

- on the full game (:func:`ridecharge.compete.compete_game`): the verdict
  (``certified`` is ``verdict == "equilibrium"``); the variational question
  is "not applicable" there (the PUC's bilinear coupling, see
  :mod:`ridecharge.compete.game`);
- on the operators' sub-game with the incentives fixed at the point
  (:func:`ridecharge.compete.operators_game`): its verdict and whether the
  point is a variational equilibrium of it (``variational_operators``).

Always (unless ``certificate="none"``): each player's exact gain from a
unilateral best response (``gains``, the fast Nikaido–Isoda terms), each
operator's own LP at the point with HiGHS (its value must equal its best
response's cost; its station duals are the capacity prices), and the
variational equilibrium's joint LP for the same incentives (its value
``ve_value`` is at most the potential at the point, ``potential``; they
are equal exactly when the point is a VE of the sub-game, and the joint
LP's duals are the common prices ``ve_prices``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from gnep.exceptions import InfeasibleError, InvalidInputError
from ridecharge.compete.algorithm import (
    COMPETE_METHODS,
    _iterate,
    _Run,
    combined_puc_response,
    joint_violation,
    operator_best_response,
    operator_cost,
)
from ridecharge.compete.instance import CompeteInstance
from ridecharge.compete.prices import operator_prices, split_price, variational_point
from ridecharge.incentives import puc_cost
from ridecharge.slot import SlotResult
from ridecharge.slot.algorithm import _result as _slot_result
from ridecharge.slot.algorithm import _Run as _SlotRun

__all__ = ["COMPETE_CERTIFICATES", "CompeteSlotResult", "solve_compete_slot"]

#: ``certificate="fast"``: a gain counts as 0 up to this times ``M`` (operators) or 1 USD^2.
FAST_TOL: float = 1e-9

#: The point is a VE of the sub-game when ``potential - ve_value <= VE_TOL max(1, |potential|)``.
VE_TOL: float = 1e-9

#: Valid ``certificate`` values of :func:`solve_compete_slot`.
COMPETE_CERTIFICATES: tuple[str, ...] = ("verify", "fast", "none")


@dataclass(frozen=True, eq=False)
class CompeteSlotResult:
    """Outcome of :func:`solve_compete_slot`.

    Attributes
    ----------
    names : tuple of str
        Operators.
    operators : tuple of SlotResult
        Per operator, its part of the dispatched point in the schema of
        :func:`ridecharge.slot.solve_slot` (EV per ride / charge request,
        incentives [USD]); its ``status``/``nit`` are the slot's, its
        ``ni_gains`` the operator's own (``"rsp"``), its EVs' (``"evs"``)
        and the PUC's (``"puc"``) gains, ``certified`` the slot's.
    method : str
        The scheme asked for.
    scheme : str
        The scheme whose point was dispatched.
    status, nit, cycle_length
        Of the dispatched run (:func:`ridecharge.slot.solve_slot`'s meanings).
    fallback : bool
        Jacobi conflicted and the Gauss–Seidel point was dispatched.
    statuses : dict of str to str
        Status of each scheme run (``"gauss-seidel"``, and ``"jacobi"``
        when run).
    schemes_agree : bool or None
        Both schemes ended at the same assignment and incentives (None when
        only one ran).
    capacity_used : ndarray, shape (S,)
        EVs of all operators sent to each station this minute.
    capacity_by_operator : ndarray of int, shape (K, S)
        The same per operator (who got the chargers).
    free_chargers : ndarray, shape (S,)
        Free chargers before the slot (``inf``: unlimited).
    gains : dict of str to float
        Each player's gain from its exact best response at the point
        [its cost units]; players ``rsp:<name>``, ``evs:<name>``, ``puc``.
    certified : bool
        ``verify``'s verdict is "equilibrium" (``certificate="verify"``); or
        every ``gain`` is at most :data:`FAST_TOL` times ``M`` (operators) or
        1 USD^2 (EVs, PUC) (``"fast"``); False for ``"none"``.
    verdict, variational : str or None
        :func:`gnep.verify` on the full game.
    verdict_operators, variational_operators : str or None
        :func:`gnep.verify` on the operators' sub-game with the incentives fixed.
    vi_residual_operators : float or None
        Its VI residual over ``X``.
    prices : ndarray, shape (K, S)
        Capacity price per operator and station [cost units per charger]
        (:mod:`ridecharge.compete.prices`).
    price_requests, price_net : ndarray, shape (K, S)
        The split ``price = requests * M + net``.
    prices_equal : bool
        Every station's price is the same for all operators (within
        ``1e-9 M``).
    ve_prices : ndarray, shape (S,)
        Common prices of the variational equilibrium's joint LP.
    potential, ve_value : float
        Sum of the operators' costs at the point, and the joint LP's optimum
        (``ve_value <= potential``; equal iff the point is a VE).
    ve_integral : bool
        The joint LP's vertex is 0/1.
    ve_capacity_by_operator : ndarray of int, shape (K, S)
        Chargers each operator gets at the variational equilibrium (compare
        :attr:`capacity_by_operator`: who got the chargers at the point);
        the point's own when it is a VE (``potential - ve_value <=``
        :data:`VE_TOL` ``max(1, |potential|)``), since the joint LP may
        return another of the tied optima.
    big_m : float
        :attr:`CompeteInstance.big_m`.
    message : str
        The dispatched scheme, its status and sweeps, and the fallback when
        Jacobi conflicted over chargers (one line, for logs).
    prices_equal_verify : str or None
        ``shared_prices=True``: :func:`gnep.verify`'s answer on the
        sub-game whether prices common to all operators fit ("yes", "no",
        "inconclusive", "not applicable"; :mod:`gnep.prices`), None otherwise.
    price_lower, price_upper : ndarray, shape (K, S)
        ``shared_prices=True``: the range of each operator's multiplier of
        each station row over all multipliers that fit [cost units per
        charger] (NaN: no row or not estimated).
    """

    names: tuple[str, ...]
    operators: tuple[SlotResult, ...]
    method: str
    scheme: str
    status: str
    nit: int
    cycle_length: int | None
    fallback: bool
    statuses: dict[str, str]
    schemes_agree: bool | None
    capacity_used: np.ndarray
    capacity_by_operator: np.ndarray
    free_chargers: np.ndarray
    gains: dict[str, float]
    certified: bool
    verdict: str | None = None
    variational: str | None = None
    verdict_operators: str | None = None
    variational_operators: str | None = None
    vi_residual_operators: float | None = None
    prices: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    price_requests: np.ndarray = field(default_factory=lambda: np.zeros((0, 0), dtype=int))
    price_net: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    prices_equal: bool = True
    ve_prices: np.ndarray = field(default_factory=lambda: np.zeros(0))
    potential: float = float("nan")
    ve_value: float = float("nan")
    ve_integral: bool = True
    ve_capacity_by_operator: np.ndarray = field(default_factory=lambda: np.zeros((0, 0), dtype=int))
    big_m: float = float("nan")
    message: str = ""
    prices_equal_verify: str | None = None
    price_lower: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    price_upper: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))


def _same_point(a: _Run, b: _Run) -> bool:
    return all(np.array_equal(u, v) for u, v in zip(a.request_evs, b.request_evs, strict=True)) \
        and all(np.array_equal(u, v) for u, v in zip(a.y_charges, b.y_charges, strict=True))


def _fast_gains(inst: CompeteInstance, run: _Run) -> dict[str, float]:
    p = [op.n_rides for op in inst.operators]
    charge_evs = [x[p[k]:] for k, x in enumerate(run.request_evs)]
    gains: dict[str, float] = {}
    for k, name in enumerate(inst.names):
        br = operator_best_response(inst, k, run.y_rides[k], run.y_charges[k], charge_evs)
        now = operator_cost(inst, k, run.request_evs[k], run.y_rides[k], run.y_charges[k])
        best = operator_cost(inst, k, br, run.y_rides[k], run.y_charges[k])
        gains[f"rsp:{name}"] = max(now - best, 0.0)
    for k, (name, op) in enumerate(zip(inst.names, inst.operators, strict=True)):
        fr = op.ride_feasible
        d = np.where(fr, run.y_rides[k] - op.ride_fixed_incentive, 0.0)
        gains[f"evs:{name}"] = max(float(np.vdot(d, d)) - op.ride_best_cost, 0.0)
    first = inst.operators[0]
    if inst.n_charges:
        best_y = combined_puc_response(inst, charge_evs)

        def cost(ys: Sequence[np.ndarray]) -> float:
            x = np.vstack([np.where(ce[None, :] == np.arange(op.n_evs)[:, None], 1.0, 0.0)
                           for ce, op in zip(charge_evs, inst.operators, strict=True)])
            return puc_cost(x, np.vstack(list(ys)), inst.charge_station, first.loss_target)

        gains["puc"] = max(cost(run.y_charges) - cost(best_y), 0.0)
    else:
        gains["puc"] = 0.0
    return gains


def solve_compete_slot(
    inst: CompeteInstance,
    *,
    method: str = "gauss-seidel",
    maxiter: int = 50,
    tol: float = 1e-9,
    incentives: bool = True,
    order: Sequence[int] | None = None,
    certificate: str = "verify",
    verify_tol: float = 1e-6,
    merit: bool = False,
    compare: bool = True,
    shared_prices: bool = False,
) -> CompeteSlotResult:
    """Solve one slot of the competing-operators game and certify the dispatched point.

    Parameters
    ----------
    inst : CompeteInstance
    method : {"gauss-seidel", "jacobi"}, default "gauss-seidel"
        Scheme to dispatch (module docstring; Jacobi falls back to
        Gauss–Seidel on a conflict).
    maxiter : int, default 50
        Maximum sweeps.
    tol : float, default 1e-9
        Stop rule of :func:`ridecharge.slot.solve_slot`.
    incentives : bool, default True
        ``False``: business as usual, one assignment pass on cost alone.
    order : sequence of int, optional
        Order of the operators in Gauss–Seidel sweeps and in the start
        (default ``0..K-1``: the first operator picks first).
    certificate : {"verify", "fast", "none"}, default "verify"
        Module docstring.
    verify_tol : float, default 1e-6
        ``tol`` of :func:`gnep.verify` (relative, per player).
    merit : bool, default False
        Also compute :func:`gnep.verify`'s first-order residuals (one
        projection per player; slower).
    compare : bool, default True
        Run both schemes (to report whether they agree); ``False`` runs
        only what is needed.
    shared_prices : bool, default False
        With ``certificate="verify"``: also let :func:`gnep.verify` estimate
        every operator's multipliers of the shared rows of the sub-game with
        their ranges (:mod:`gnep.prices`) and say whether common prices fit
        (``prices_equal_verify``, ``price_lower``, ``price_upper``); about
        three times the sub-game's verification cost.

    Returns
    -------
    CompeteSlotResult

    Raises
    ------
    ValueError
        Unknown ``method`` or ``certificate``.
    InvalidInputError
        Bad ``maxiter``, ``tol`` or ``order``.
    InfeasibleError
        If the PUC's problem is infeasible (as :func:`ridecharge.slot.solve_slot`).
    """
    import gnep
    from ridecharge.compete.game import compete_game, compete_vector, operators_game

    if method not in COMPETE_METHODS:
        raise ValueError(f"method: unknown {method!r}; valid: {', '.join(COMPETE_METHODS)}")
    if certificate not in COMPETE_CERTIFICATES:
        raise ValueError(
            f"certificate: unknown {certificate!r}; valid: {', '.join(COMPETE_CERTIFICATES)}")
    if not isinstance(maxiter, int | np.integer) or maxiter < 1:
        raise InvalidInputError(f"maxiter: need an integer >= 1, got {maxiter!r}")
    if not (tol >= 0 and np.isfinite(tol)):
        raise InvalidInputError(f"tol: need a finite value >= 0, got {tol!r}")
    runs: dict[str, _Run] = {}
    if method == "gauss-seidel" or compare or not incentives:
        runs["gauss-seidel"] = _iterate(inst, "gauss-seidel", maxiter, tol, incentives, order)
    if incentives and (method == "jacobi" or compare):
        runs["jacobi"] = _iterate(inst, "jacobi", maxiter, tol, incentives, order)
    scheme = method if method in runs else "gauss-seidel"
    fallback = False
    if runs[scheme].status == "conflict":
        fallback = True
        if "gauss-seidel" not in runs:
            runs["gauss-seidel"] = _iterate(inst, "gauss-seidel", maxiter, tol, incentives, order)
        scheme = "gauss-seidel"
    run = runs[scheme]
    p = [op.n_rides for op in inst.operators]
    charge_evs = [x[p[k]:] for k, x in enumerate(run.request_evs)]
    if joint_violation(inst, charge_evs) != (0, 0):
        raise InfeasibleError(
            f"slot: the {scheme} point violates the shared charger constraint; not dispatched")
    statuses = {name: r.status for name, r in runs.items()}
    agree = _same_point(runs["gauss-seidel"], runs["jacobi"]) if len(runs) == 2 else None
    by_operator = np.array([np.bincount(inst.charge_station[ce >= 0], minlength=inst.n_stations)
                            for ce in charge_evs]).reshape(len(charge_evs), inst.n_stations)
    used = by_operator.sum(axis=0).astype(float)
    K, S = inst.n_operators, inst.n_stations
    kw: dict = {}
    if certificate == "none":
        gains = {}
        certified = False
    else:
        gains = _fast_gains(inst, run)
        lps = operator_prices(inst, run.request_evs, run.y_rides, run.y_charges)
        prices = np.array([lp.station_price for lp in lps]).reshape(K, S)
        requests, net = split_price(prices, inst.big_m)
        potential = float(sum(operator_cost(inst, k, run.request_evs[k], run.y_rides[k],
                                            run.y_charges[k]) for k in range(K)))
        ve_evs, ve = variational_point(inst, run.y_rides, run.y_charges)
        if potential - ve.value <= VE_TOL * max(1.0, abs(potential)):
            # the point is itself a VE: the LP's vertex is only one of the tied optima
            ve_by = by_operator.copy()
        else:
            ve_by = np.array([np.bincount(inst.charge_station[x[p[k]:] >= 0], minlength=S)
                              for k, x in enumerate(ve_evs)]).reshape(K, S)
        kw.update(prices=prices, price_requests=requests, price_net=net,
                  prices_equal=bool(np.all(np.abs(prices - prices[:1]) <= 1e-9 * inst.big_m)),
                  ve_prices=ve.station_price, potential=potential, ve_value=ve.value,
                  ve_integral=ve.integral, ve_capacity_by_operator=ve_by)
        if certificate == "fast":
            # rsp gains are multiples of cost differences next to M; the others' are USD^2
            certified = all(g <= FAST_TOL * (inst.big_m if name.startswith("rsp") else 1.0)
                            for name, g in gains.items())
        else:
            try:
                game = compete_game(inst)
            except InvalidInputError:
                game = None  # no feasible pair: nobody can move
            if game is None:
                certified = True
                kw.update(verdict="equilibrium", variational="not applicable",
                          verdict_operators="equilibrium", variational_operators="yes",
                          vi_residual_operators=0.0)
            else:
                z = compete_vector(inst, run.request_evs, run.y_rides, run.y_charges)
                rep = gnep.verify(game, z, verify_tol, merit=merit, prices=False)
                sub = operators_game(inst, run.y_rides, run.y_charges)
                rep_ops = gnep.verify(sub, z[: sub.n], verify_tol, merit=merit,
                                      prices=shared_prices)
                if shared_prices:
                    kw.update(_verify_prices(inst, sub, rep_ops))
                certified = rep.verdict == "equilibrium"
                kw.update(verdict=rep.verdict, variational=rep.variational,
                          verdict_operators=rep_ops.verdict,
                          variational_operators=rep_ops.variational,
                          vi_residual_operators=rep_ops.variational_residual)
    unlimited_single = K == 1 and bool(np.all(np.isinf(inst.free_chargers)))
    per_op = []
    for k, (name, op) in enumerate(zip(inst.names, inst.operators, strict=True)):
        slot_run = _SlotRun(run.request_evs[k], run.y_rides[k], run.y_charges[k], run.nit,
                            run.status, run.cycle_length, scheme == "gauss-seidel")
        if unlimited_single:
            # the single-operator game itself: its own certificate, as solve_slot gives it
            per_op.append(_slot_result(op, slot_run, incentives, True,
                                       "none" if certificate == "none" else "ni", 1e-8))
            continue
        base = _slot_result(op, slot_run, incentives, True, "none", 1e-8)
        own = {"rsp": gains.get(f"rsp:{name}", float("nan")),
               "evs": gains.get(f"evs:{name}", float("nan")),
               "puc": gains.get("puc", float("nan"))}
        per_op.append(_replace_certificate(base, own, certified))
    message = f"{scheme}: {run.status} after {run.nit} sweep(s)"
    if fallback:
        message += " (jacobi conflicted over chargers; gauss-seidel point dispatched)"
    return CompeteSlotResult(
        names=inst.names, operators=tuple(per_op), method=method, scheme=scheme,
        status=run.status, nit=run.nit, cycle_length=run.cycle_length, fallback=fallback,
        statuses=statuses, schemes_agree=agree, capacity_used=used,
        capacity_by_operator=by_operator,
        free_chargers=inst.free_chargers.copy(), gains=gains, certified=certified,
        big_m=inst.big_m, message=message, **kw)


def _verify_prices(inst: CompeteInstance, sub: object, report: object) -> dict:
    """``verify``'s price ranges of the station rows per operator, and its equal-prices answer."""
    from ridecharge.compete.game import _Layout, shared_polyhedron

    K, S = inst.n_operators, inst.n_stations
    lower = np.full((K, S), np.nan)
    upper = np.full((K, S), np.nan)
    prices = getattr(report, "prices", None)
    if prices is None:
        return {"prices_equal_verify": None, "price_lower": lower, "price_upper": upper}
    lay = _Layout(inst)
    A, _, _, n_st = shared_polyhedron(lay)
    first = A.shape[0] - n_st
    names = list(getattr(sub, "names", ()))
    for k, name in enumerate(inst.names):
        if f"rsp:{name}" not in names:
            continue
        pp = prices.players[names.index(f"rsp:{name}")]
        for r, st in enumerate(lay.finite_stations):
            if pp.lower.size:
                lower[k, st] = pp.lower[first + r]
                upper[k, st] = pp.upper[first + r]
    return {"prices_equal_verify": prices.equal, "price_lower": lower, "price_upper": upper}


def _replace_certificate(base: SlotResult, gains: dict[str, float], certified: bool) -> SlotResult:
    from dataclasses import replace

    gap = float(sum(v for v in gains.values() if np.isfinite(v)))
    return replace(base, ni_gap=gap, ni_gains=gains, certified=certified, played_ni_gap=gap,
                   played_gains=None, played_certified=certified)
