"""Players and games: stacking variables, costs, the pseudo-gradient F(z).

A game with N players stacks the players' variables into one vector
``z = (z_1, ..., z_N)`` of length ``n = sum_i size_i``. Every callable of a
player (cost, gradient, closed-form best response, cvxpy cost) receives the
**full** stacked vector ``z`` (own block included), so the library never
has to know how a player's cost depends on the others.

Player ``i`` solves ``min_{v in S_i(z)} cost_i(z with block i := v)``. When
some ``S_i`` depends on ``z`` (a parametric set) the game is a generalized
Nash equilibrium problem (GNEP).

The pseudo-gradient is ``F(z) = (grad_{z_1} cost_1(z), ..., grad_{z_N} cost_N(z))``.
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import cvxpy as cp
import numpy as np

from .best_response import BestResponse, compute_best_response
from .exceptions import InvalidInputError
from .sets import ConvexSet, as_metric, solve_cvxpy

__all__ = ["FD_STEP", "Game", "Player"]

#: Relative step of the central finite differences used when a player has no
#: ``grad``: ``h_k = FD_STEP * s_k`` with ``FD_STEP = eps**(1/3)`` (about 6e-6),
#: which balances truncation O(h^2) and rounding O(eps/h) errors, and ``s_k``
#: the coordinate's own scale: the width of its bounds when finite and
#: positive, else ``max(|z_k|, finite |bounds|)``, else 1.
FD_STEP: float = float(np.finfo(float).eps ** (1.0 / 3.0))

#: A finite difference is trusted only when the cost difference is at least
#: ``FD_MIN_ULPS`` units in the last place of the costs it comes from; else
#: the step grows by ``FD_GROWTH``, at most ``FD_RETRIES`` times (a cost that stays
#: flat over all of them is taken as flat: gradient 0).
FD_MIN_ULPS: float = 64.0
FD_GROWTH: float = 1024.0
FD_RETRIES: int = 2
_EPS: float = float(np.finfo(float).eps)


@dataclass(frozen=True)
class Player:
    """One player of a (generalized) Nash game.

    Parameters
    ----------
    name : str
        Unique, non-empty name (used in error messages and reports).
    size : int
        Number of the player's own variables (> 0).
    cost : callable
        ``cost(z) -> float``: the player's cost at the full stacked vector
        ``z``. Must be convex in the player's own block for the existence
        theory and the generic best responses to apply.
    feasible_set : ConvexSet
        The player's set ``S_i(z)`` (``dim == size``); parametric if it
        depends on the others' variables.
    grad : callable, optional
        ``grad(z) -> ndarray(size)``: gradient of ``cost`` in the player's
        own variables. If None, central finite differences are used
        (see :data:`FD_STEP`).
    best_response : callable, optional
        ``best_response(z) -> ndarray(size)``: a closed-form minimizer of the
        player's problem given the others' variables in ``z``.
    cvxpy_cost : callable, optional
        ``cvxpy_cost(var, z) -> cvxpy.Expression``: the cost as a convex
        cvxpy expression in the player's variable ``var`` (shape ``(size,)``)
        with the others fixed at ``z``; may omit additive constants. Enables
        the cvxpy best response.
    convex : bool or None, optional
        What is known about the cost's convexity in the player's own block
        over its (convex) set: True (convex: the user asserts it, or
        :func:`gnep.game_from_sympy` proved it), False (known nonconvex), None
        (unknown). :func:`gnep.verify` certifies an equilibrium only for
        players with a global certificate; True gives one (and a gain bound
        that does not rest on the best-response solver), see
        :mod:`gnep.certify`. A wrong True makes verdicts wrong. The cost is
        also assumed differentiable in the own block: the gain bound and the
        first-order residual rest on its gradient (at a kink of a nonsmooth
        cost a finite-difference residual is checked on the cost itself and
        gives "inconclusive" when no descent follows; a ``grad`` is taken as
        given).

    Raises
    ------
    InvalidInputError
        Empty name, non-positive size, non-callable callables, a set
        whose dimension differs from ``size``, or ``convex`` not a bool or None.
    """

    name: str
    size: int
    cost: Callable[[np.ndarray], float]
    feasible_set: ConvexSet
    grad: Callable[[np.ndarray], np.ndarray] | None = None
    best_response: Callable[[np.ndarray], np.ndarray] | None = None
    cvxpy_cost: Callable[[cp.Variable, np.ndarray], cp.Expression] | None = None
    convex: bool | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise InvalidInputError(f"Player name={self.name!r} must be a non-empty string")
        if isinstance(self.size, bool) or not isinstance(self.size, int | np.integer) or self.size < 1:
            raise InvalidInputError(
                f"Player {self.name!r}: size={self.size!r} must be a positive integer"
            )
        object.__setattr__(self, "size", int(self.size))
        if not callable(self.cost):
            raise InvalidInputError(f"Player {self.name!r}: cost={self.cost!r} must be callable")
        if not isinstance(self.feasible_set, ConvexSet):
            raise InvalidInputError(
                f"Player {self.name!r}: feasible_set must be a gnep.sets.ConvexSet "
                f"(Box, Polyhedron, CvxpySet); got {type(self.feasible_set).__name__}"
            )
        if self.feasible_set.dim != self.size:
            raise InvalidInputError(
                f"Player {self.name!r}: feasible_set.dim={self.feasible_set.dim} differs from "
                f"size={self.size}; the set must live in the player's own space"
            )
        for field_name in ("grad", "best_response", "cvxpy_cost"):
            val = getattr(self, field_name)
            if val is not None and not callable(val):
                raise InvalidInputError(
                    f"Player {self.name!r}: {field_name}={val!r} must be callable or None"
                )
        if self.convex is not None and not isinstance(self.convex, bool | np.bool_):
            raise InvalidInputError(
                f"Player {self.name!r}: convex={self.convex!r} must be True, False or None "
                "(None: convexity unknown)"
            )
        if self.convex is not None:
            object.__setattr__(self, "convex", bool(self.convex))


def _coordinate_scale(fset: ConvexSet, v: np.ndarray) -> np.ndarray:
    """Each coordinate's own scale: finite positive bound width, else |v| or |bounds|, else 1."""
    lo = getattr(fset, "lower", None)
    up = getattr(fset, "upper", None)
    if lo is None or up is None:
        lo = np.full(v.size, -np.inf)
        up = np.full(v.size, np.inf)
    with np.errstate(invalid="ignore"):
        width = np.asarray(up, dtype=float) - np.asarray(lo, dtype=float)
    other = np.abs(v)
    for b in (lo, up):
        other = np.maximum(other, np.where(np.isfinite(b), np.abs(b), 0.0))
    other = np.where(other > 0.0, other, 1.0)
    return np.where(np.isfinite(width) & (width > 0.0), width, other)


