"""Merit functions of a game: Fukushima's regularized gap and the Nikaido–Isoda gap.

Regularized gap (Fukushima, "Equivalent differentiable optimization problems
and descent methods for asymmetric variational inequality problems", Math.
Programming 53, 1992; for QVIs: Taji, Math. Programming 61, 1993; Kubota &
Fukushima, JOTA 144, 2010). With ``F`` the pseudo-gradient, ``S(z)`` the
product of the players' feasible sets and ``H`` symmetric positive definite::

    u(z) = max_{h in S(z)} <F(z), z - h> - 1/2 ||z - h||_H^2
    h(z) = proj_{S(z), H}(z - H^{-1} F(z))                       (the maximizer)

For ``z in S(z)``, ``u(z) >= 1/2 ||z - h(z)||_H^2 >= 0`` (take ``h = z``),
and ``u(z) = 0`` exactly when ``z`` solves the QVI, i.e. is a GNE of a game
whose costs are convex in the own variables.

Sign convention: the paper (Perotti et al., Theoretical Foundations) prints
``u(z) = -<F(z), h(z) - z> + 1/2 <h(z) - z, H (h(z) - z)>``. Fukushima's
definition, used here, has ``- 1/2``. Both are ``>= 0`` on ``S(z)`` and
vanish at the same points (both are zero iff ``h(z) = z``), but only
Fukushima's is the maximum of the regularized gap, hence the lower bound
``u >= 1/2 ||z - h||_H^2`` that ties it to the natural residual.

Nikaido–Isoda gap (Nikaido & Isoda, Pacific J. Math. 5, 1955; von Heusinger
& Kanzow, Comput. Optim. Appl. 43, 2009)::

    NI(z) = sum_i [ cost_i(z) - min_{v in S_i(z)} cost_i(v, z_-i) ]

Each term, player i's deviation gain, is computed with a proper constrained
best response (:meth:`gnep.Game.best_response`, never a penalty), then
re-checked: the best response's cost is recomputed with the player's own
cost function and its feasibility measured. ``NI(z) >= 0`` on ``S(z)`` and
``NI(z) = 0`` iff ``z`` is a (generalized) Nash equilibrium, whatever the
convexity, provided the best responses are global minimizers.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from gnep.best_response import scaled_cvxpy_best_response
from gnep.certify import PlayerScales, player_scales, relative_violation
from gnep.exceptions import GNEPError, InvalidInputError
from gnep.game import Game
from gnep.sets import as_metric
from gnep.vi import _project, free_mask

__all__ = [
    "BR_STATUSES",
    "MERIT_STATUSES",
    "MeritResult",
    "NIResult",
    "nikaido_isoda",
    "regularized_gap",
]

#: Values of :attr:`MeritResult.status`:
#: ``"ok"`` the value is a valid certificate (``z`` is in ``S(z)``);
#: ``"infeasible"`` ``z`` is not in ``S(z)`` (the value is computed but may be
#: negative and certifies nothing);
#: ``"failed"`` the projection failed (value and ``h`` are NaN).
MERIT_STATUSES: tuple[str, ...] = ("ok", "infeasible", "failed")

#: Values of :attr:`NIResult.statuses` (one per player):
#: ``"ok"`` a feasible best response, no worse than the current block;
#: ``"failed"`` the best-response computation raised (gain NaN);
#: ``"infeasible"`` the best response violates ``S_i(z)`` beyond tolerance;
#: ``"not optimal"`` the best response costs more than the current block
#: beyond tolerance (so it is not a minimizer; the gain is not trustworthy).
BR_STATUSES: tuple[str, ...] = ("ok", "failed", "infeasible", "not optimal")


def _readonly(a: Any) -> np.ndarray:
    out = np.array(a, dtype=float, copy=True)
    out.setflags(write=False)
    return out


@dataclass(frozen=True)
class MeritResult:
    """Value of the regularized gap function at a point.

    Attributes
    ----------
    value : float
        ``u(z)`` [units of cost]. Computed from the projection as returned,
        so it can be slightly negative (about the projection's accuracy) at
        an equilibrium; NaN if ``status == "failed"``.
    h : numpy.ndarray
        The maximizer ``h(z)`` (read-only; held-fixed coordinates equal ``z``).
    status : str
        One of :data:`MERIT_STATUSES`.
    message : str
        Explanation of a non-``"ok"`` status.
    natural_residual : float
        ``||z - h(z)||_2`` over the free coordinates [units of z]; with the
        identity metric this is the natural residual of the QVI.
    violation : float
        Largest violation of ``z in S(z)`` over the free coordinates.
    """

    value: float
    h: np.ndarray
    status: str
    message: str = ""
    natural_residual: float = float("nan")
    violation: float = 0.0

    def __post_init__(self) -> None:
        if self.status not in MERIT_STATUSES:
            raise InvalidInputError(f"status={self.status!r}; use one of {MERIT_STATUSES}")
        object.__setattr__(self, "value", float(self.value))
        object.__setattr__(self, "h", _readonly(self.h))


@dataclass(frozen=True)
class NIResult:
    """Nikaido–Isoda gap and each player's deviation gain.

    Attributes
    ----------
    value : float
        Sum of the (clipped) gains [units of cost]; NaN if a best response failed.
    gains : numpy.ndarray
        Per-player gain ``cost_i(z) - cost_i(br_i, z_-i)``; a tiny negative
        raw gain (within the tolerance) is clipped to 0; NaN where failed.
    costs : numpy.ndarray
        ``cost_i(z)``.
    best_response_costs : numpy.ndarray
        ``cost_i(br_i, z_-i)`` recomputed with the player's cost (NaN where failed).
    best_responses : tuple of numpy.ndarray
        The best responses (NaN blocks where failed).
    statuses : tuple of str
        One of :data:`BR_STATUSES` per player.
    raw_gains : numpy.ndarray
        Gains before clipping.
    violations : numpy.ndarray
        Feasibility violation of each best response in ``S_i(z)``, relative
        to the set's size.
    messages : tuple of str
        Per-player explanation (method used, or why it failed).
    tolerances : numpy.ndarray
        Per-player tolerance used for clipping and for "not optimal"
        [units of cost]: ``tol * Delta_i + resolution_i``.
    """

    value: float
    gains: np.ndarray
    costs: np.ndarray
    best_response_costs: np.ndarray
    best_responses: tuple[np.ndarray, ...]
    statuses: tuple[str, ...]
    raw_gains: np.ndarray = field(default_factory=lambda: np.zeros(0))
    violations: np.ndarray = field(default_factory=lambda: np.zeros(0))
    messages: tuple[str, ...] = ()
    tolerances: np.ndarray = field(default_factory=lambda: np.zeros(0))

    def __post_init__(self) -> None:
        for st in self.statuses:
            if st not in BR_STATUSES:
                raise InvalidInputError(f"statuses contains {st!r}; use one of {BR_STATUSES}")
        for name in ("gains", "costs", "best_response_costs", "raw_gains", "violations",
                     "tolerances"):
            object.__setattr__(self, name, _readonly(getattr(self, name)))
        object.__setattr__(
            self, "best_responses", tuple(_readonly(b) for b in self.best_responses)
        )
        object.__setattr__(self, "value", float(self.value))

    @property
    def ok(self) -> bool:
        """True if every best response checked out."""
        return all(st == "ok" for st in self.statuses)


def _check_tol(tol: float, name: str = "tol") -> float:
    try:
        val = float(tol)
    except (TypeError, ValueError):
        raise InvalidInputError(f"{name}={tol!r} must be a positive number") from None
    if not np.isfinite(val) or val <= 0:
        raise InvalidInputError(f"{name}={tol!r} must be a positive finite number")
    return val


def regularized_gap(
    game: Game,
    z: Any,
    H: Any | None = None,
    *,
    exclude: Any | None = None,
    feasibility_tol: float = 1e-7,
) -> MeritResult:
    """Fukushima's regularized gap function ``u(z)`` and its maximizer ``h(z)``.

    ``u(z) = max_{h in S(z)} <F(z), z - h> - 1/2 ||z - h||_H^2``, attained at
    ``h(z) = proj_{S(z), H}(z - H^{-1} F(z))``. See the module docstring for
    the paper's sign typo (``+ 1/2`` printed; Fukushima's ``- 1/2`` used).

    Parameters
    ----------
    game : Game
    z : array_like, shape (n,)
        Stacked vector of all players' variables.
    H : array_like, optional
        Symmetric positive definite metric: None (identity), positive
        weights ``(n,)`` or an ``(n, n)`` matrix.
    exclude : boolean mask of shape (n,) or integer indices, optional
        Coordinates removed from the variable vector: held fixed at ``z`` in
        the maximization and left out of every sum (their entries of ``F``
        may then be huge or even non-finite without harming the value). Use
        it for coordinates the game forbids anyway (e.g. infeasible
        assignment pairs carrying a big-M cost).
    feasibility_tol : float, optional
        Relative tolerance for ``z in S(z)``: violation ``<= feasibility_tol
        * max(1, ||z||_inf)``.

    Returns
    -------
    MeritResult

    Raises
    ------
    InvalidInputError
        Bad ``z``, ``H`` or ``exclude``; NaN/inf in a free coordinate of
        ``F(z)`` (the message names the player).

    Examples
    --------
    >>> import numpy as np
    >>> from gnep import Box, Game, Player
    >>> p = Player("a", 1, lambda z: (z[0] - 2.0) ** 2, Box(0.0, 1.0),
    ...            grad=lambda z: np.array([2 * (z[0] - 2.0)]))
    >>> regularized_gap(Game([p]), [1.0]).value    # the constrained minimum
    0.0
    >>> round(regularized_gap(Game([p]), [0.0]).value, 6)    # F = -4, h = 1
    3.5
    """
    if not isinstance(game, Game):
        raise InvalidInputError(f"game={game!r} must be a gnep.Game")
    zz = game.check_z(z)
    free = free_mask(game.n, exclude)
    ftol = _check_tol(feasibility_tol, "feasibility_tol")
    kind, data = as_metric(H, game.n)
    F = _free_gradient(game, zz, free)
    # w = z - H^{-1} F on the free coordinates; fixed ones stay at z.
    w = zz.copy()
    if kind == "identity":
        w[free] -= F[free]
    elif kind == "diag":
        assert data is not None
        w[free] -= F[free] / data[free]
    else:
        assert data is not None
        hf = data[np.ix_(free, free)]
        w[free] -= np.linalg.solve(hf, F[free])
    violation = _free_violation(game, zz, free)
    try:
        h = _project(game, w, zz, kind, data, free)
    except GNEPError as exc:
        nan = np.full(game.n, np.nan)
        return MeritResult(
            value=float("nan"),
            h=nan,
            status="failed",
            message=f"projection onto S(z) failed: {type(exc).__name__}: {exc}",
            violation=violation,
        )
    d = (zz - h)[free]
    if kind == "identity":
        quad = float(d @ d)
    elif kind == "diag":
        assert data is not None
        quad = float(d @ (data[free] * d))
    else:
        assert data is not None
        quad = float(d @ data[np.ix_(free, free)] @ d)
    value = float(F[free] @ d) - 0.5 * quad
    status, message = "ok", ""
    if violation > ftol * max(1.0, float(np.max(np.abs(zz), initial=0.0))):
        status = "infeasible"
        message = (
            f"z violates S(z) by {violation:.3g}; u(z) >= 0 and u = 0 at solutions hold only "
            "for z in S(z), so this value certifies nothing"
        )
    return MeritResult(
        value=value,
        h=h,
        status=status,
        message=message,
        natural_residual=float(np.linalg.norm(d)),
        violation=violation,
    )


def _free_gradient(game: Game, z: np.ndarray, free: np.ndarray) -> np.ndarray:
    """Pseudo-gradient with NaN/inf allowed only in held-fixed coordinates."""
    blocks = []
    for k, (p, sl) in enumerate(zip(game.players, game.slices, strict=True)):
        if not free[sl].any():
            blocks.append(np.zeros(p.size))
            continue
        if free[sl].all():
            blocks.append(game.gradient(k, z))
            continue
        g = np.atleast_1d(np.asarray(p.grad(_readonly(z)), dtype=float)) if p.grad else None
        if g is None:
            g = game.gradient(k, z)
        if g.shape != (p.size,):
            raise InvalidInputError(
                f"player {p.name!r}: grad returned shape {g.shape}; expected ({p.size},)"
            )
        if not np.all(np.isfinite(g[free[sl]])):
            raise InvalidInputError(
                f"player {p.name!r}: grad returned NaN or inf in a free coordinate at "
                f"z={z.tolist()}; the gradient must be finite (or exclude the coordinate)"
            )
        blocks.append(np.where(free[sl], g, 0.0))
    return np.concatenate(blocks)


def _free_violation(game: Game, z: np.ndarray, free: np.ndarray) -> float:
    """Violation of ``z_i in S_i(z)`` over the players that own a free coordinate."""
    worst = 0.0
    for p, sl in zip(game.players, game.slices, strict=True):
        if free[sl].any():
            s = p.feasible_set
            worst = max(worst, s.violation(z[sl], z if s.parametric else None))
    return float(worst)


def _judge(
    game: Game, k: int, zz: np.ndarray, v: np.ndarray, method: str, cost: float, tol_k: float,
    rel: float, scales_k: PlayerScales, viols: np.ndarray, br_costs: np.ndarray,
    raw: np.ndarray, gains: np.ndarray,
) -> tuple[str, str]:
    """Status and message of player ``k``'s best response ``v`` (fills the arrays' entry k)."""
    p = game.players[k]
    if v.shape != (p.size,) or not np.all(np.isfinite(v)):
        viols[k] = br_costs[k] = raw[k] = gains[k] = np.nan
        return "failed", f"best response is not a finite vector of size {p.size}: {v!r}"
    z_br = game.with_block(zz, k, v)
    viols[k] = relative_violation(game, k, v, zz, scales_k.width)
    br_costs[k] = game.cost(k, z_br)
    raw[k] = cost - br_costs[k]
    gains[k] = max(raw[k], 0.0) if raw[k] >= -tol_k else raw[k]
    if viols[k] > max(rel, 1e-7):
        return "infeasible", f"{method}: best response violates S_i(z) by {viols[k]:.3g}"
    if raw[k] < -tol_k:
        return "not optimal", f"{method}: best response costs {br_costs[k]!r} > current {cost!r}"
    return "ok", method


def nikaido_isoda(
    game: Game, z: Any, *, tol: float = 1e-9, scales: Sequence[PlayerScales] | None = None
) -> NIResult:
    """Nikaido–Isoda gap: the sum of the players' deviation gains at ``z``.

    For each player i: a best response ``br_i`` inside ``S_i(z)`` from
    :meth:`gnep.Game.best_response`; its cost is recomputed with the
    player's own cost (``cost_i(br_i, z_-i)``) and its feasibility measured.
    The gain is ``cost_i(z) - cost_i(br_i, z_-i)``.

    Parameters
    ----------
    game : Game
    z : array_like, shape (n,)
    tol : float, optional
        Relative tolerance; player i's is ``eps_i = tol * Delta_i +
        resolution_i`` [units of player i's cost], ``Delta_i`` the player's
        cost variation over its set (:func:`gnep.certify.player_scales`). A
        raw gain in ``[-eps_i, 0)`` is solver round-off and clipped to 0 (the
        raw value is kept in ``raw_gains``); a gain below ``-eps_i`` means the
        "best response" is worse than staying put, so it is not a minimizer:
        status ``"not optimal"``. A best response whose violation of
        ``S_i(z)``, relative to the set's size
        (:func:`gnep.certify.relative_violation`), exceeds ``max(tol, 1e-7)``
        gets status ``"infeasible"``. A player with a ``cvxpy_cost`` whose best
        response fails or gets one of these statuses is solved once more in its
        own scales (:func:`gnep.best_response.scaled_cvxpy_best_response`), and
        that answer is judged the same way.
    scales : sequence of PlayerScales, optional
        The players' scales at ``z`` if already computed (one per player).

    Returns
    -------
    NIResult

    Raises
    ------
    InvalidInputError
        Bad ``z`` or ``tol``; non-finite costs.
    """
    if not isinstance(game, Game):
        raise InvalidInputError(f"game={game!r} must be a gnep.Game")
    zz = game.check_z(z)
    rel = _check_tol(tol)
    m = len(game.players)
    costs = game.costs(zz)
    br_costs = np.full(m, np.nan)
    raw = np.full(m, np.nan)
    gains = np.full(m, np.nan)
    viols = np.full(m, np.nan)
    if scales is None:
        scales = [player_scales(game, k, zz, game.gradient(k, zz)) for k in range(m)]
    tols = np.array([sc.epsilon(rel) for sc in scales])
    statuses: list[str] = []
    messages: list[str] = []
    responses: list[np.ndarray] = []
    for k, p in enumerate(game.players):
        try:
            br: Any = game.best_response(k, zz)
            failure = ""
        except GNEPError as exc:
            br, failure = None, f"{type(exc).__name__}: {exc}"
        for attempt in range(2):
            if br is None:
                status, message, v = "failed", failure, np.full(p.size, np.nan)
            else:
                v = np.asarray(br.v, dtype=float)
                status, message = _judge(game, k, zz, v, br.method, costs[k], tols[k], rel,
                                         scales[k], viols, br_costs, raw, gains)
            if status == "ok" or attempt == 1 or p.cvxpy_cost is None:
                break
            # The plain cvxpy problem is in the player's units; Clarabel's absolute
            # tolerances fail tiny sets and costs. Once more in the player's own scales.
            retry = scaled_cvxpy_best_response(game, k, zz, scales[k].width,
                                               max(scales[k].cost_range, scales[k].resolution))
            if retry is None:
                break
            br = retry
        statuses.append(status)
        messages.append(message)
        responses.append(v)
    value = float(np.sum(gains)) if "failed" not in statuses else float("nan")
    return NIResult(
        value=value,
        gains=gains,
        costs=costs,
        best_response_costs=br_costs,
        best_responses=tuple(responses),
        statuses=tuple(statuses),
        raw_gains=raw,
        violations=viols,
        messages=tuple(messages),
        tolerances=tols,
    )
