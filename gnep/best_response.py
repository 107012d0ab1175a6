"""Generic best responses of one player, with every answer checked.

Player ``i``'s (proximal) best response to the others' variables in ``z`` is

    argmin_{v in S_i(z)}  cost_i(z with block i := v) + proximal/2 ||v - z_i||^2 .

Methods, in order of preference:

1. ``"closed-form"``: ``Player.best_response(z)`` (only when ``proximal == 0``;
   a closed form does not know about the proximal term).
2. ``"cvxpy-clarabel"`` / ``"cvxpy-osqp"``: when ``Player.cvxpy_cost`` is
   given, the convex problem is solved with Clarabel, and with OSQP only if
   Clarabel fails. The problem is built once per player and proximal weight
   and cached on the game (from its second use on): ``cvxpy_cost`` is called with a
   :class:`cvxpy.Parameter` standing for ``z`` (indexing, slicing and
   matrix products of ``z`` work on it), and if the problem is DPP (the
   set's data depending on ``z`` are Parameters too) and its cost agrees
   with the numeric builder's at two points, later calls only update the
   Parameters. A builder that needs numeric ``z`` (``float(z[0])``, numpy
   functions of ``z``) gets a fresh problem at every call, as before.
3. ``"scipy-slsqp"`` / ``"scipy-trust-constr"``: ``scipy.optimize.minimize``
   on ``cost`` and its gradient (``Player.grad`` or finite differences) with
   ``Bounds`` and ``LinearConstraint`` built from a :class:`~gnep.sets.Box` or
   :class:`~gnep.sets.Polyhedron`; trust-constr is the fallback when SLSQP
   fails. A :class:`~gnep.sets.CvxpySet` needs ``cvxpy_cost``.

A solver's status is never trusted alone: the answer must be finite, lie in
``S_i(z)`` (violation at most ``FEASIBILITY_TOL * max(|v|_inf, |z|_inf)``;
on a Box/Polyhedron it is then moved onto the set exactly), and not be worse
than a feasible current block by more than the solver's own gap tolerance.
An ``optimal_inaccurate`` cvxpy status is not an answer (the next solver is
tried). The reported cost is recomputed with the player's own ``cost``.

Accuracy. Interior-point answers are polished on a Box/Polyhedron: the
constraints active at the answer become equalities and the problem is solved
again (:func:`_polish`); scipy answers get Newton steps on the gradient over
the active set (:func:`_newton_polish`). Without this a degenerate optimum
(an active bound with a zero multiplier) is met only to about the square
root of the solver's tolerance, and SLSQP returns a start within about
``sqrt(eps)`` of the minimizer unchanged; a best-response iteration then
drifts or reports a fixed point that is not one. A polished candidate is
kept only if it is feasible and no worse than the solver's answer.

Errors name the player: an empty ``S_i(z)`` raises
:class:`~gnep.exceptions.InfeasibleError` (checked with a feasibility LP on
a Polyhedron when scipy fails), an unbounded problem
:class:`~gnep.exceptions.UnboundedError` at once (cvxpy's status, or a scipy
iterate growing beyond :data:`UNBOUNDED_GROWTH` times the player's scale),
any other failure :class:`~gnep.exceptions.SolverError`. scipy's and
cvxpy's warnings are caught and reported in the status or the error message.

This module does not import :mod:`gnep.game` (which imports it): it types
the game with the structural :class:`Game` protocol.
"""

from __future__ import annotations

import warnings
from collections import OrderedDict
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, Protocol

import cvxpy as cp
import numpy as np
import scipy.optimize

from .exceptions import (
    GNEPError,
    InfeasibleError,
    InvalidInputError,
    SolverError,
    UnboundedError,
)
from .sets import CLARABEL_OPTIONS, Box, Polyhedron, solve_cvxpy


class Game(Protocol):
    """What a best response needs of a :class:`gnep.Game` (structural type).

    A protocol rather than an import of :mod:`gnep.game`, which imports this
    module: the two modules would otherwise import each other.
    """

    @property
    def players(self) -> Sequence[Any]: ...

    @property
    def slices(self) -> Sequence[slice]: ...

    @property
    def _br_cache(self) -> OrderedDict[tuple[int, float], Any]: ...

    def cost(self, i: int | str, z: Any) -> float: ...

    def gradient(self, i: int | str, z: Any) -> np.ndarray: ...

    def with_block(self, z: Any, i: int | str, v: Any) -> np.ndarray: ...

