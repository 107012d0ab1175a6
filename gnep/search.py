"""Seeded search for a better response over a small bounded polyhedron.

:func:`gnep.certify.global_search` challenges the certificates that rest on
something :func:`gnep.verify` cannot check (a local best response, a closed
form of a cost not declared convex, a convexity bound built on
finite-difference gradients). On a :class:`~gnep.sets.Box` it grids the box;
on a :class:`~gnep.sets.Polyhedron` it calls :func:`polyhedron_search` here:

1. the set's implied box at ``z`` (:func:`gnep.certify.implied_bounds`, or the
   exact interval of a one-dimensional set) is gridded, and the grid points
   *inside the set* are kept;
2. a hit-and-run walk from the current block adds points spread over the set
   (a thin set, a strip ``|x1 - x2| <= d``, holds few grid points; an equality
   row holds none);
3. SLSQP, in units of the implied box, is run under the rows from the best
   points, and each result is pulled back toward its start until it is inside
   the set.

Every point returned satisfies the set's rows and bounds as computed (no
round-off allowance on inequalities, :func:`inside`): it is evidence against
an equilibrium, and evidence must be a feasible deviation. Only evidence
*against* an equilibrium can come from here; finding nothing proves nothing.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np
import scipy.linalg
import scipy.optimize
import scipy.sparse

from gnep.exceptions import GNEPError
from gnep.sets import Polyhedron

if TYPE_CHECKING:
    from gnep.game import Game

__all__ = [
    "DESCENT_HALVINGS",
    "HIT_AND_RUN_POINTS",
    "block_cost",
    "box_grid",
    "descent_point",
    "inside",
    "is_feasible_deviation",
    "polyhedron_search",
]

#: Points of the hit-and-run walk over the set (per search).
HIT_AND_RUN_POINTS: int = 64
#: Halvings of the step along a descent direction in :func:`descent_point`.
DESCENT_HALVINGS: int = 12

_EPS = float(np.finfo(float).eps)


def box_grid(lower: np.ndarray, upper: np.ndarray, points: int) -> np.ndarray:
    """Every point of the regular grid with ``points`` values per coordinate of a box.

    Parameters
    ----------
    lower, upper : numpy.ndarray, shape (n,)
        Finite bounds of the box [units of each variable].
    points : int
        Grid points per coordinate (the ends included).

    Returns
    -------
    numpy.ndarray, shape (points**n, n)
    """
    axes = [np.linspace(lower[j], upper[j], points) for j in range(lower.size)]
    return np.stack([a.ravel() for a in np.meshgrid(*axes, indexing="ij")], axis=1)


def block_cost(game: Game, k: int, z: np.ndarray) -> Callable[[np.ndarray], float]:
    """Player ``k``'s cost as a function of its own block, the others fixed at ``z``.

    Parameters
    ----------
    game : Game
    k : int
        Player index.
    z : numpy.ndarray
        Validated stacked vector (copied: the function does not change it).

    Returns
    -------
    callable
        ``f(v) = cost_k(z with block k replaced by v)``.
    """
    sl = game.slices[k]
    work = z.copy()

    def fun(v: np.ndarray) -> float:
        work[sl] = v
        return game.cost(k, work)

    return fun


def _dense(a: object) -> np.ndarray:
    return np.asarray(a.toarray() if scipy.sparse.issparse(a) else a, dtype=float)  # type: ignore[attr-defined]


def inside(
    v: np.ndarray, A: np.ndarray, b: np.ndarray, A_eq: np.ndarray, b_eq: np.ndarray,
    lower: np.ndarray, upper: np.ndarray,
) -> np.ndarray:
    """Which rows of ``v`` (shape ``(m, n)``, or one point) lie in the polyhedron.

    Inequalities and bounds hold as computed (``A v <= b`` exactly); an equality
    within the round-off of its terms (``64`` ulps of ``|A_eq| |v| + |b_eq|``),
    since no computed point meets one exactly.
    """
    V = np.atleast_2d(v)
    ok = np.all((V >= lower) & (V <= upper), axis=1)
    if A.shape[0]:
        ok &= np.all(V @ A.T <= b, axis=1)
    if A_eq.shape[0]:
        floor = 64.0 * _EPS * (np.abs(V) @ np.abs(A_eq).T + np.abs(b_eq))
        ok &= np.all(np.abs(V @ A_eq.T - b_eq) <= floor, axis=1)
    return ok


def is_feasible_deviation(game: Game, k: int, v: np.ndarray, z: np.ndarray) -> bool:
    """Whether ``v`` lies in player ``k``'s set at ``z`` by the set's own data, as computed.

    Evidence against an equilibrium must be a feasible deviation: a point outside the
    set by a round-off allowance can gain by that allowance (R8: a face point at an
    implied bound plus its 64-ulp slack refuted an exact equilibrium). Box and
    :class:`~gnep.sets.Polyhedron`: :func:`inside`; other sets: their ``violation``
    is 0.
    """
    fset = game.players[k].feasible_set
    at = z if fset.parametric else None
    vv = np.asarray(v, dtype=float)
    if isinstance(fset, Polyhedron):
        d = fset.data(at)
        return bool(inside(vv, _dense(d["A"]), np.asarray(d["b"], float), _dense(d["A_eq"]),
                           np.asarray(d["b_eq"], float), fset.lower, fset.upper)[0])
    lower, upper = getattr(fset, "lower", None), getattr(fset, "upper", None)
    if lower is not None and upper is not None:
        return bool(np.all((vv >= lower) & (vv <= upper)))
    try:
        return float(fset.violation(vv, at)) <= 0.0
    except GNEPError:
        return False


def descent_point(
    game: Game, k: int, z: np.ndarray, cost_z: float, h: np.ndarray, resolution: float,
) -> tuple[np.ndarray, float] | None:
    """A point along ``h - z_k`` that lowers player ``k``'s cost beyond its resolution, or None.

    ``h`` is the natural map's point in the player's convex set, so the direction is
    feasible; steps ``1, 1/2, ...`` (:data:`DESCENT_HALVINGS` of them) are tried, and only
    points inside the set as computed (:func:`is_feasible_deviation`) count. It confirms
    a first-order residual built on a finite-difference gradient (at a kink of a
    nonsmooth cost a central difference has no descent direction behind it).

    Parameters
    ----------
    game : Game
    k : int
    z : numpy.ndarray
        Validated stacked vector.
    cost_z : float
        ``cost_k(z)`` [units of the player's cost].
    h : numpy.ndarray
        The natural map's point for the block [units of the variables].
    resolution : float
        Decreases up to this (plus 64 ulps of ``cost_z``) are round-off [units of cost].

    Returns
    -------
    (numpy.ndarray, float) or None
        The point and its cost.
    """
    zi = z[game.slices[k]]
    step = np.asarray(h, dtype=float) - zi
    floor = resolution + 64.0 * _EPS * abs(cost_z)
    t = 1.0
    for _ in range(DESCENT_HALVINGS):
        v = zi + t * step
        if is_feasible_deviation(game, k, v, z):
            try:
                value = game.cost(k, game.with_block(z, k, v))
            except GNEPError:
                value = float("nan")
            if value < cost_z - floor:
                return v, float(value)
        t *= 0.5
    return None


def _hit_and_run(
    x: np.ndarray, A: np.ndarray, b: np.ndarray, null: np.ndarray, lower: np.ndarray,
    upper: np.ndarray, span: np.ndarray, rng: np.random.Generator, count: int,
) -> list[np.ndarray]:
    """Points of a hit-and-run walk from ``x`` (directions in the null space of the equalities)."""
    out: list[np.ndarray] = []
    for _ in range(count):
        d = null @ rng.standard_normal(null.shape[1]) * span
        if not np.any(d):
            break
        t_lo, t_hi = -np.inf, np.inf
        # Rows a^T (x + t d) <= b and the bounds, as intervals of t.
        rows = [(A @ d, b - A @ x)] if A.shape[0] else []
        rows += [(d, upper - x), (-d, x - lower)]
        for a, s in rows:
            s = np.maximum(s, 0.0)
            with np.errstate(divide="ignore", invalid="ignore"):
                lim = s / a
            t_hi = min(t_hi, float(np.min(lim[a > 0], initial=np.inf)))
            t_lo = max(t_lo, float(np.max(lim[a < 0], initial=-np.inf)))
        if not (np.isfinite(t_lo) and np.isfinite(t_hi)) or t_hi <= t_lo:
            continue
        x = x + rng.uniform(t_lo, t_hi) * d
        out.append(x.copy())
    return out


def polyhedron_search(
    game: Game, k: int, z: np.ndarray, rng: np.random.Generator, starts: int,
    lower: np.ndarray, upper: np.ndarray, grid_points: int = 9,
) -> tuple[np.ndarray, float] | None:
    """Seeded search for a better response of player ``k`` over its polyhedron at ``z``.

    Parameters
    ----------
    game : Game
    k : int
        Player index; its set is a :class:`~gnep.sets.Polyhedron`.
    z : numpy.ndarray
        Validated stacked vector.
    rng : numpy.random.Generator
    starts : int
        Local refinements (SLSQP) from the best points found.
    lower, upper : numpy.ndarray
        Finite outer bounds of the set at ``z`` [units of each variable].
    grid_points : int, optional
        Grid points per coordinate of the box ``lower..upper``.

    Returns
    -------
    (numpy.ndarray, float) or None
        The best point found inside the set and its cost; None when no point
        of the set was met (an empty set at ``z``).
    """
    p = game.players[k]
    fset = p.feasible_set
    assert isinstance(fset, Polyhedron)
    d = fset.data(z if fset.parametric else None)
    A, b = _dense(d["A"]), np.asarray(d["b"], float)
    A_eq, b_eq = _dense(d["A_eq"]), np.asarray(d["b_eq"], float)
    lo = np.maximum(lower, fset.lower)
    up = np.minimum(upper, fset.upper)
    if np.any(lo > up):
        return None
    sl = game.slices[k]
    span = np.where(up > lo, up - lo, 1.0)
    grid = box_grid(lo, up, grid_points)
    cand = [grid[inside(grid, A, b, A_eq, b_eq, lo, up)]]
    zi = z[sl]
    if inside(zi, A, b, A_eq, b_eq, lo, up)[0]:
        null = (np.eye(p.size) if not A_eq.shape[0]
                else scipy.linalg.null_space(A_eq * span))
        walk = _hit_and_run(zi.copy(), A, b, null, lo, up, span, rng, HIT_AND_RUN_POINTS)
        pts = np.array(walk).reshape(-1, p.size)
        cand += [zi[None, :], pts[inside(pts, A, b, A_eq, b_eq, lo, up)]]
    points = np.vstack(cand)
    if points.shape[0] == 0:
        return None
    fun = block_cost(game, k, z)
    values = np.array([fun(v) for v in points])
    best = int(np.argmin(values))
    best_v, best_f = points[best].copy(), float(values[best])
    # SLSQP in units of the box, with each row normalized (its tolerances are absolute).
    cons = []
    for mat, rhs, kind in ((A, b, "ineq"), (A_eq, b_eq, "eq")):
        if mat.shape[0]:
            m = mat * span
            r = rhs - mat @ lo
            norm = np.max(np.abs(m), axis=1)
            norm = np.where(norm > 0.0, norm, 1.0)
            mu, ru = m / norm[:, None], r / norm
            cons.append({"type": kind, "fun": lambda u, mu=mu, ru=ru: ru - mu @ u,
                         "jac": lambda u, mu=mu: -mu})
    # The objective relative to the spread met (SLSQP's ftol is absolute): the search does
    # not change when the cost is scaled or shifted.
    spread = float(np.max(values) - np.min(values))
    scale = spread if spread > 0.0 else max(abs(best_f), 1.0)
    f0 = best_f
    for j in np.argsort(values)[:starts]:
        start = points[j]
        try:
            res = scipy.optimize.minimize(lambda u: (fun(lo + u * span) - f0) / scale,
                                          (start - lo) / span,
                                          method="SLSQP", bounds=[(0.0, 1.0)] * p.size,
                                          constraints=cons,
                                          options={"maxiter": 200, "ftol": 1e-15})
        except (GNEPError, ValueError, ArithmeticError):
            continue
        x = np.clip(lo + np.asarray(res.x, float) * span, lo, up)
        # Pulled back toward the (feasible) start until inside the set as computed.
        t = 1.0
        for _ in range(40):
            if inside(x, A, b, A_eq, b_eq, lo, up)[0]:
                break
            t *= 0.5
            x = start + t * (np.clip(lo + np.asarray(res.x, float) * span, lo, up) - start)
        else:
            continue
        fx = fun(x)
        if fx < best_f:
            best_v, best_f = x, fx
    return best_v, best_f
