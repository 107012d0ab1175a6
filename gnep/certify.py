"""Per-player certificates for :func:`gnep.verify`: scales, certificate kinds, gain bounds.

A verdict "equilibrium" claims that no player can lower its cost by more
than ``eps_i`` by any feasible deviation. This module supplies, per player,
what such a claim rests on:

Scales (:func:`player_scales`), all derived from the player's own data:

* ``width_k`` of each own coordinate: ``upper_k - lower_k`` of its set when
  finite and positive, the bounds first tightened through a polyhedron's
  rows (:func:`implied_bounds`); otherwise the distance the best response
  moves the coordinate, when it moves it beyond round-off; otherwise, where
  the cost still slopes into an unbounded direction, the Newton step
  ``|g_k| / c_k`` (``c_k`` the curvature along the coordinate; see
  ``_newton_widths``); otherwise the largest of ``|z_k|`` and the
  finite bounds, and ``1`` only when all of these are 0 (the one place an
  absolute number enters; it is reported as ``width``);
* ``cost_range`` ``Delta_i``: the spread of the player's cost over points of
  its own box spanned by ``width`` around ``z_i`` (each coordinate moved to
  its two bounds, and the two corners), and at least the first-order
  variation ``sum_k |g_k| width_k``. For a polyhedron with rows, the points
  pulled back into the set along their directions (``_pulled_in``), and the
  set's own ``max - min`` of ``g^T v`` where smaller (``_range_within_rows``). The best response is *not* one of the
  points, so the gain never serves as its own scale;
* ``resolution``: ``16 eps`` times the largest cost magnitude met, the
  floating-point resolution of a cost difference.

``eps_i = tol * Delta_i + resolution_i`` [units of player i's cost]. Every
quantity scales with the player's cost and moves with its variables, so the
tests built on them are unchanged when a cost is multiplied by a positive
constant or shifted, or when a variable and its set are rescaled together.

Certificate kinds (:data:`CERTIFICATE_KINDS`, :func:`certificate_kind`):

* ``"global (convex)"``: a cost proven convex in the own variables (``Player.convex=True``, set by
  the user or by :func:`gnep.game_from_sympy` when the Hessian is constant
  and PSD, or a ``cvxpy_cost`` that cvxpy recognises as convex, DCP);
* ``"global (exact)"``: the global minimum is computed exactly, by
  enumerating the critical points of a polynomial cost of one own variable
  on an interval (:func:`gnep.symbolic.exact_best_response`), or given by the
  user as a closed-form best response (the user's claim; where the cost is
  not declared convex a seeded global search still looks for a better
  response on small boxes and polyhedra, and its answer must be feasible and
  no worse than the current block);
* ``"local only"``: anything else. A local best response proves nothing
  globally; :func:`global_search` looks for a better response with a seeded
  multistart, which can only yield evidence *against* an equilibrium.

Gain bound (:func:`convex_gain_bound`). For a cost convex in the own block
and any feasible ``v``, ``theta(w) >= theta(v) + g(v)^T (w - v)``, so the best
response value satisfies ``theta* >= theta(v) + min_{w in S} g(v)^T (w - v)``
and the gain ``theta(z) - theta*`` is at most
``theta(z) - theta(v) - min_{w in S} g(v)^T (w - v)``. The minimum is a
closed form over a box; over a polyhedron it is a linear program whose
*dual* objective at HiGHS's multipliers (clipped to the dual feasible
cone) is used, a valid lower bound whatever the primal accuracy. The bound
therefore rests on convexity and on the gradient, not on the best-response
solver. With finite-difference gradients it holds up to their error.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import cvxpy as cp
import numpy as np
import scipy.optimize

from gnep.exceptions import GNEPError, InvalidInputError
from gnep.search import block_cost, box_grid, polyhedron_search
from gnep.sets import Box, CvxpySet, Polyhedron

if TYPE_CHECKING:
    from gnep.game import Game

__all__ = [
    "CERTIFICATE_KINDS",
    "FACE_POINTS_MAX_SIZE",
    "PROPAGATION_PASSES",
    "ROUND_OFF_ULPS",
    "SEARCH_MAX_SIZE",
    "PlayerScales",
    "certificate_kind",
    "convex_gain_bound",
    "empty_at",
    "global_search",
    "implied_bounds",
    "parametric_magnitude",
    "player_scales",
    "relative_violation",
    "round_off",
]

#: Certificate kinds of a player's best response (see the module docstring).
CERTIFICATE_KINDS: tuple[str, ...] = ("global (convex)", "global (exact)", "local only")

#: Blocks up to this size get the 2 * size coordinate points in ``cost_range``;
#: larger ones only the corners and the first-order variation (cost evaluations add up).
FACE_POINTS_MAX_SIZE: int = 16

#: Largest block of a local-only player searched by :func:`global_search`.
SEARCH_MAX_SIZE: int = 4

_EPS = float(np.finfo(float).eps)

#: Units in the last place below which a computed difference is taken as round-off
#: (a precision floor, not a tolerance: it scales with the numbers involved).
ROUND_OFF_ULPS: float = 64.0


def round_off(magnitude: Any) -> Any:
    """The round-off level of numbers of this magnitude: ``ROUND_OFF_ULPS`` ulps [same units]."""
    return ROUND_OFF_ULPS * _EPS * magnitude


def parametric_magnitude(fset: Any, z: np.ndarray | None) -> float:
    """``max |z|`` when ``fset``'s data is computed from the others' variables, else 0.

    A parametric right-hand side ``b(z)`` carries the round-off of the numbers it is
    computed from (``9 - 4 - 5`` may read ``-1.8e-15``), the others' variables among them.
    """
    if z is None or not getattr(fset, "parametric", False):
        return 0.0
    return float(np.max(np.abs(z), initial=0.0))


@dataclass(frozen=True)
class PlayerScales:
    """One player's own scales at a point (see the module docstring).

    Attributes
    ----------
    width : numpy.ndarray
        Per own coordinate [units of that variable].
    cost_range : float
        ``Delta_i`` [units of the player's cost].
    resolution : float
        Floating-point resolution of a cost difference [units of cost].
    lower, upper : numpy.ndarray
        The own coordinates' bounds the widths come from (:func:`implied_bounds`
        at the point; infinite where the set states none) [units of each variable].
    gradient : numpy.ndarray or None
        The gradient the scales were computed with, when ``gradient_minimum`` was.
    gradient_minimum : float
        A lower bound on ``min_{v in S} gradient^T v`` (:func:`linear_minimum`),
        computed for the cost range of a row-cut set; NaN otherwise [units of cost].
        :func:`gnep.verify` reuses it in the gain bound at the current block.
    """

    width: np.ndarray
    cost_range: float
    resolution: float
    lower: np.ndarray
    upper: np.ndarray
    gradient: np.ndarray | None = None
    gradient_minimum: float = float("nan")

    @property
    def bounded(self) -> bool:
        """Whether every own coordinate has two finite bounds."""
        return bool(np.all(np.isfinite(self.lower) & np.isfinite(self.upper)))

    def epsilon(self, tol: float) -> float:
        """``tol * cost_range + resolution`` [units of the player's cost]."""
        return float(tol * self.cost_range + self.resolution)


def _bounds(fset: Any, size: int) -> tuple[np.ndarray, np.ndarray]:
    if isinstance(fset, Box | Polyhedron):
        return np.asarray(fset.lower, dtype=float), np.asarray(fset.upper, dtype=float)
    return np.full(size, -np.inf), np.full(size, np.inf)


#: Passes of bound propagation through a polyhedron's rows (:func:`implied_bounds`).
PROPAGATION_PASSES: int = 3


def implied_bounds(fset: Any, z: np.ndarray, size: int) -> tuple[np.ndarray, np.ndarray]:
    """Per-coordinate bounds of a set, tightened by its rows (outer bounds, never inner).

    For a :class:`~gnep.sets.Polyhedron` each row ``a^T v <= b`` (an equality
    counts as two) bounds ``v_k`` by ``(b - min sum_{j != k} a_j v_j) / a_k``
    over the current bounds of the others; a few passes of this propagation
    (as an LP presolve does) recover bounds that the set states only through
    rows: ``x <= 1`` written as a row beside a loose ``upper=1e8``, ``c <= x <=
    c + 1`` written as two rows, the simplex ``x >= 0, sum x = s``. Every set
    point satisfies the result (a slack of a few ulps covers round-off), so a
    width built on it is the set's own size, not the size of a loose box.
    A coordinate the rows pin to one value keeps its declared bounds. Other
    sets get their declared bounds (a :class:`~gnep.sets.CvxpySet` has none).
    An empty set at ``z`` leaves the bounds where the propagation found it
    empty (:func:`empty_at` tells).
    """
    return _propagate(fset, z, size)[:2]


def empty_at(fset: Any, z: np.ndarray, size: int) -> bool:
    """Whether the propagation of :func:`implied_bounds` proves the set empty at ``z``.

    The propagated bounds are outer bounds, so an interval they invert by more
    than its round-off (that of the rows' terms, of the declared width and, for a
    parametric ``b(z)``, of the others' variables it is computed from) holds no
    point: ``v <= 1 - 1.5`` with ``v >= 0`` (R2). Sets other than a
    :class:`~gnep.sets.Polyhedron`: False (not proven).
    """
    return _propagate(fset, z, size)[2]


def _propagate(fset: Any, z: np.ndarray, size: int) -> tuple[np.ndarray, np.ndarray, bool]:
    lo, up = _bounds(fset, size)
    lo, up = lo.astype(float).copy(), up.astype(float).copy()
    if isinstance(fset, CvxpySet):
        return (*_cvxpy_extent(fset, z, size), False)
    if not isinstance(fset, Polyhedron):
        return lo, up, False
    declared_lo, declared_up = lo.copy(), up.copy()
    d = fset.data(z if fset.parametric else None)
    mats = [d["A"], d["A_eq"], -d["A_eq"]]
    rhss = [d["b"], d["b_eq"], -d["b_eq"]]
    A = np.vstack([m for m in mats if m.shape[0]]) if any(m.shape[0] for m in mats) else None
    if A is None:
        return lo, up, False
    b = np.concatenate([np.asarray(r, dtype=float) for r, m in zip(rhss, mats, strict=True)
                        if m.shape[0]])
    # Per coordinate, the round-off a propagated bound carries: a set narrower than it is
    # a coordinate pinned by its rows, not a set of that size.
    noise = np.zeros(size)
    gap = np.zeros(size)
    for _ in range(PROPAGATION_PASSES):
        with np.errstate(invalid="ignore", over="ignore"):
            low_terms = np.where(A > 0, A * lo, np.where(A < 0, A * up, 0.0))
        infinite = ~np.isfinite(low_terms)
        n_inf = infinite.sum(axis=1, keepdims=True)
        finite_sum = np.where(infinite, 0.0, low_terms).sum(axis=1, keepdims=True)
        magnitude = np.where(infinite, 0.0, np.abs(low_terms)).sum(axis=1, keepdims=True)
        others_inf = n_inf - infinite
        rest = finite_sum - np.where(infinite, 0.0, low_terms)
        slack = round_off(magnitude + np.abs(b)[:, None])
        with np.errstate(divide="ignore", invalid="ignore"):
            limit = (b[:, None] - rest + slack) / A
        usable = (A != 0) & (others_inf == 0) & np.isfinite(limit)
        with np.errstate(divide="ignore", invalid="ignore"):
            row_noise = np.where(usable, 4.0 * slack / np.abs(A), 0.0)
        noise = np.maximum(noise, np.max(row_noise, axis=0, initial=0.0))
        new_up = np.min(np.where(usable & (A > 0), limit, np.inf), axis=0)
        new_lo = np.max(np.where(usable & (A < 0), limit, -np.inf), axis=0)
        tighter_up, tighter_lo = np.minimum(up, new_up), np.maximum(lo, new_lo)
        # An empty set at z (an infeasible parametric point) leaves the bounds as they are.
        ok = tighter_lo <= tighter_up
        with np.errstate(invalid="ignore"):
            gap = np.maximum(gap, np.where(ok, 0.0, tighter_lo - tighter_up))
        lo, up = np.where(ok, tighter_lo, lo), np.where(ok, tighter_up, up)
    # A coordinate pinned by the rows at z (a binding coupling row of a GNEP leaves the
    # player no choice there) has no size of its own: its declared bounds stand.
    # Only a finite interval can be pinned (256 eps * inf read every half-line as pinned).
    # A parametric b(z) also carries the round-off of the others' variables it is computed
    # from, which the rows' data here do not show (R3: 1 - 0.7 - 0.3 = 5.6e-17 made a slice
    # [0, 5.6e-17] where 1 - (0.7 + 0.3) makes the point {0}): an extent below the
    # round-off of the declared width is no size either.
    with np.errstate(invalid="ignore"):
        floor = np.maximum(noise, 256.0 * _EPS * np.maximum(np.abs(lo), np.abs(up)))
        if fset.parametric:
            declared = declared_up - declared_lo
            floor = np.maximum(floor, np.where(np.isfinite(declared), round_off(declared), 0.0))
        pinned = np.isfinite(up - lo) & ((up - lo) <= floor)
        with np.errstate(divide="ignore"):
            column = np.max(np.abs(A), axis=0)
            others = np.where(column > 0.0, round_off(parametric_magnitude(fset, z)) / column,
                              0.0)
        empty = bool(np.any(gap > np.maximum(floor, others)))
    return np.where(pinned, declared_lo, lo), np.where(pinned, declared_up, up), empty


def _cvxpy_extent(fset: CvxpySet, z: np.ndarray, size: int) -> tuple[np.ndarray, np.ndarray]:
    """The extent of a small :class:`~gnep.sets.CvxpySet` along each coordinate.

    ``min`` and ``max`` of ``v_k`` over the set (``2 size`` conic programs,
    Clarabel), for sets of at most :data:`FACE_POINTS_MAX_SIZE` coordinates;
    infinite where a program is unbounded, fails, or the set is larger. A
    solver's optimum may sit inside the set by its tolerance; the extents are
    then slightly small, which makes the widths, and the tolerances built on
    them, slightly strict.
    """
    lo, up = np.full(size, -np.inf), np.full(size, np.inf)
    if size > FACE_POINTS_MAX_SIZE:
        return lo, up
    var = cp.Variable(size)
    constraints = fset.constraints(var, z)
    for j in range(size):
        for sense, out in ((cp.Minimize, lo), (cp.Maximize, up)):
            problem = cp.Problem(sense(var[j]), constraints)
            try:
                problem.solve(solver=cp.CLARABEL)
            except (cp.error.SolverError, ValueError, ArithmeticError):
                continue
            if problem.status == cp.OPTIMAL and problem.value is not None:
                out[j] = float(problem.value)
    return lo, up


def coordinate_widths(
    game: Game, k: int, z: np.ndarray, br: np.ndarray | None,
    bounds: tuple[np.ndarray, np.ndarray] | None = None,
) -> np.ndarray:
    """Width of each own coordinate of player ``k`` (see the module docstring).

    ``bounds``: the set's :func:`implied_bounds` at ``z`` when already computed.
    """
    p = game.players[k]
    lo, up = implied_bounds(p.feasible_set, z, p.size) if bounds is None else bounds
    with np.errstate(invalid="ignore"):
        width = up - lo
    zi = z[game.slices[k]]
    fallback = np.abs(zi)
    for b in (lo, up):
        fallback = np.maximum(fallback, np.where(np.isfinite(b), np.abs(b), 0.0))
    fallback = np.where(fallback > 0.0, fallback, 1.0)
    if br is not None and np.all(np.isfinite(br)):
        # Where the best response moves an unbounded coordinate, the move is the scale:
        # it follows the variable's units and not its origin (a timestamp, a shifted price).
        # A move at the round-off level of the numbers is no scale (a best response
        # returned as 0.75 - 3e-16 at z = 0.75 made a width of 3e-16, and every
        # relative test of the player noise).
        brv = np.asarray(br, dtype=float)
        move = np.abs(brv - zi)
        fallback = np.where(move > round_off(np.maximum(np.abs(zi), np.abs(brv))), move,
                            fallback)
    good = np.isfinite(width) & (width > 0.0)
    return np.where(good, width, fallback)


def _newton_widths(
    game: Game, k: int, z: np.ndarray, g: np.ndarray, width: np.ndarray, lo: np.ndarray,
    up: np.ndarray, br: np.ndarray, free: np.ndarray,
) -> np.ndarray:
    """Widths of unbounded coordinates the best response left where they were.

    The fallback ``|z_k|`` (or 1) follows the variable's origin, not its units: at
    ``z_k = 0`` a cost whose minimizer is ``1e-9`` away read as an equilibrium in one
    unit and not in another (F5). Where the cost still slopes into an unbounded
    direction, the Newton step ``|g_k| / c_k`` (``c_k`` the cost's curvature along the
    coordinate, a secant of the gradient) is a scale that moves with the variable's
    units and the cost's, and not with shifts. It is used only above the round-off of
    ``z_k`` (a gradient of round-off size at a computed minimizer gives no scale) and,
    for finite-difference gradients, when the decrease it predicts, ``g_k^2 / (2 c_k)``,
    stands above the cost's floating-point resolution.
    """
    sl = game.slices[k]
    zi = z[sl]
    out = width.copy()
    unmoved = np.abs(br - zi) <= round_off(np.maximum(np.abs(zi), np.abs(br)))
    descent = -np.sign(g)
    open_side = np.where(descent > 0, ~np.isfinite(up), ~np.isfinite(lo))
    candidates = np.flatnonzero(free & unmoved & (g != 0.0) & open_side
                                & ~(np.isfinite(lo) & np.isfinite(up)))
    if candidates.size == 0:
        return out
    from gnep.game import FD_STEP  # gnep.game imports this module's users: import late

    resolution = 16.0 * _EPS * abs(game.cost(k, z))
    for j in candidates:
        idx = sl.start + int(j)
        step = float(width[j])
        ok = False
        for h_frac in (FD_STEP, 0.5):
            h = h_frac * step
            zp = z.copy()
            zp[idx] += descent[j] * h
            if zp[idx] == z[idx]:
                break
            try:
                gp = game.gradient(k, zp)[j]
            except GNEPError:
                break
            curvature = (gp - g[j]) / (zp[idx] - z[idx])
            if not (np.isfinite(curvature) and curvature > 0.0):
                break
            step = abs(float(g[j])) / float(curvature)
            ok = True
        if not ok or not np.isfinite(step):
            continue
        gain = 0.5 * float(g[j]) ** 2 / float(curvature)
        # A finite-difference gradient is noise below the cost's resolution; the user's
        # gradient is not (checking it against the cost's resolution would tie the verdict
        # to an additive constant of the cost).
        exact = game.players[k].grad is not None
        if step > round_off(abs(zi[j]) + step) and (exact or gain > resolution):
            out[j] = step
    return out


def player_scales(
    game: Game, k: int, z: np.ndarray, gradient: np.ndarray, br: np.ndarray | None = None,
    free: np.ndarray | None = None,
) -> PlayerScales:
    """Player ``k``'s width, cost range and resolution at ``z`` (module docstring).

    Parameters
    ----------
    game : Game
    k : int
        Player index.
    z : numpy.ndarray
        Validated stacked vector.
    gradient : numpy.ndarray
        The player's gradient at ``z`` (own block).
    br : numpy.ndarray, optional
        A best response, used only for the width of unbounded coordinates.
    free : numpy.ndarray of bool, optional
        Mask of the block's coordinates that may move (held-fixed ones, see
        ``exclude`` in :func:`gnep.verify`, stay at ``z`` in the sample points).

    Returns
    -------
    PlayerScales

    Raises
    ------
    InvalidInputError
        The cost returns NaN/inf at one of the sample points.
    """
    p = game.players[k]
    sl = game.slices[k]
    lo, up = implied_bounds(p.feasible_set, z, p.size)
    width = coordinate_widths(game, k, z, br, (lo, up))
    zi = z[sl]
    move = np.ones(p.size, dtype=bool) if free is None else np.asarray(free, dtype=bool)
    if br is not None and np.all(np.isfinite(br)):
        width = _newton_widths(game, k, z, np.asarray(gradient, dtype=float), width, lo, up,
                               np.asarray(br, dtype=float), move)
    low = np.where(move, np.where(np.isfinite(lo), lo, zi - width), zi)
    high = np.where(move, np.where(np.isfinite(up), up, zi + width), zi)
    points = [zi, low, high]
    if p.size <= FACE_POINTS_MAX_SIZE:
        for j in np.flatnonzero(move):
            for bound in (low[j], high[j]):
                if bound != zi[j]:
                    v = zi.copy()
                    v[j] = bound
                    points.append(v)
    values_list, inside = [], []
    # A one-dimensional polyhedron is its implied interval (up to the outer round-off
    # slack): only a row-cut set of two coordinates or more has corners outside it.
    rows = (isinstance(p.feasible_set, Polyhedron) and p.size > 1
            and _has_rows(p.feasible_set, z))
    for v in points:
        try:
            values_list.append(game.cost(k, game.with_block(z, k, v)))
        except InvalidInputError:
            # A sample point outside a row-defined set (a corner of the implied box) may
            # lie where the cost is undefined; it has no say in the cost's range over the
            # set. Inside the set a non-finite cost is the user's error.
            if relative_violation(game, k, v, z, width) > 0.0:
                continue
            raise
    values = np.array(values_list)
    if rows:
        assert isinstance(p.feasible_set, Polyhedron)
        # The range over the set itself: each sample point pulled back from z_i toward it
        # to the set's boundary (its direction first projected onto the equalities' null
        # space), so that the points are the set's own, not corners of its implied box.
        for v in _pulled_in(p.feasible_set, z, zi, points[1:], lo, up):
            try:
                inside.append(game.cost(k, game.with_block(z, k, v)))
            except InvalidInputError:
                continue
        inside.append(float(game.cost(k, z)))
    first_order = float(np.sum(np.abs(gradient) * width))
    spread = float(np.max(values) - np.min(values))
    resolution = 16.0 * _EPS * float(np.max(np.abs(values)))
    delta = max(spread, first_order)
    g = np.asarray(gradient, dtype=float)
    g_min = float("nan")
    if rows:
        delta, g_min = _range_within_rows(
            game, k, z, g, width, np.array(inside), first_order, delta,
            bool(np.all(move)) and bool(np.all(np.isfinite(lo) & np.isfinite(up))))
    return PlayerScales(width=width, cost_range=delta, resolution=resolution, lower=lo, upper=up,
                        gradient=g.copy() if np.isfinite(g_min) else None, gradient_minimum=g_min)


def _pulled_in(
    fset: Polyhedron, z: np.ndarray, zi: np.ndarray, points: list[np.ndarray], lo: np.ndarray,
    up: np.ndarray,
) -> list[np.ndarray]:
    """Points ``z_i + t (P (v - z_i))`` of the set, ``t <= 1`` the largest the rows and bounds allow.

    ``P`` projects onto the null space of the equality rows (a least-squares solve
    with their Gram matrix). A point that cannot move (``t = 0``: a pinned slice, an
    infeasible ``z_i``) is left out.
    """
    d = fset.data(z if fset.parametric else None)
    A, b, A_eq = d["A"], np.asarray(d["b"], float), d["A_eq"]
    slack = np.maximum(b - A @ zi, 0.0) if A.shape[0] else np.zeros(0)
    gram = A_eq @ A_eq.T if A_eq.shape[0] else None
    out = []
    for v in points:
        step = np.asarray(v, float) - zi
        if gram is not None:
            step = step - A_eq.T @ np.linalg.lstsq(np.atleast_2d(gram), A_eq @ step,
                                                   rcond=None)[0]
        if not np.any(step):
            continue
        t = 1.0
        with np.errstate(divide="ignore", invalid="ignore"):
            if A.shape[0]:
                rate = A @ step
                t = min(t, float(np.min(np.where(rate > 0.0, slack / rate, np.inf),
                                        initial=np.inf)))
            to_up = np.where((step > 0.0) & np.isfinite(up), (up - zi) / step, np.inf)
            to_lo = np.where((step < 0.0) & np.isfinite(lo), (lo - zi) / step, np.inf)
        t = min(t, float(np.min(to_up)), float(np.min(to_lo)))
        if t > 0.0:
            out.append(zi + t * step)
    return out


def _range_within_rows(
    game: Game, k: int, z: np.ndarray, g: np.ndarray, width: np.ndarray, inside: np.ndarray,
    first_order: float, box_delta: float, lp: bool,
) -> tuple[float, float]:
    """``Delta_i`` of a set cut by rows: sample points of the set and its own first order.

    The sample points outside the rows (corners of the implied box) have no say in the
    cost's range over the set (R7: corners across a thin strip, where the cost is 1e8
    times its range over the strip, made eps 100): they are pulled back into the set
    (:func:`_pulled_in`), and ``inside`` holds the costs there; nor has the box in the first-order
    term, ``max - min`` of ``g^T v`` over the set (two LPs, each bound valid whatever the
    solver's accuracy). A set with no size of its own at ``z`` (a coordinate pinned by
    its rows, the slice a point) keeps the box's range, as its widths keep the declared
    bounds (:func:`implied_bounds`). Returns ``Delta_i`` and the lower bound on
    ``min g^T v`` (NaN if not computed).
    """
    low_g = float("nan")
    if lp:
        low_g, high_g = linear_minimum(game, k, g, z, width), -linear_minimum(game, k, -g, z, width)
        if np.isfinite(low_g) and np.isfinite(high_g):
            first_order = min(first_order, max(high_g - low_g, 0.0))
        low_g = low_g if np.isfinite(low_g) else float("nan")
    spread = float(np.max(inside) - np.min(inside)) if inside.size else 0.0
    delta = max(spread, first_order)
    return (delta if delta > round_off(box_delta) else box_delta), low_g


def _has_rows(fset: Polyhedron, z: np.ndarray) -> bool:
    d = fset.data(z if fset.parametric else None)
    return bool(d["A"].shape[0] or d["A_eq"].shape[0])


def relative_violation(game: Game, k: int, v: np.ndarray, z: np.ndarray, width: np.ndarray) -> float:
    """Violation of ``v in S_k(z)`` relative to the set's own size (dimensionless).

    A bound violation is divided by the coordinate's width; a row ``a^T v <= b``
    by ``sum_j |a_j| width_j``, the row's variation over the box of widths.
    A :class:`~gnep.sets.CvxpySet` has no such structure: its violation is
    divided by the largest width.
    """
    fset = game.players[k].feasible_set
    at = z if fset.parametric else None
    if not isinstance(fset, Box | Polyhedron):
        return float(fset.violation(v, at) / np.max(width))
    lo, up = _bounds(fset, v.size)
    with np.errstate(invalid="ignore", over="ignore"):
        parts = [0.0, float(np.max(np.maximum(lo - v, v - up) / width))]
    if isinstance(fset, Polyhedron):
        d = fset.data(at)
        # A row's residual carries the round-off of a^T v and of b(z); a parametric b is
        # computed from the others' variables, so its round-off scales with them too
        # (x2 <= 1 - x1 at x1 = 1 may read x2 <= 0 against x2 = 3e-16). Below that level a
        # violation cannot be told from zero; it is a precision floor, not a tolerance.
        others = parametric_magnitude(fset, z)
        for mat, rhs, eq in ((d["A"], d["b"], False), (d["A_eq"], d["b_eq"], True)):
            if mat.shape[0]:
                r = mat @ v - rhs
                if eq:
                    r = np.abs(r)
                r = r - round_off(np.abs(mat) @ np.abs(v) + np.abs(rhs) + others)
                scale = np.abs(mat) @ width
                scale = np.where(scale > 0.0, scale, 1.0)
                parts.append(float(np.max(r / scale)))
    return max(parts)


def _dcp_convex(game: Game, k: int, z: np.ndarray) -> bool:
    p = game.players[k]
    if p.cvxpy_cost is None:
        return False
    zro = z.copy()
    zro.setflags(write=False)
    try:
        expr = p.cvxpy_cost(cp.Variable(p.size), zro)
    except Exception:  # a builder that fails here fails in the best response too
        return False
    return isinstance(expr, cp.Expression) and expr.size == 1 and bool(expr.is_convex())


def certificate_kind(game: Game, k: int, z: np.ndarray) -> tuple[str, bool, str]:
    """Player ``k``'s certificate kind, whether its cost is known convex, and the basis.

    Returns
    -------
    kind : str
        One of :data:`CERTIFICATE_KINDS`.
    convex : bool
        True when the cost is known convex in the own block (the gain bound applies).
    basis : str
        What the kind rests on, for the report.
    """
    p = game.players[k]
    convex = p.convex is True
    basis = "convex=True" if convex else ""
    if not convex and p.convex is None and _dcp_convex(game, k, z):
        convex, basis = True, "DCP-convex cvxpy cost"
    if convex:
        return "global (convex)", True, basis
    if p.best_response is not None:
        # The user's claim of a global minimizer, not a proof of convexity.
        return "global (exact)", False, "closed-form best response (the user's claim)"
    exact = getattr(game, "exact_best_response", None)
    if exact is not None and exact(k, z, probe=True):
        return "global (exact)", False, "critical points of a polynomial enumerated"
    why = "known nonconvex (convex=False)" if p.convex is False else "convexity unknown"
    return "local only", False, why


def _box_min(r: np.ndarray, lo: np.ndarray, up: np.ndarray, fuzz: np.ndarray) -> float:
    """``min_{lo <= w <= up} r^T w``; ``|r_j| <= fuzz_j`` on an infinite side counts as 0."""
    total = 0.0
    for rj, lj, uj, fj in zip(r, lo, up, fuzz, strict=True):
        end = lj if rj > 0 else uj
        if not np.isfinite(end):
            if abs(rj) <= fj:
                continue
            return -np.inf
        total += rj * end
    return float(total)


def interval(fset: Polyhedron, z: np.ndarray | None) -> tuple[float, float] | None:
    """A one-dimensional polyhedron at ``z`` as ``(lo, hi)`` (exact divisions), or None if empty."""
    d = fset.data(z)
    lo, hi = float(fset.lower[0]), float(fset.upper[0])
    for a, b in zip(d["A"][:, 0], d["b"], strict=True):
        if a > 0:
            hi = min(hi, b / a)
        elif a < 0:
            lo = max(lo, b / a)
        elif b < 0:
            return None
    for a, b in zip(d["A_eq"][:, 0], d["b_eq"], strict=True):
        if a == 0:
            if b != 0:
                return None
            continue
        lo, hi = max(lo, b / a), min(hi, b / a)
    if lo <= hi:
        return lo, hi
    # A degenerate interval (an active coupling row) can come out inverted by round-off.
    # The right-hand side b(z) is computed from the others' variables, so its round-off
    # is relative to their magnitudes too: 9 - 4 - 5 may come out as -1.8e-15.
    if lo - hi <= round_off(max(abs(lo), abs(hi), parametric_magnitude(fset, z))):
        mid = 0.5 * (lo + hi)
        return mid, mid
    return None


def linear_minimum(
    game: Game, k: int, g: np.ndarray, z: np.ndarray, width: np.ndarray | None = None
) -> float:
    """A lower bound on ``min_{w in S_k(z)} g^T w`` (exact over a box; LP dual over a polyhedron).

    Over a polyhedron the LP is solved in units of the coordinates' widths,
    with its objective and rows normalized (HiGHS's tolerances are absolute),
    and the bound is the dual objective at HiGHS's multipliers clipped to the
    dual feasible cone, scaled back: valid whatever the primal accuracy.
    Returns ``-inf`` when no finite bound is available (unbounded direction, a
    set that is neither a box nor a polyhedron, or a failed LP).
    """
    fset = game.players[k].feasible_set
    lo, up = _bounds(fset, g.size)
    fuzz = 64 * _EPS * np.abs(g)
    if isinstance(fset, Box):
        return _box_min(g, lo, up, fuzz)
    if not isinstance(fset, Polyhedron):
        return -np.inf
    if fset.dim == 1:
        iv = interval(fset, z if fset.parametric else None)
        if iv is None:
            return -np.inf
        return _box_min(g, np.array([iv[0]]), np.array([iv[1]]), fuzz)
    w = np.ones(g.size) if width is None else np.asarray(width, dtype=float)
    d = fset.data(z if fset.parametric else None)
    gs = g * w
    s = float(np.max(np.abs(gs)))
    if s == 0.0:
        return 0.0
    c = gs / s
    lo_u, up_u = lo / w, up / w

    def rows(mat: np.ndarray, rhs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        m = mat * w
        norm = np.max(np.abs(m), axis=1) if m.shape[0] else np.zeros(0)
        norm = np.where(norm > 0.0, norm, 1.0)
        return m / norm[:, None], rhs / norm

    A, b = rows(d["A"], d["b"])
    Ae, be = rows(d["A_eq"], d["b_eq"])
    res = scipy.optimize.linprog(
        c,
        A_ub=A if A.shape[0] else None,
        b_ub=b if A.shape[0] else None,
        A_eq=Ae if Ae.shape[0] else None,
        b_eq=be if Ae.shape[0] else None,
        bounds=list(zip(np.where(np.isfinite(lo_u), lo_u, None),
                        np.where(np.isfinite(up_u), up_u, None), strict=True)),
        method="highs",
    )
    if res.status != 0:
        return -np.inf
    # Dual bound: for y >= 0 and any mu, min over the bounds of
    # (c + A^T y + A_eq^T mu)^T u - y^T b - mu^T b_eq is <= the LP value.
    y = np.clip(-res.ineqlin.marginals, 0.0, None) if A.shape[0] else np.zeros(0)
    mu = -res.eqlin.marginals if Ae.shape[0] else np.zeros(0)
    r = c.copy()
    magnitude = np.abs(c)
    if A.shape[0]:
        r += A.T @ y
        magnitude += np.abs(A.T) @ y
    if Ae.shape[0]:
        r += Ae.T @ mu
        magnitude += np.abs(Ae.T) @ np.abs(mu)
    value = _box_min(r, lo_u, up_u, 64 * _EPS * magnitude)
    if A.shape[0]:
        value -= float(y @ b)
    if Ae.shape[0]:
        value -= float(mu @ be)
    return s * value


def convex_gain_bound(
    game: Game, k: int, z: np.ndarray, cost_z: float, v: np.ndarray, grad_v: np.ndarray,
    width: np.ndarray | None = None, linear_min: float | None = None,
) -> float:
    """Upper bound on player ``k``'s deviation gain at ``z`` from a feasible ``v`` (convex cost).

    ``cost_k(z) - cost_k(v, z_-k) - min_{w in S_k(z)} grad_v^T (w - v)`` (module
    docstring); ``inf`` when the linear minimum has no finite bound. ``linear_min``:
    a lower bound on ``min_{w in S_k(z)} grad_v^T w`` already computed
    (:attr:`PlayerScales.gradient_minimum`), else :func:`linear_minimum` is called.
    """
    lin = linear_minimum(game, k, grad_v, z, width) if linear_min is None else linear_min
    if not np.isfinite(lin):
        return float("inf")
    cost_v = game.cost(k, game.with_block(z, k, v))
    return float(max(0.0, cost_z - cost_v - (lin - float(grad_v @ v))))


def global_search(
    game: Game, k: int, z: np.ndarray, rng: np.random.Generator, starts: int = 8,
    width: np.ndarray | None = None,
) -> tuple[np.ndarray, float] | None:
    """Seeded multistart for a better response on a bounded box or polyhedron.

    Box: a grid of the box (``9`` points per coordinate, at most
    ``SEARCH_MAX_SIZE`` coordinates) and ``starts`` random points are
    evaluated; L-BFGS-B is run from the best ``starts`` of them. Polyhedron:
    the same over its implied box at ``z``, keeping the points inside the set,
    with a hit-and-run walk over the set and SLSQP under its rows
    (:func:`gnep.search.polyhedron_search`). Returns the best point found and
    its cost, or None when no search runs: a set that is neither, a block
    larger than ``SEARCH_MAX_SIZE``, an empty set at ``z``, or an unbounded set
    without ``width``. With ``width`` (the player's coordinate widths [units of
    each variable]) an unbounded side is searched up to ``width`` from ``z``:
    a search near ``z``, where a finite-difference gradient can mislead, and
    still only evidence against. Only evidence *against* an equilibrium can
    come from it.
    """
    p = game.players[k]
    fset = p.feasible_set
    if p.size > SEARCH_MAX_SIZE or not isinstance(fset, Box | Polyhedron):
        return None
    zi = z[game.slices[k]]

    def finite(lo1: np.ndarray, up1: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
        if width is not None:
            lo1 = np.where(np.isfinite(lo1), lo1, zi - width)
            up1 = np.where(np.isfinite(up1), up1, zi + width)
        if not (np.all(np.isfinite(lo1)) and np.all(np.isfinite(up1))):
            return None
        return lo1, up1

    if isinstance(fset, Polyhedron):
        at = z if fset.parametric else None
        if fset.dim == 1 and fset.data(at)["A_eq"].shape[0] == 0:
            iv = interval(fset, at)
            if iv is None:
                return None
            box = finite(np.array([iv[0]]), np.array([iv[1]]))
        else:
            box = finite(*implied_bounds(fset, z, p.size))
        return None if box is None else polyhedron_search(game, k, z, rng, starts, *box)
    box = finite(np.asarray(fset.lower, float), np.asarray(fset.upper, float))
    if box is None:
        return None
    lo, up = box
    cand = np.vstack([box_grid(lo, up, 9), rng.uniform(lo, up, size=(starts, p.size))])
    fun = block_cost(game, k, z)
    values = np.array([fun(v) for v in cand])
    best = int(np.argmin(values))
    best_v, best_f = cand[best].copy(), float(values[best])
    span = np.where(up > lo, up - lo, 1.0)

    def unit_fun(u: np.ndarray) -> float:
        # Searched in units of the box (u in [0, 1]): L-BFGS-B's difference steps and
        # tolerances then do not depend on the variable's units.
        return fun(lo + u * span)

    for j in np.argsort(values)[:starts]:
        try:
            res = scipy.optimize.minimize(unit_fun, (cand[j] - lo) / span, method="L-BFGS-B",
                                          bounds=[(0.0, 1.0)] * p.size)
        except (GNEPError, ValueError, ArithmeticError):
            continue
        x = np.clip(lo + res.x * span, lo, up)
        fx = fun(x)
        if fx < best_f:
            best_v, best_f = x, fx
    return best_v, best_f