__all__ = [
    "CACHE_SIZE",
    "FEASIBILITY_TOL",
    "OBJECTIVE_RTOL",
    "POLISH_SLACKS",
    "UNBOUNDED_GROWTH",
    "BestResponse",
    "compute_best_response",
    "scaled_cvxpy_best_response",
]

#: Relative feasibility tolerance for accepting a best response.
FEASIBILITY_TOL: float = 1e-7

#: A polished candidate may exceed the interior-point answer's objective by at
#: most this fraction of the two objective values' magnitudes (round-off).
OBJECTIVE_RTOL: float = 1e-12

#: Relative slack thresholds tried, in order, to guess the active constraints
#: when polishing an interior-point answer (fewest active constraints first).
POLISH_SLACKS: tuple[float, ...] = (1e-9, 1e-7, 1e-5)

#: A scipy best response whose iterate grows beyond this many times the
#: player's scale (current block, finite bound widths) is reported unbounded.
UNBOUNDED_GROWTH: float = 1e12


@dataclass(frozen=True)
class BestResponse:
    """A player's best response.

    Attributes
    ----------
    v : numpy.ndarray
        The minimizer (the player's block), read-only.
    cost : float
        The player's own cost at ``z`` with block ``i := v``, recomputed with
        ``Player.cost`` (without the proximal term).
    status : str
        Solver status (``"optimal"``, ``"optimal_inaccurate"``, scipy's
        message, or ``"closed-form"``).
    method : str
        ``"closed-form"``, ``"cvxpy-clarabel"``, ``"cvxpy-osqp"``,
        ``"scipy-slsqp"`` or ``"scipy-trust-constr"``.
    """

    v: np.ndarray
    cost: float
    status: str
    method: str

    def __post_init__(self) -> None:
        arr = np.array(self.v, dtype=float, copy=True)
        if arr.ndim != 1:
            raise ValueError(f"v must be 1-D; got shape {arr.shape}")
        arr.setflags(write=False)
        object.__setattr__(self, "v", arr)
        object.__setattr__(self, "cost", float(self.cost))


def _objective_value(game: Game, i: int, z: np.ndarray, v: np.ndarray, proximal: float) -> float:
    centre = z[game.slices[i]]
    return game.cost(i, game.with_block(z, i, v)) + 0.5 * proximal * float(np.sum((v - centre) ** 2))


def _accept(
    game: Game, i: int, z: np.ndarray, v: np.ndarray | None, proximal: float, method: str
) -> np.ndarray:
    """Check a candidate best response's shape and feasibility; return it or raise SolverError.

    On a Box/Polyhedron a point within the tolerance is moved onto the set
    exactly (a clip, or a polished projection), so that round-off does not
    accumulate over an iteration.
    """
    player = game.players[i]
    if v is None:
        raise SolverError(f"player {player.name!r}: {method} returned no point")
    vv = np.atleast_1d(np.asarray(v, dtype=float))
    if vv.shape != (player.size,):
        raise SolverError(
            f"player {player.name!r}: {method} returned shape {vv.shape}; expected ({player.size},)"
        )
    if not np.all(np.isfinite(vv)):
        raise SolverError(f"player {player.name!r}: {method} returned NaN/inf {vv.tolist()}")
    fset = player.feasible_set
    if isinstance(fset, Box | Polyhedron):
        vv = np.clip(vv, fset.lower, fset.upper)  # removes solver round-off at the bounds
    # The set's data at z (e.g. 9 - x2 - x3) carry the round-off of the others' values,
    # so the stacked z's magnitude belongs in this tolerance.
    scale = max(float(np.max(np.abs(vv))), float(np.max(np.abs(z), initial=0.0)))
    viol = fset.violation(vv, z)
    if viol > FEASIBILITY_TOL * scale:
        raise SolverError(
            f"player {player.name!r}: {method} returned a point violating S_i(z) by {viol:.3g}"
        )
    if viol > 0.0 and isinstance(fset, Polyhedron):
        try:
            vv = fset.project(vv, z)
        except (InfeasibleError, SolverError):
            pass  # empty or degenerate by round-off only: the point within tolerance stands
    return vv


