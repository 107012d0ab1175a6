"""The slot game as :mod:`gnep` objects, and the generic-solver backend of Algorithm 1.

:func:`slot_game` writes the paper's three players (``rsp``, ``evs``,
``puc``) as :class:`gnep.Player` objects over the stacked vector of
:mod:`ridecharge.slot.vector`, so that :func:`gnep.solve`,
:func:`gnep.verify` and the generic gaps apply; :func:`_gnep_run` runs
Algorithm 1 through :func:`gnep.solve` for ``solve_slot(...,
backend="gnep")``. The fast path of :mod:`ridecharge.slot.algorithm` is
tested against both.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from gnep.exceptions import InfeasibleError, InvalidInputError, SolverError
from ridecharge.assignment import assignment_matrix
from ridecharge.incentives import ev_best_response, puc_best_response
from ridecharge.slot.instance import SlotInstance, _kernel
from ridecharge.slot.vector import _pair_incidence, _slot_blocks, slot_unstack, slot_vector

if TYPE_CHECKING:
    import gnep

__all__ = ["puc_player", "slot_game"]


def slot_game(
    instance: SlotInstance, *, incentives: bool = True, ev_player: bool = True
) -> gnep.Game:
    """The slot's game as a :class:`gnep.Game` with players ``rsp``, ``evs``, ``puc``.

    Layout of ``z`` (feasible pairs only, row-major): ``rsp`` owns
    ``x = [x_R, x_C]``, ``evs`` owns ``y_R``, ``puc`` owns ``y_C``
    (:func:`slot_vector` / :func:`slot_unstack` convert).

    - ``rsp``: cost ``sum (c_ij - y_ij - M) x_ij``; set
      ``{x >= 0, row sums <= 1, column sums <= 1}`` (a
      :class:`gnep.Polyhedron`, one row per EV and per request); closed-form
      best response the lexicographic assignment
      (:func:`ridecharge.assignment.solve_assignment`).
    - ``evs``: cost ``sum (y_ij - w_ij)^2``; set the box ``[r_min, r_max]``;
      best response ``clip(w)``.
    - ``puc``: cost ``sum_s (L_s - rho_s)^2``; set
      ``{l_min <= y <= l_max, b_min,s <= rho_s(x, y) <= b_max,s}`` with
      ``rho_s = sum x_ij y_ij`` (a :class:`gnep.Polyhedron` whose matrix
      depends on ``z``: the game is a GNEP); best response the canonical
      minimiser (:func:`ridecharge.incentives.puc_best_response`, valid for
      fractional ``x`` too).

    Every player also has its gradient and a cvxpy cost, so the generic
    best responses of :mod:`gnep` apply, and is marked ``convex=True``: each
    cost is convex in the player's own block over a convex set given the
    others (linear, a sum of squares, and a convex quadratic in ``y_C`` for
    fixed ``x`` over a polyhedron). A player without variables (no
    feasible ride pair: no ``evs``; no feasible charge pair: no ``puc``) is
    left out; with ``ev_player=False`` there is no ``evs`` (``y_R = 0``) and
    with ``incentives=False`` only ``rsp`` plays (``y = 0``).

    Parameters
    ----------
    instance : SlotInstance
    incentives, ev_player : bool
        As in :func:`solve_slot`.

    Returns
    -------
    gnep.Game

    Raises
    ------
    InvalidInputError
        If the slot has no feasible pair (no player has a variable).

    Examples
    --------
    >>> inst = random_slot_instance(0, n_evs=10, n_rides=2, n_charges=2, charge_density=0.5)
    >>> game = slot_game(inst)
    >>> game.names
    ('rsp', 'evs', 'puc')
    """
    import cvxpy as cp

    import gnep

    blocks = _slot_blocks(instance, incentives, ev_player)
    m, p, q = instance.n_evs, instance.n_rides, instance.n_charges
    rr, rj = instance.ride_pairs
    cr, cj = instance.charge_pairs
    n_r, n_c = rr.size, cr.size
    n_x = n_r + n_c
    if n_x == 0:
        raise InvalidInputError(
            "instance: no feasible pair, so no player has a variable; nothing to play "
            "(solve_slot handles this case directly)"
        )
    sx, syr, syc = blocks["x"], blocks["yr"], blocks["yc"]
    if syr is not None and n_r == 0:
        syr = None
    if syc is not None and n_c == 0:
        syc = None
    big_m = instance.big_m
    evs = np.concatenate([rr, cr])
    requests = np.concatenate([rj, cj + p])
    base_cost = np.concatenate([instance.ride_cost[rr, rj], instance.charge_cost[cr, cj]])
    w = instance.ride_fixed_incentive[rr, rj]
    station = instance.charge_station[cj]
    L = instance.loss_target
    kernel = _kernel(instance)

    def incentives_of(z: np.ndarray) -> np.ndarray:
        y = np.zeros(n_x)
        if syr is not None:
            y[:n_r] = z[syr]
        if syc is not None:
            y[n_r:] = z[syc]
        return y

    # -- rsp ---------------------------------------------------------------
    def rsp_cost(z: np.ndarray) -> float:
        return float((base_cost - incentives_of(z) - big_m) @ z[sx])

    def rsp_grad(z: np.ndarray) -> np.ndarray:
        return base_cost - incentives_of(z) - big_m

    def rsp_response(z: np.ndarray) -> np.ndarray:
        y = np.zeros((m, p + q))
        y[evs, requests] = incentives_of(z)
        request_ev = kernel.assign(y[:, :p], y[:, p:])
        return assignment_matrix(request_ev, m)[evs, requests]

    def rsp_cvxpy(var: Any, z: np.ndarray) -> Any:
        return (base_cost - incentives_of(z) - big_m) @ var

    incidence = _pair_incidence(m, p + q, evs, requests).toarray()
    used = incidence.any(axis=1)
    incidence = incidence[used]
    players = [
        gnep.Player(
            "rsp",
            n_x,
            rsp_cost,
            gnep.Polyhedron(incidence, np.ones(incidence.shape[0]), lower=0.0, upper=1.0),
            grad=rsp_grad,
            best_response=rsp_response,
            cvxpy_cost=rsp_cvxpy,
            # linear in x over a polyhedron (the LP relaxation, exact: SPEC)
            convex=True,
        )
    ]

    # -- evs ---------------------------------------------------------------
    if syr is not None:
        r_lo, r_hi = instance.ride_bounds
        ev_target = ev_best_response(w, r_lo, r_hi)

        def ev_cost(z: np.ndarray) -> float:
            d = z[syr] - w
            return float(d @ d)

        players.append(
            gnep.Player(
                "evs",
                n_r,
                ev_cost,
                gnep.Box(np.full(n_r, r_lo), np.full(n_r, r_hi)),
                grad=lambda z: 2.0 * (z[syr] - w),
                best_response=lambda z: ev_target.copy(),
                cvxpy_cost=lambda var, z: cp.sum_squares(var - w),
                # a sum of squares of y_R - w over a box
                convex=True,
            )
        )

    # -- puc ---------------------------------------------------------------
    if syc is not None:
        x_index = np.arange(sx.start + n_r, sx.stop)
        players.append(puc_player(
            x_index, syc, station, L, instance.rho_min, instance.rho_max,
            instance.charge_bounds, (m, q), cr, cj, instance.charge_station))
    return gnep.Game(players, name=f"slot(m={m}, p={p}, q={q})")


def puc_player(
    x_index: np.ndarray,
    y_block: slice,
    station: np.ndarray,
    loss_target: np.ndarray,
    rho_min: np.ndarray,
    rho_max: np.ndarray,
    charge_bounds: tuple[float, float],
    shape: tuple[int, int],
    rows: np.ndarray,
    cols: np.ndarray,
    charge_station: np.ndarray,
) -> gnep.Player:
    """The PUC as a :class:`gnep.Player` over the charge pairs of a stacked vector.

    Shared by :func:`slot_game` (one fleet) and
    :func:`ridecharge.compete.compete_game` (the pairs of every operator's
    fleet, stacked): cost ``sum_s (L_s - rho_s)^2`` with ``rho_s = sum x y``
    over the pairs at ``s``, set ``{l_min <= y <= l_max, b_min,s <= rho_s <=
    b_max,s}`` (a :class:`gnep.Polyhedron` whose matrix depends on ``x``),
    best response the canonical minimiser on the dense assignment.

    Parameters
    ----------
    x_index : ndarray of int, shape (n_c,)
        Position in ``z`` of each charge pair's assignment ``x_ij``.
    y_block : slice
        The PUC's block of ``z`` (one incentive ``y_ij`` [USD] per charge pair).
    station : ndarray of int, shape (n_c,)
        Station of each charge pair.
    loss_target, rho_min, rho_max : ndarray, shape (S,)
        ``L_s`` and the bounds on ``rho_s`` [USD].
    charge_bounds : (float, float)
        ``(l_min, l_max)`` [USD].
    shape : (int, int)
        Shape of the dense assignment the best response reads (EV rows, charge columns).
    rows, cols : ndarray of int, shape (n_c,)
        Row and charge column of each pair in that dense assignment.
    charge_station : ndarray of int, shape (shape[1],)
        Station of each charge column.

    Returns
    -------
    gnep.Player
        Named ``"puc"``, with gradient, best response and cvxpy cost, ``convex=True``.
    """
    import cvxpy as cp
    import scipy.sparse as sp

    import gnep

    n_c = x_index.size
    l_lo, l_hi = charge_bounds
    L = loss_target
    G = np.zeros((L.size, n_c))
    G[station, np.arange(n_c)] = 1.0
    G_sparse = sp.csr_array(G)
    upper_rows = np.flatnonzero(np.isfinite(rho_max))
    lower_rows = np.flatnonzero(np.isfinite(rho_min))
    rhs = np.concatenate([rho_max[upper_rows], -rho_min[lower_rows]])

    def x_charge(z: np.ndarray) -> np.ndarray:
        return z[x_index]

    def rho_of(z: np.ndarray) -> np.ndarray:
        return G @ (x_charge(z) * z[y_block])

    def puc_cost(z: np.ndarray) -> float:
        d = L - rho_of(z)
        return float(d @ d)

    def puc_grad(z: np.ndarray) -> np.ndarray:
        return -2.0 * (L - rho_of(z))[station] * x_charge(z)

    def puc_matrix(z: np.ndarray) -> np.ndarray:
        A = G * x_charge(z)[None, :]
        return np.vstack([A[upper_rows], -A[lower_rows]])

    def puc_response(z: np.ndarray) -> np.ndarray:
        xc = np.zeros(shape)
        xc[rows, cols] = np.maximum(x_charge(z), 0.0)
        y = puc_best_response(xc, charge_station, L, rho_min, rho_max, l_lo, l_hi)
        return y[rows, cols]

    def puc_cvxpy(var: Any, z: np.ndarray) -> Any:
        return cp.sum_squares(L - G_sparse @ cp.multiply(x_charge(z), var))

    return gnep.Player(
        "puc",
        n_c,
        puc_cost,
        gnep.Polyhedron(puc_matrix, rhs, lower=np.full(n_c, l_lo), upper=np.full(n_c, l_hi)),
        grad=puc_grad,
        best_response=puc_response,
        cvxpy_cost=puc_cvxpy,
        # for fixed x, rho is linear in y_C, so sum_s (L_s - rho_s)^2 is a convex
        # quadratic, and the set (box and bounds on rho_s) a polyhedron
        convex=True,
    )


def _gnep_run(
    instance: SlotInstance,
    start: tuple[np.ndarray, np.ndarray, np.ndarray],
    method: str,
    maxiter: int,
    tol: float,
    incentives: bool,
    ev_player: bool,
    proximal: float,
    damping: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, int, str, int | None]:
    """Algorithm 1 as :func:`gnep.solve` on :func:`slot_game` (the generic backend).

    ``start`` is :func:`ridecharge.slot.slot_start`'s point. Returns the
    dispatched assignment (EV per request), the incentives, the number of
    sweeps, the status and the cycle length, for
    ``solve_slot(..., backend="gnep")``.

    Raises
    ------
    InfeasibleError
        If the PUC's set is empty at some iterate.
    SolverError
        If the generic solver fails or returns a fractional assignment.
    """
    import gnep

    game = slot_game(instance, incentives=incentives, ev_player=ev_player)
    names = game.names
    incentive_players = [name != "rsp" for name in names]
    result = gnep.solve(
        game,
        slot_vector(instance, *start, incentives=incentives, ev_player=ev_player),
        method,
        tol=max(tol, np.finfo(float).tiny),
        maxiter=maxiter,
        proximal=[proximal if flag else 0.0 for flag in incentive_players],
        damping=[damping if flag else 1.0 for flag in incentive_players],
        order=[names.index(n) for n in ("puc", "evs", "rsp") if n in names]
        if method == "gauss-seidel"
        else None,
        keep_history=False,
    )
    if result.status == "failed":
        error = InfeasibleError if "no feasible" in result.message else SolverError
        raise error(f"backend='gnep': {result.message}")
    x, y_ride, y_charge = slot_unstack(
        instance, result.z, incentives=incentives, ev_player=ev_player
    )
    if not np.all((x == 0.0) | (x == 1.0)):
        raise SolverError("backend='gnep': the iteration returned a fractional assignment")
    served = x.any(axis=0)
    request_ev = np.where(served, x.argmax(axis=0), -1).astype(np.intp)
    return request_ev, y_ride, y_charge, result.nit, result.status, result.cycle_length