def _readonly(z: np.ndarray) -> np.ndarray:
    out = np.array(z, dtype=float, copy=True)
    out.setflags(write=False)
    return out


class Game:
    """A (generalized) Nash game: players stacked into one vector ``z``.

    Parameters
    ----------
    players : sequence of Player
        At least one player, unique names. Player ``i`` owns ``z[slices[i]]``.
    shared_constraint : ConvexSet, optional
        A jointly convex set ``X`` in ``R^n`` (non-parametric) such that each
        player's set is the slice ``S_i(z) = {v : with_block(z, i, v) in X}``
        (own bounds included). Used to define and compute the variational
        equilibrium (the VI of F over X). The players' own sets must still
        encode the constraint (parametric sets), since best responses use
        those.
    name : str, optional
        Name of the game (for reports).

    Raises
    ------
    InvalidInputError
        No players, duplicate names, or a shared constraint of the wrong
        dimension or depending on ``z``.

    Examples
    --------
    >>> import numpy as np
    >>> from gnep import Box, Game, Player
    >>> p1 = Player("a", 1, lambda z: (z[0] - z[1]) ** 2, Box(-1, 1))
    >>> p2 = Player("b", 1, lambda z: (z[1] - 0.5) ** 2, Box(-1, 1))
    >>> g = Game([p1, p2])
    >>> g.n, g.pseudo_gradient(np.array([0.0, 0.0])).round(6).tolist()
    (2, [0.0, -1.0])
    """

    def __init__(
        self,
        players: Sequence[Player],
        shared_constraint: ConvexSet | None = None,
        name: str = "",
    ) -> None:
        players_t = tuple(players)
        if not players_t:
            raise InvalidInputError("players is empty; a game needs at least one Player")
        for k, p in enumerate(players_t):
            if not isinstance(p, Player):
                raise InvalidInputError(
                    f"players[{k}] is a {type(p).__name__}; expected gnep.Player"
                )
        names = [p.name for p in players_t]
        dupes = sorted({nm for nm in names if names.count(nm) > 1})
        if dupes:
            raise InvalidInputError(f"players have duplicate names {dupes}; names must be unique")
        self.players: tuple[Player, ...] = players_t
        self.name = str(name)
        slices: list[slice] = []
        start = 0
        for p in players_t:
            slices.append(slice(start, start + p.size))
            start += p.size
        self.slices: tuple[slice, ...] = tuple(slices)
        self.n: int = start
        if shared_constraint is not None:
            if not isinstance(shared_constraint, ConvexSet):
                raise InvalidInputError(
                    "shared_constraint must be a gnep.sets.ConvexSet; "
                    f"got {type(shared_constraint).__name__}"
                )
            if shared_constraint.dim != self.n:
                raise InvalidInputError(
                    f"shared_constraint.dim={shared_constraint.dim} differs from the game's "
                    f"n={self.n}; it must be a set of stacked vectors"
                )
            if shared_constraint.parametric:
                raise InvalidInputError(
                    "shared_constraint must not depend on z (a jointly convex set is fixed)"
                )
        self.shared_constraint: ConvexSet | None = shared_constraint
        # Parametrized cvxpy best-response problems (see gnep.best_response); like the
        # sets' projection caches, not to be shared between threads.
        self._br_cache: OrderedDict[tuple[int, float], Any] = OrderedDict()
        # Projection sets in width units built by gnep.verify for constant sets (keyed by
        # the set and the widths), so their QPs are compiled once.
        self._verify_cache: dict[Any, Any] = {}

    def __repr__(self) -> str:
        label = f"{self.name!r}, " if self.name else ""
        return f"Game({label}players={[p.name for p in self.players]}, n={self.n})"

    # -- bookkeeping ----------------------------------------------------------
    @property
    def names(self) -> tuple[str, ...]:
        """Player names in order."""
        return tuple(p.name for p in self.players)

    @property
    def n_players(self) -> int:
        """Number of players."""
        return len(self.players)

    @property
    def is_generalized(self) -> bool:
        """True if some player's feasible set depends on ``z`` (a GNEP)."""
        return any(p.feasible_set.parametric for p in self.players)

    def index(self, player: int | str) -> int:
        """Index of a player given by index or name.

        Raises
        ------
        InvalidInputError
            Unknown name or index out of range.
        """
        if isinstance(player, str):
            try:
                return self.names.index(player)
            except ValueError:
                raise InvalidInputError(
                    f"player={player!r} is not a player of this game; valid: {list(self.names)}"
                ) from None
        if isinstance(player, bool) or not isinstance(player, int | np.integer):
            raise InvalidInputError(f"player={player!r} must be an index or a player name")
        if not 0 <= int(player) < len(self.players):
            raise InvalidInputError(
                f"player index {player!r} out of range 0..{len(self.players) - 1}"
            )
        return int(player)

    def check_z(self, z: Any, name: str = "z") -> np.ndarray:
        """Validate a stacked vector: 1-D, length ``n``, finite.

        Parameters
        ----------
        z : array_like
        name : str
            Argument name used in error messages.

        Returns
        -------
        numpy.ndarray
            A float copy.

        Raises
        ------
        InvalidInputError
            Wrong shape or NaN/inf entries (the message names the players whose
            blocks are non-finite).
        """
        try:
            arr = np.array(z, dtype=float, copy=True)
        except (TypeError, ValueError) as exc:
            raise InvalidInputError(f"{name} must be a numeric vector; got {z!r}") from exc
        if arr.ndim != 1 or arr.shape[0] != self.n:
            raise InvalidInputError(
                f"{name} has shape {arr.shape}; expected ({self.n},), the stacked vector of "
                f"players {list(self.names)} with sizes {[p.size for p in self.players]}"
            )
        if not np.all(np.isfinite(arr)):
            bad = [p.name for p, s in zip(self.players, self.slices, strict=True)
                   if not np.all(np.isfinite(arr[s]))]
            raise InvalidInputError(
                f"{name} contains NaN or inf in the block(s) of player(s) {bad}; pass finite values"
            )
        return arr

    def split(self, z: Any) -> list[np.ndarray]:
        """Split a stacked vector into per-player blocks (copies)."""
        zz = self.check_z(z)
        return [zz[s].copy() for s in self.slices]

    def join(self, blocks: Sequence[Any]) -> np.ndarray:
        """Stack per-player blocks into ``z``.

        Raises
        ------
        InvalidInputError
            Wrong number of blocks or a block of the wrong size.
        """
        if len(blocks) != len(self.players):
            raise InvalidInputError(
                f"blocks has {len(blocks)} entries; expected one per player ({len(self.players)})"
            )
        parts = []
        for p, blk in zip(self.players, blocks, strict=True):
            arr = np.atleast_1d(np.asarray(blk, dtype=float))
            if arr.shape != (p.size,):
                raise InvalidInputError(
                    f"block of player {p.name!r} has shape {arr.shape}; expected ({p.size},)"
                )
            parts.append(arr)
        return self.check_z(np.concatenate(parts), "join(blocks)")

    def with_block(self, z: Any, i: int | str, v: Any) -> np.ndarray:
        """Copy of ``z`` with player ``i``'s block replaced by ``v``."""
        k = self.index(i)
        zz = self.check_z(z)
        vv = np.atleast_1d(np.asarray(v, dtype=float))
        if vv.shape != (self.players[k].size,):
            raise InvalidInputError(
                f"v for player {self.players[k].name!r} has shape {vv.shape}; "
                f"expected ({self.players[k].size},)"
            )
        if not np.all(np.isfinite(vv)):
            raise InvalidInputError(
                f"v for player {self.players[k].name!r} contains NaN or inf: {vv!r}"
            )
        zz[self.slices[k]] = vv
        return zz

    # -- costs and gradients --------------------------------------------------
    def _cost_unchecked(self, k: int, zz: np.ndarray) -> float:
        p = self.players[k]
        val = p.cost(_readonly(zz))
        arr = np.asarray(val, dtype=float)
        if arr.size != 1:
            raise InvalidInputError(
                f"player {p.name!r}: cost returned shape {arr.shape}; it must return a scalar"
            )
        out = float(arr.reshape(()))
        if not np.isfinite(out):
            raise InvalidInputError(
                f"player {p.name!r}: cost returned {out!r} at z={zz.tolist()}; "
                "the cost must be finite"
            )
        return out

    def cost(self, i: int | str, z: Any) -> float:
        """Cost of player ``i`` at ``z``.

        Raises
        ------
        InvalidInputError
            Bad ``z`` or a non-finite / non-scalar cost (the message names the player).
        """
        return self._cost_unchecked(self.index(i), self.check_z(z))

    def costs(self, z: Any) -> np.ndarray:
        """Vector of all players' costs at ``z``."""
        zz = self.check_z(z)
        return np.array([self._cost_unchecked(k, zz) for k in range(len(self.players))])

    def gradient(self, i: int | str, z: Any) -> np.ndarray:
        """Gradient of player ``i``'s cost in its own variables at ``z``.

        Uses ``Player.grad`` if given, else central finite differences with
        step ``h_k = FD_STEP * s_k``, ``s_k`` the coordinate's own scale (see
        :data:`FD_STEP`). Within a step of a finite bound of the player's
        set (``lower``/``upper`` of a Box or Polyhedron) the difference is
        one-sided into the set, second order: ``(-3 f(x) + 4 f(x + h) - f(x +
        2h)) / 2h``, so the cost is not evaluated beyond those bounds (it may
        be beyond a polyhedron's other rows).

        Raises
        ------
        InvalidInputError
            Bad ``z``, or a gradient of the wrong shape or with NaN/inf.
        """
        k = self.index(i)
        return self._gradient_unchecked(k, self.check_z(z))

    def _gradient_unchecked(self, k: int, zz: np.ndarray) -> np.ndarray:
        p = self.players[k]
        if p.grad is not None:
            g = np.atleast_1d(np.asarray(p.grad(_readonly(zz)), dtype=float))
            if g.shape != (p.size,):
                raise InvalidInputError(
                    f"player {p.name!r}: grad returned shape {g.shape}; expected ({p.size},)"
                )
            if not np.all(np.isfinite(g)):
                raise InvalidInputError(
                    f"player {p.name!r}: grad returned NaN or inf ({g.tolist()}) at "
                    f"z={zz.tolist()}; the gradient must be finite"
                )
            return g
        g = np.empty(p.size)
        sl = self.slices[k]
        scale = _coordinate_scale(p.feasible_set, zz[sl])
        lo = np.asarray(getattr(p.feasible_set, "lower", np.full(p.size, -np.inf)), dtype=float)
        up = np.asarray(getattr(p.feasible_set, "upper", np.full(p.size, np.inf)), dtype=float)
        f0: float | None = None
        for j, idx in enumerate(range(sl.start, sl.stop)):
            h = FD_STEP * scale[j]
            # |g| bound from the first step whose difference was below round-off: a
            # longer step carries truncation error, which must not exceed what the
            # short step showed (at a stationary point of -log(x) + x the longer step
            # gave 5e-5 where the short one bounded |g| by 6e-10).
            flat_bound = np.inf
            for _ in range(FD_RETRIES + 1):
                x = zz[idx]
                # Next to a finite bound of the player's set, a central difference would
                # evaluate the cost outside it (where it may not be defined: sqrt, log):
                # a one-sided second-order difference into the set instead.
                side = 0.0
                if x - h < lo[j] and x + 2.0 * h <= up[j]:
                    side = 1.0
                elif x + h > up[j] and x - 2.0 * h >= lo[j]:
                    side = -1.0
                if side != 0.0:
                    if f0 is None:
                        f0 = self._cost_unchecked(k, zz)
                    z1 = zz.copy()
                    z2 = zz.copy()
                    z1[idx] = x + side * h
                    z2[idx] = x + side * 2.0 * h
                    f1, f2 = self._cost_unchecked(k, z1), self._cost_unchecked(k, z2)
                    floor = FD_MIN_ULPS * _EPS * max(abs(f0), abs(f1), abs(f2))
                    if max(abs(f1 - f0), abs(f2 - f0)) > floor:
                        break
                    # |4 (f1 - f0) - (f2 - f0)| <= 5 floor over the stencil's 2 h (twice
                    # that: the short step's own truncation error).
                    step = abs(z1[idx] - x)
                    if step > 0.0 and np.isinf(flat_bound):
                        flat_bound = 2.0 * 5.0 * floor / (2.0 * step)
                    h *= FD_GROWTH
                    continue
                zp = zz.copy()
                zm = zz.copy()
                zp[idx] += h
                zm[idx] -= h
                fp, fm = self._cost_unchecked(k, zp), self._cost_unchecked(k, zm)
                # The cost difference must stand above the cost's round-off, else a
                # longer step: a step below the spacing of a coordinate far from 0
                # (z + h == z) or a large additive constant drowns the difference.
                floor = FD_MIN_ULPS * _EPS * max(abs(fp), abs(fm))
                if abs(fp - fm) > floor:
                    break
                if zp[idx] > zm[idx] and np.isinf(flat_bound):
                    flat_bound = 2.0 * floor / (zp[idx] - zm[idx])
                h *= FD_GROWTH
            if side != 0.0:
                assert f0 is not None
                # (-3 f(x) + 4 f(x + s h) - f(x + 2 s h)) / (2 s h), exact for quadratics.
                gj = (-3.0 * f0 + 4.0 * f1 - f2) / (2.0 * (z1[idx] - x))
            else:
                gj = (fp - fm) / (zp[idx] - zm[idx])
            g[j] = min(max(gj, -flat_bound), flat_bound)
        return g

    def pseudo_gradient(self, z: Any) -> np.ndarray:
        """Pseudo-gradient ``F(z)``: the stack of own-variable gradients.

        Parameters
        ----------
        z : array_like, shape (n,)

        Returns
        -------
        numpy.ndarray, shape (n,)

        Raises
        ------
        InvalidInputError
            Bad ``z`` or a player's gradient (or cost, for finite differences)
            returning NaN/inf.
        """
        zz = self.check_z(z)
        return np.concatenate([self._gradient_unchecked(k, zz) for k in range(len(self.players))])

    # -- feasibility and projection ---------------------------------------------
    def feasible_violation(self, z: Any) -> np.ndarray:
        """Per-player violation of ``z_i in S_i(z)`` (0 where feasible)."""
        zz = self.check_z(z)
        return np.array(
            [p.feasible_set.violation(zz[s], zz) for p, s in zip(self.players, self.slices, strict=True)]
        )

    def is_feasible(self, z: Any, tol: float = 1e-9) -> bool:
        """Whether ``z in S(z) = prod_i S_i(z)`` up to an absolute tolerance."""
        return bool(np.max(self.feasible_violation(z)) <= tol)

    def project(self, point: Any, at: Any | None = None, H: Any | None = None) -> np.ndarray:
        """Project a stacked vector onto ``S(at) = prod_i S_i(at)``.

        Parameters
        ----------
        point : array_like, shape (n,)
            Point to project.
        at : array_like, shape (n,), optional
            Where the (parametric) sets are evaluated; defaults to ``point``.
        H : array_like, optional
            None (identity), weights ``(n,)``, or an SPD ``(n, n)`` matrix. A
            block-diagonal metric (blocks = players) decomposes per player; a
            coupled one is solved as one cvxpy problem.

        Returns
        -------
        numpy.ndarray, shape (n,)
        """
        pt = self.check_z(point, "point")
        zz = pt if at is None else self.check_z(at, "at")
        kind, data = as_metric(H, self.n)
        if kind == "full":
            assert data is not None
            mask = np.zeros((self.n, self.n), dtype=bool)
            for s in self.slices:
                mask[s, s] = True
            if np.any(data[~mask] != 0.0):
                return self._project_coupled(pt, zz, data)
        out = np.empty(self.n)
        for p, s in zip(self.players, self.slices, strict=True):
            if kind == "identity":
                hb = None
            elif kind == "diag":
                assert data is not None
                hb = data[s]
            else:
                assert data is not None
                hb = data[s, s]
            out[s] = p.feasible_set.project(pt[s], zz, hb)
        return out

    def _project_coupled(self, pt: np.ndarray, zz: np.ndarray, hmat: np.ndarray) -> np.ndarray:
        x = cp.Variable(self.n)
        cons: list[cp.Constraint] = []
        for p, s in zip(self.players, self.slices, strict=True):
            cons.extend(p.feasible_set.constraints(x[s], zz))
        upper = np.linalg.cholesky(hmat).T
        prob = cp.Problem(cp.Minimize(cp.sum_squares(upper @ (x - pt))), cons)
        solve_cvxpy(prob, "projection onto the product set S(z)")
        return np.asarray(x.value, dtype=float)

    # -- best responses -------------------------------------------------------
    def best_response(self, i: int | str, z: Any, proximal: float = 0.0) -> BestResponse:
        """Best response of player ``i`` to the others' variables in ``z``.

        Solves ``min_{v in S_i(z)} cost_i(z with block i := v) + proximal/2 ||v - z_i||^2``.
        See :func:`gnep.best_response.compute_best_response` for the methods
        (closed form, cvxpy, scipy) and their checks.

        Parameters
        ----------
        i : int or str
            Player index or name.
        z : array_like, shape (n,)
            Current stacked vector (its block ``i`` is the proximal centre).
        proximal : float, optional
            Proximal weight (>= 0).

        Returns
        -------
        BestResponse
        """
        return compute_best_response(self, self.index(i), self.check_z(z), proximal)