def _no_worse_than_current(
    game: Game, i: int, z: np.ndarray, v: np.ndarray, proximal: float, method: str
) -> np.ndarray:
    """Return ``v`` unless a feasible current block beats it beyond the solver's promise.

    A solver promises an objective within its gap tolerance (absolute
    :data:`~gnep.sets.CLARABEL_OPTIONS` ``tol_gap_abs`` or relative
    ``tol_gap_rel``) of the minimum; a feasible current block that is better
    by more than that means the solver did not find the minimum
    (SolverError). The current block is never substituted for ``v``: an
    objective comparison resolves a point only to the square root of its
    accuracy, which would fake an exact fixed point.
    """
    player = game.players[i]
    fset = player.feasible_set
    current = z[game.slices[i]]
    if fset.violation(current, z) > 0.0:
        return v
    f_new = _objective_value(game, i, z, v, proximal)
    f_cur = _objective_value(game, i, z, current, proximal)
    promise = max(CLARABEL_OPTIONS["tol_gap_abs"],
                  CLARABEL_OPTIONS["tol_gap_rel"] * max(abs(f_cur), abs(f_new)))
    if f_new - f_cur <= promise:
        return v
    raise SolverError(
        f"player {player.name!r}: {method} returned a point with objective {f_new!r}, "
        f"worse than the current block's {f_cur!r} by more than the solver's tolerance; the "
        "solver did not find the minimum (is the cost convex in the player's own variables?)"
    )


def _closed_form(game: Game, i: int, z: np.ndarray) -> BestResponse:
    player = game.players[i]
    assert player.best_response is not None
    zro = z.copy()
    zro.setflags(write=False)
    raw = np.atleast_1d(np.asarray(player.best_response(zro), dtype=float))
    if raw.shape != (player.size,):
        raise InvalidInputError(
            f"player {player.name!r}: best_response returned shape {raw.shape}; "
            f"expected ({player.size},)"
        )
    if not np.all(np.isfinite(raw)):
        raise InvalidInputError(
            f"player {player.name!r}: best_response returned NaN or inf ({raw.tolist()}) at "
            f"z={z.tolist()}"
        )
    scale = max(1.0, float(np.max(np.abs(raw))))
    viol = player.feasible_set.violation(raw, z)
    if viol > FEASIBILITY_TOL * scale:
        raise SolverError(
            f"player {player.name!r}: closed-form best_response returned a point outside "
            f"S_i(z) (violation {viol:.3g}); fix the closed form"
        )
    cost = game.cost(i, game.with_block(z, i, raw))
    return BestResponse(raw, cost, "closed-form", "closed-form")


@dataclass
class _ParametrizedProblem:
    """A best-response problem of one player built once, with ``z`` as a cp.Parameter."""

    var: cp.Variable
    problem: cp.Problem
    update: Callable[[np.ndarray], None]


#: Most parametrized best-response problems a game keeps (least recently used dropped).
CACHE_SIZE: int = 64

#: Cache marker: the key was used once (its problem is parametrized on the second use).
_FIRST_USE = object()


def _scalar_cost(player_name: str, expr: object) -> cp.Expression:
    if not isinstance(expr, cp.Expression) or expr.size != 1:
        raise InvalidInputError(
            f"player {player_name!r}: cvxpy_cost must return a scalar cvxpy expression; "
            f"got {expr!r}"
        )
    return expr


def _numeric_problem(
    game: Game, i: int, z: np.ndarray, proximal: float
) -> tuple[cp.Variable, cp.Problem]:
    """The best-response problem with numeric data at ``z`` (built at every call)."""
    player = game.players[i]
    assert player.cvxpy_cost is not None
    var = cp.Variable(player.size)
    zro = z.copy()
    zro.setflags(write=False)
    expr = _scalar_cost(player.name, player.cvxpy_cost(var, zro))
    if proximal > 0.0:
        expr = expr + 0.5 * proximal * cp.sum_squares(var - z[game.slices[i]])
    problem = cp.Problem(cp.Minimize(expr), player.feasible_set.constraints(var, z))
    if not problem.is_dcp():
        raise InvalidInputError(
            f"player {player.name!r}: the cvxpy problem is not DCP (cvxpy_cost must be a convex "
            "expression of var and the constraints convex)"
        )
    return var, problem


def _parametrize(
    game: Game, i: int, z: np.ndarray, proximal: float
) -> _ParametrizedProblem | None:
    """Build player ``i``'s problem with ``z`` as a cp.Parameter, or None if impossible.

    Possible when ``cvxpy_cost`` accepts a :class:`cvxpy.Parameter` for ``z``
    (indexing, matrix products and the like) and the problem is DPP, and the
    feasible set is constant or offers parametrized constraints. The
    parametrized cost is checked against the numeric one at two points, so
    a builder that reads ``z`` differently as a Parameter is not cached.
    """
    player = game.players[i]
    assert player.cvxpy_cost is not None
    fset = player.feasible_set
    var = cp.Variable(player.size)
    zpar = cp.Parameter(z.shape[0])
    try:
        expr = player.cvxpy_cost(var, zpar)
    except Exception:  # the builder needs numeric z (numpy functions, float(), ...)
        return None
    if not isinstance(expr, cp.Expression) or expr.size != 1:
        return None
    if proximal > 0.0:
        expr = expr + 0.5 * proximal * cp.sum_squares(var - zpar[game.slices[i]])
    if fset.parametric:
        built = fset._parametrized_constraints(var, z)
        if built is None:
            return None
        cons, update_set = built
    else:
        cons, update_set = fset.constraints(var, None), None
    problem = cp.Problem(cp.Minimize(expr), cons)
    # cvxpy types is_dcp through compute_once as Callable[[T], R], dropping its dpp argument.
    if not problem.is_dcp(dpp=True):  # type: ignore[call-arg]
        return None
    # Same cost as the numeric builder? (Both evaluated at two points of R^size.)
    zpar.value = z
    num_var, num_problem = _numeric_problem(game, i, z, proximal)
    for point in (z[game.slices[i]], z[game.slices[i]] + 1.0):
        var.value = point
        num_var.value = point
        a, b = problem.objective.value, num_problem.objective.value
        if a is None or b is None or not np.isclose(a, b, rtol=1e-9, atol=1e-12):
            return None

    def update(zz: np.ndarray) -> None:
        zpar.value = zz
        if update_set is not None:
            update_set(zz)

    return _ParametrizedProblem(var, problem, update)


def _problem(game: Game, i: int, z: np.ndarray, proximal: float) -> tuple[cp.Variable, cp.Problem]:
    """Player ``i``'s problem at ``z``: the cached parametrized one when possible.

    The cache lives on the game, keyed by ``(player, proximal)``. The first
    call for a key builds a numeric problem; the second builds the
    parametrized one (or finds it impossible, which is remembered too, so a
    non-DPP builder costs one failed attempt, then plain rebuilds).
    """
    cache = game._br_cache
    key = (i, proximal)
    if key not in cache:
        # First use: a plain numeric problem (compiling a parametrized one costs a few
        # numeric builds, which a one-off best response would not recoup).
        cache[key] = _FIRST_USE
        if len(cache) > CACHE_SIZE:
            cache.popitem(last=False)
        return _numeric_problem(game, i, z, proximal)
    cache.move_to_end(key)
    cached = cache[key]
    if cached is _FIRST_USE:
        cached = cache[key] = _parametrize(game, i, z, proximal)
    if cached is None:
        return _numeric_problem(game, i, z, proximal)
    cached.update(z)
    return cached.var, cached.problem


def _cvxpy(game: Game, i: int, z: np.ndarray, proximal: float) -> BestResponse:
    player = game.players[i]
    var, problem = _problem(game, i, z, proximal)
    errors: list[str] = []
    what = f"best response of player {player.name!r}"
    for solver in ("CLARABEL", "OSQP"):
        try:
            tag = solve_cvxpy(problem, what, (solver,), accept_inaccurate=False)
            v = _accept(game, i, z, var.value, proximal, f"cvxpy-{solver.lower()}")
        except InfeasibleError as exc:
            raise InfeasibleError(_empty_message(game, i, z, exc)) from exc
        except SolverError as exc:
            if isinstance(exc, UnboundedError):
                raise
            errors.append(str(exc))
            continue
        v = _polish(game, i, z, v, proximal)
        try:
            v = _no_worse_than_current(game, i, z, v, proximal, f"cvxpy-{solver.lower()}")
        except SolverError as exc:
            errors.append(str(exc))
            continue
        cost = game.cost(i, game.with_block(z, i, v))
        return BestResponse(v, cost, tag.split(":", 1)[1], f"cvxpy-{solver.lower()}")
    raise SolverError("; ".join(errors))


def scaled_cvxpy_best_response(
    game: Game, i: int, z: np.ndarray, width: np.ndarray, cost_scale: float
) -> BestResponse | None:
    """Player ``i``'s cvxpy best response solved in its own scales, or None.

    The variable is ``v = z_i + width * u`` and the objective ``cvxpy_cost / cost_scale``:
    Clarabel's termination tolerances are absolute, and a player whose set and cost are
    tiny in their units (a disc of radius 1e-6, costs of 1e-12) otherwise gets a
    "solution" worse than its current block. Used by :func:`gnep.nikaido_isoda` (and so
    by :func:`gnep.verify`) when the plain best response failed or came back worse than
    staying put; the answer passes the same checks (feasibility, no worse than the
    current block). None when the player has no ``cvxpy_cost`` or the solve fails.

    Parameters
    ----------
    game : Game
    i : int
        Player index.
    z : numpy.ndarray
        Validated stacked vector.
    width : numpy.ndarray
        Positive scale of each own coordinate [units of the variables].
    cost_scale : float
        Positive scale of the cost [units of the cost].

    Returns
    -------
    BestResponse or None
    """
    player = game.players[i]
    if player.cvxpy_cost is None or not (cost_scale > 0.0 and np.isfinite(cost_scale)):
        return None
    w = np.asarray(width, dtype=float)
    if w.shape != (player.size,) or not np.all(np.isfinite(w) & (w > 0.0)):
        return None
    centre = z[game.slices[i]].copy()
    zro = z.copy()
    zro.setflags(write=False)
    u = cp.Variable(player.size)
    v_expr = centre + cp.multiply(w, u)
    try:
        expr = _scalar_cost(player.name, player.cvxpy_cost(v_expr, zro)) / cost_scale
        problem = cp.Problem(cp.Minimize(expr), player.feasible_set.constraints(v_expr, z))
        if not problem.is_dcp():
            return None
        tag = solve_cvxpy(problem, f"scaled best response of player {player.name!r}",
                          ("CLARABEL",), accept_inaccurate=False)
        if u.value is None:
            return None
        v = _accept(game, i, z, centre + w * np.asarray(u.value, dtype=float), 0.0,
                    "cvxpy-clarabel-scaled")
        v = _no_worse_than_current(game, i, z, v, 0.0, "cvxpy-clarabel-scaled")
    except (GNEPError, cp.error.SolverError, cp.error.DCPError, ValueError, ArithmeticError):
        return None
    return BestResponse(v, game.cost(i, game.with_block(z, i, v)), tag.split(":", 1)[1],
                        "cvxpy-clarabel-scaled")


def _empty_message(game: Game, i: int, z: np.ndarray, exc: Exception | str) -> str:
    player = game.players[i]
    others = [
        f"{p.name}={np.round(z[s], 6).tolist()}"
        for k, (p, s) in enumerate(zip(game.players, game.slices, strict=True))
        if k != i
    ]
    return (
        f"player {player.name!r}: its feasible set S_i(z) is empty at the current point "
        f"(others at {', '.join(others) or 'none'}); the others' variables leave it no "
        f"feasible choice ({exc})"
    )


def _polish(game: Game, i: int, z: np.ndarray, v: np.ndarray, proximal: float) -> np.ndarray:
    """Refine an interior-point answer on a Box/Polyhedron by fixing its active set.

    Interior-point solvers meet a degenerate optimum (an active constraint
    with a zero multiplier) only to about the square root of their tolerance,
    and a best-response iteration accumulates that error. Here the
    constraints with relative slack below a threshold are made equalities,
    the others dropped, and the (equality-constrained, hence well-posed)
    problem solved again. A candidate replaces ``v`` only if it is feasible
    and its objective is no worse than ``v``'s; the thresholds of
    :data:`POLISH_SLACKS` are tried from the fewest active constraints up:
    a feasible minimizer over a superset of the true active set's affine
    hull is a minimizer over the set.
    """
    player = game.players[i]
    fset = player.feasible_set
    if not isinstance(fset, Box | Polyhedron) or player.cvxpy_cost is None:
        return v
    lower, upper = np.asarray(fset.lower), np.asarray(fset.upper)
    if isinstance(fset, Polyhedron):
        d = fset.data(z)
        a, b, a_eq, b_eq = d["A"], d["b"], d["A_eq"], d["b_eq"]
    else:
        a, b = np.zeros((0, player.size)), np.zeros(0)
        a_eq, b_eq = np.zeros((0, player.size)), np.zeros(0)
    width = upper - lower
    # Only to propose active sets (each proposal is checked on the objective): the
    # magnitudes around, the stacked z included, since v itself may be tiny.
    scale = max(float(np.max(np.abs(v), initial=0.0)),
                float(np.max(np.abs(z), initial=0.0)),
                float(np.max(width[np.isfinite(width)], initial=0.0)))
    if scale == 0.0:
        return v
    row_scale = np.abs(a) @ np.full(player.size, scale) + np.abs(b)
    f_v = _objective_value(game, i, z, v, proximal)
    zro = z.copy()
    zro.setflags(write=False)
    for slack in POLISH_SLACKS:
        at_lower = np.isfinite(lower) & (v - lower <= slack * scale)
        at_upper = np.isfinite(upper) & (upper - v <= slack * scale) & ~at_lower
        rows = (b - a @ v) <= slack * row_scale
        x = cp.Variable(player.size)
        expr = player.cvxpy_cost(x, zro)
        if proximal > 0.0:
            expr = expr + 0.5 * proximal * cp.sum_squares(x - z[game.slices[i]])
        cons: list[cp.Constraint] = []
        if at_lower.any():
            cons.append(x[np.flatnonzero(at_lower)] == lower[at_lower])
        if at_upper.any():
            cons.append(x[np.flatnonzero(at_upper)] == upper[at_upper])
        if rows.any():
            cons.append(a[rows] @ x == b[rows])
        if a_eq.shape[0]:
            cons.append(a_eq @ x == b_eq)
        try:
            solve_cvxpy(cp.Problem(cp.Minimize(expr), cons),
                        f"polishing the best response of player {player.name!r}",
                        accept_inaccurate=False)
        except (SolverError, InfeasibleError):
            continue  # this active-set guess has no minimizer; try the next
        if x.value is None:
            continue
        cand = np.clip(np.asarray(x.value, dtype=float).reshape(player.size), lower, upper)
        if not np.all(np.isfinite(cand)):
            continue
        cand[at_lower] = lower[at_lower]
        cand[at_upper] = upper[at_upper]
        if fset.violation(cand, z) > 0.0:
            try:  # the equality rows hold to the solver's accuracy: land on the set exactly
                cand = fset.project(cand, z)
            except (SolverError, InfeasibleError):
                continue
        if fset.violation(cand, z) > 1e-12 * max(scale, float(np.max(row_scale, initial=0.0))):
            continue
        f_c = _objective_value(game, i, z, cand, proximal)
        if f_c <= f_v + OBJECTIVE_RTOL * (abs(f_v) + abs(f_c)):
            return cand
    return v


def _linear_data(game: Game, i: int, z: np.ndarray) -> tuple[
    scipy.optimize.Bounds, list[scipy.optimize.LinearConstraint], np.ndarray, np.ndarray
]:
    player = game.players[i]
    fset = player.feasible_set
    lower, upper = fset.lower, fset.upper  # a Box or Polyhedron, checked by the caller
    cons: list[scipy.optimize.LinearConstraint] = []
    if isinstance(fset, Polyhedron):
        d = fset.data(z)
        if d["A"].shape[0]:
            cons.append(scipy.optimize.LinearConstraint(d["A"], -np.inf, d["b"]))
        if d["A_eq"].shape[0]:
            cons.append(scipy.optimize.LinearConstraint(d["A_eq"], d["b_eq"], d["b_eq"]))
    return scipy.optimize.Bounds(lower, upper), cons, np.asarray(lower), np.asarray(upper)


def _active_data(fset: Box | Polyhedron, z: np.ndarray, size: int) -> tuple[np.ndarray, ...]:
    """``lower, upper, A, b, A_eq, b_eq`` of a Box or Polyhedron at ``z`` (0-row parts empty)."""
    lower, upper = np.asarray(fset.lower, dtype=float), np.asarray(fset.upper, dtype=float)
    if isinstance(fset, Polyhedron):
        d = fset.data(z)
        return lower, upper, d["A"], d["b"], d["A_eq"], d["b_eq"]
    empty = np.zeros((0, size))
    return lower, upper, empty, np.zeros(0), empty, np.zeros(0)


def _newton_polish(
    game: Game, i: int, z: np.ndarray, v: np.ndarray, proximal: float
) -> np.ndarray:
    """Refine a scipy answer with Newton steps on the KKT system of its active set.

    SLSQP stops on objective changes, and near a minimizer the objective is
    flat: it resolves the point only to about the square root of machine
    precision times its scale, and from a start that close it returns the
    start (a best response "stalled" at the current block). The gradient
    still resolves it: fix the active bounds, keep the active rows as
    equalities, and take Newton steps on ``grad = 0`` over the rest (the
    Hessian by central differences of ``Player.grad``). As in
    :func:`_polish`, a candidate is kept only if it is feasible and no worse
    than ``v``; the slack thresholds of :data:`POLISH_SLACKS` are tried in turn.
    """
    player = game.players[i]
    fset = player.feasible_set
    if player.grad is None or not isinstance(fset, Box | Polyhedron):
        return v  # differences of a finite-difference gradient are too noisy to help
    lower, upper, a, b, a_eq, b_eq = _active_data(fset, z, player.size)
    width = upper - lower
    scale = max(float(np.max(np.abs(v), initial=0.0)), float(np.max(np.abs(z), initial=0.0)),
                float(np.max(width[np.isfinite(width)], initial=0.0)))
    if scale == 0.0:
        return v
    row_scale = np.abs(a) @ np.full(player.size, scale) + np.abs(b)
    feas_tol = 1e-12 * max(scale, float(np.max(row_scale, initial=0.0)))
    centre = z[game.slices[i]]
    f_v = _objective_value(game, i, z, v, proximal)

    def grad(u: np.ndarray) -> np.ndarray:
        return game.gradient(i, game.with_block(z, i, u)) + proximal * (u - centre)

    for slack in POLISH_SLACKS:
        at_lower = np.isfinite(lower) & (v - lower <= slack * scale)
        at_upper = np.isfinite(upper) & (upper - v <= slack * scale) & ~at_lower
        free = np.flatnonzero(~(at_lower | at_upper))
        if free.size == 0:
            continue
        rows = (b - a @ v) <= slack * row_scale
        c_full = np.vstack([a[rows], a_eq])
        rhs = np.concatenate([b[rows], b_eq])
        u = v.copy()
        u[at_lower] = lower[at_lower]
        u[at_upper] = upper[at_upper]
        step_fd = 1e-5 * scale
        try:
            for _ in range(3):
                g = grad(u)
                hess = np.empty((free.size, free.size))
                for col, k in enumerate(free):
                    e = np.zeros(player.size)
                    e[k] = step_fd
                    hess[:, col] = (grad(u + e)[free] - grad(u - e)[free]) / (2 * step_fd)
                hess = 0.5 * (hess + hess.T)
                c = c_full[:, free]
                kkt = np.block([[hess, c.T], [c, np.zeros((c.shape[0], c.shape[0]))]])
                target = np.concatenate([-g[free], rhs - c_full @ u])
                d = np.linalg.lstsq(kkt, target, rcond=None)[0][: free.size]
                u[free] += d
                if np.max(np.abs(d), initial=0.0) <= 4 * np.finfo(float).eps * scale:
                    break
        except (InvalidInputError, np.linalg.LinAlgError):
            continue  # e.g. the cost is not finite beyond the answer
        u = np.clip(u, lower, upper)
        if not np.all(np.isfinite(u)) or fset.violation(u, z) > feas_tol:
            continue
        try:
            f_u = _objective_value(game, i, z, u, proximal)
        except InvalidInputError:
            continue
        if f_u <= f_v + OBJECTIVE_RTOL * (abs(f_u) + abs(f_v)):
            return u
    return v


class _Runaway(Exception):
    """Raised inside the scipy objective when the iterate runs off (an unbounded problem)."""


def _scipy(game: Game, i: int, z: np.ndarray, proximal: float) -> BestResponse:
    player = game.players[i]
    if not isinstance(player.feasible_set, Box | Polyhedron):
        raise InvalidInputError(
            f"player {player.name!r}: no generic best response for a "
            f"{type(player.feasible_set).__name__} without cvxpy_cost; give the player a "
            "cvxpy_cost (or a closed-form best_response, or use a Box/Polyhedron set)"
        )
    bounds, cons, lower, upper = _linear_data(game, i, z)
    sl = game.slices[i]
    centre = z[sl].copy()
    work = z.copy()
    width = upper - lower
    reference = max(float(np.max(np.abs(centre), initial=0.0)),
                    float(np.max(width[np.isfinite(width)], initial=0.0)))

    def guard(v: np.ndarray) -> None:
        nonlocal reference
        size = float(np.max(np.abs(v), initial=0.0))
        if reference == 0.0:
            reference = size  # the player's first nonzero trial point sets its scale
        elif size > UNBOUNDED_GROWTH * reference:
            raise _Runaway(size)

    def fun(v: np.ndarray) -> float:
        guard(v)
        work[sl] = v
        return game.cost(i, work) + 0.5 * proximal * float(np.sum((v - centre) ** 2))

    def jac(v: np.ndarray) -> np.ndarray:
        work[sl] = v
        return game.gradient(i, work) + proximal * (v - centre)

    x0 = np.clip(centre, lower, upper)
    errors: list[str] = []
    attempts: tuple[tuple[str, dict[str, float]], ...] = (
        ("SLSQP", {"ftol": 1e-12, "maxiter": 1000}),
        ("trust-constr", {"gtol": 1e-10, "xtol": 1e-12, "maxiter": 5000}),
    )
    for method, options in attempts:
        tag = f"scipy-{method.lower()}"
        with warnings.catch_warnings(record=True) as caught:
            # scipy's warnings become part of the status or the error message
            warnings.simplefilter("always")
            try:
                res = scipy.optimize.minimize(
                    fun, x0, jac=jac, method=method, bounds=bounds,
                    constraints=cons, options=options,
                )
            except _Runaway as exc:
                raise UnboundedError(
                    f"player {player.name!r}: the best response is unbounded: {tag} drove "
                    f"||v||_inf to {exc.args[0]:.3g}, {UNBOUNDED_GROWTH:.0e} times the player's "
                    "scale, with the cost still falling; bound the player's variables or check "
                    "the sign of its cost"
                ) from None
            except GNEPError:
                raise
            except (ValueError, ArithmeticError, np.linalg.LinAlgError) as exc:
                errors.append(f"{tag}: {type(exc).__name__}: {exc}")
                continue
        notes = sorted({str(w.message) for w in caught})
        if method == "SLSQP" and not res.success:
            errors.append(f"{tag}: {res.message}")
            continue
        try:
            v = _accept(game, i, z, res.x, proximal, tag)
            v = _newton_polish(game, i, z, v, proximal)
            v = _no_worse_than_current(game, i, z, v, proximal, tag)
        except SolverError as exc:
            errors.append(str(exc) + (f" (warnings: {'; '.join(notes)})" if notes else ""))
            continue
        cost = game.cost(i, game.with_block(z, i, v))
        status = str(res.message) + (f" (warnings: {'; '.join(notes)})" if notes else "")
        return BestResponse(v, cost, status, tag)
    if isinstance(player.feasible_set, Polyhedron) and _is_empty(bounds, cons):
        raise InfeasibleError(_empty_message(game, i, z, "a feasibility LP (HiGHS) has no point"))
    raise SolverError(f"best response of player {player.name!r} failed: " + "; ".join(errors))


def _is_empty(
    bounds: scipy.optimize.Bounds, cons: list[scipy.optimize.LinearConstraint]
) -> bool:
    """Whether the polyhedron of ``bounds`` and ``cons`` is empty (phase-one LP, HiGHS)."""
    n = np.asarray(bounds.lb).shape[0]
    res = scipy.optimize.milp(np.zeros(n), bounds=bounds, constraints=cons or None)
    return bool(res.status == 2)


def compute_best_response(game: Game, i: int, z: np.ndarray, proximal: float = 0.0) -> BestResponse:
    """Best response of player ``i`` to ``z`` (see the module docstring for methods).

    Parameters
    ----------
    game : Game
    i : int
        Player index.
    z : numpy.ndarray, shape (n,)
        Validated stacked vector; block ``i`` is the proximal centre.
    proximal : float, optional
        Weight of ``proximal/2 ||v - z_i||^2`` (>= 0, finite).

    Returns
    -------
    BestResponse

    Raises
    ------
    InvalidInputError
        Bad ``proximal``; a callable returning a wrong shape or NaN/inf; a
        CvxpySet without ``cvxpy_cost``.
    InfeasibleError
        ``S_i(z)`` is empty.
    SolverError
        No method produced a checked answer.
    """
    prox = float(proximal)
    if not np.isfinite(prox) or prox < 0.0:
        raise InvalidInputError(f"proximal={proximal!r} must be finite and >= 0")
    player = game.players[i]
    if player.best_response is not None and prox == 0.0:
        return _closed_form(game, i, z)
    if player.cvxpy_cost is not None:
        return _cvxpy(game, i, z, prox)
    return _scipy(game, i, z, prox)
