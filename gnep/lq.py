"""Linear-quadratic games as data: quadratic players, exact equilibria, enumeration.

Player ``i`` of a linear-quadratic (LQ) game minimizes

    cost_i(z) = 0.5 x_i^T Q_i x_i + x_i^T (C_i x_{-i} + c_i)

over ``lower_i <= x_i <= upper_i``, its own rows ``A_i x_i <= b_i`` and the
rows of the game's shared constraint ``A_shared z <= b_shared`` that
involve it (``x_{-i}`` is the stacked vector of the others' variables in
player order). The pseudo-gradient ``F(z) = J z + r`` is affine.

* :func:`quadratic_player` turns one player's data into a :class:`gnep.Player`
  whose ``best_response`` solves its QP exactly (:class:`gnep.qp.DenseQP`,
  factorized once) and whose ``grad`` is exact; ``gnep.solve`` and
  ``gnep.verify`` then use this path automatically.
* :class:`LQGame` holds every player's data; :meth:`LQGame.game` builds the
  :class:`gnep.Game`.
* :func:`solve_lq` computes the variational (or normalized, with weights)
  equilibrium exactly (an active-set method on the KKT system, Lemke's
  method on its LCP as the fallback) and returns the multipliers of every
  constraint per player.
* :func:`gnep.lq_enumerate.enumerate_equilibria` lists the GNEs of a small
  game (each with different active constraints, plus the extreme points of
  each piece in the coordinate directions) by active-set enumeration with
  one linear program per active set, each point with its :func:`gnep.verify`
  report.

The LCP of the normalized equilibrium with weights ``w_i > 0`` (Rosen 1965):
substitute ``z = d + T y`` with ``y >= 0`` (shift by finite lower bounds,
flip variables bounded only above, split free ones), collect every other
constraint as rows ``G z <= h`` (shared, own, and finite upper bounds of
shifted variables) and let ``W = diag(w_i)`` per player block. Then

    y >= 0  ⊥  T^T (W (J z + r) + G^T lam) >= 0,
    lam >= 0  ⊥  h - G z >= 0,

an LCP with ``M = [[T^T W J T, T^T G^T], [-G T, 0]]``, positive semidefinite
when ``W J`` is (a monotone game): Lemke then finds a solution or proves,
by a ray, that none exists. Player ``i``'s multiplier of row ``j`` is
``lam_j / w_i``; with ``w = 1`` the prices are common (the VE).
"""

from __future__ import annotations

import functools
import itertools
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .exceptions import InfeasibleError, InvalidInputError
from .lcp import GROWTH_LIMIT, LCP_METHODS, solve_lcp
from .multipliers import PlayerMultipliers
from .qp import DenseQP
from .results import SolveResult

__all__ = [
    "LQGame",
    "LQResult",
    "quadratic_player",
    "random_lq_game",
    "solve_lq",
]

#: Relative tolerance of the positive-semidefiniteness check of ``Q_i``.
PSD_TOL: float = 1e-10


def _matrix(a: Any, shape: tuple[int, int], name: str) -> np.ndarray:
    arr = np.asarray(a, dtype=float)
    if arr.ndim < 2 and shape[0] * shape[1] == arr.size:
        arr = arr.reshape(shape)
    if arr.shape != shape:
        raise InvalidInputError(f"{name} has shape {arr.shape}; expected {shape}")
    if not np.all(np.isfinite(arr)):
        raise InvalidInputError(f"{name} contains NaN or inf")
    return arr


def _vector(a: Any, size: int, name: str, fill: float | None = None) -> np.ndarray:
    if a is None:
        if fill is None:
            raise InvalidInputError(f"{name} is required")
        return np.full(size, fill)
    arr = np.asarray(a, dtype=float)
    if arr.ndim == 0:  # a scalar bound applies to every entry
        arr = np.full(size, float(arr))
    if arr.shape != (size,):
        raise InvalidInputError(f"{name} has shape {arr.shape}; expected ({size},)")
    if np.any(np.isnan(arr)):
        raise InvalidInputError(f"{name} contains NaN")
    return arr


def _psd(Q: np.ndarray) -> tuple[bool, bool]:
    """(positive semidefinite, positive definite) of a symmetric matrix."""
    eig = np.linalg.eigvalsh(Q)
    scale = PSD_TOL * max(1.0, float(np.max(np.abs(eig))))
    return bool(eig[0] >= -scale), bool(eig[0] > scale)


class _QuadraticPlayer:
    """Cost, gradient and exact best response of one quadratic player (picklable)."""

    def __init__(self, Q: np.ndarray, C: np.ndarray, c: np.ndarray, start: int, n: int,
                 A: np.ndarray, b: np.ndarray, lower: np.ndarray, upper: np.ndarray,
                 A_cpl: np.ndarray, A_cpl_other: np.ndarray, b_cpl: np.ndarray,
                 definite: bool, name: str) -> None:
        k = Q.shape[0]
        self.name = name
        self.Q, self.c, self.start, self.stop = Q, c, start, start + k
        self.C_left, self.C_right = C[:, :start], C[:, start:]
        self.A, self.b, self.lower, self.upper = A, b, lower, upper
        self.A_cpl, self.A_cpl_other, self.b_cpl = A_cpl, A_cpl_other, b_cpl
        self.finite_up = np.flatnonzero(np.isfinite(upper))
        self.finite_lo = np.flatnonzero(np.isfinite(lower))
        self.diag = np.diag(Q).copy()
        # Diagonal Q over a box: the QP separates and clip(-g / Q_kk) is exact.
        self.separable = (definite and A.shape[0] == 0 and A_cpl.shape[0] == 0
                          and np.count_nonzero(Q - np.diag(self.diag)) == 0)
        self.qp: DenseQP | None = None
        if definite and not self.separable:
            eye = np.eye(k)
            G = np.vstack([A, A_cpl, eye[self.finite_up], -eye[self.finite_lo]])
            self.qp = DenseQP(Q, G)

    def others(self, z: np.ndarray) -> np.ndarray:
        return np.concatenate([z[: self.start], z[self.stop:]])

    def linear(self, z: np.ndarray) -> np.ndarray:
        return self.C_left @ z[: self.start] + self.C_right @ z[self.stop:] + self.c

    def cost(self, z: np.ndarray) -> float:
        v = z[self.start: self.stop]
        return float(0.5 * v @ self.Q @ v + v @ self.linear(z))

    def grad(self, z: np.ndarray) -> np.ndarray:
        return self.Q @ z[self.start: self.stop] + self.linear(z)

    def coupling_rhs(self, z: np.ndarray) -> np.ndarray:
        return self.b_cpl - self.A_cpl_other @ self.others(z)

    def best_response(self, z: np.ndarray) -> np.ndarray:
        g = self.linear(z)
        if self.separable:
            return np.clip(-g / self.diag, self.lower, self.upper)
        assert self.qp is not None
        h = np.concatenate([self.b, self.coupling_rhs(z), self.upper[self.finite_up],
                            -self.lower[self.finite_lo]])
        try:
            v, _ = self.qp.solve(g, h)
        except InfeasibleError as exc:
            raise InfeasibleError(
                f"player {self.name!r}: its feasible set is empty at this z ({exc}); with "
                "simultaneous (Jacobi) moves the others' blocks can break a shared row, try damping"
            ) from exc
        # The exact KKT point can sit 1 ulp outside a bound; the bound is the answer there.
        return np.clip(v, self.lower, self.upper)

    def cvxpy_cost(self, var: Any, z: np.ndarray) -> Any:
        import cvxpy as cp

        return 0.5 * cp.quad_form(var, cp.psd_wrap(self.Q)) + var @ self.linear(np.asarray(z))


def quadratic_player(
    name: str,
    Q: Any,
    C: Any,
    c: Any,
    A: Any | None = None,
    b: Any | None = None,
    lower: Any | None = None,
    upper: Any | None = None,
    *,
    start: int,
    n: int,
    A_shared: Any | None = None,
    b_shared: Any | None = None,
) -> Any:
    """A :class:`gnep.Player` with cost ``0.5 x_i^T Q x_i + x_i^T (C x_{-i} + c)``.

    Parameters
    ----------
    name : str
        Player name.
    Q : array_like, shape (k, k)
        Own Hessian (symmetrized: only ``(Q + Q^T)/2`` enters the cost).
    C : array_like, shape (k, n - k)
        Coupling with the others' variables ``x_{-i}`` (stacked in player
        order, own block removed).
    c : array_like, shape (k,)
        Linear term.
    A, b : array_like, shape (m, k) and (m,), optional
        Own rows ``A x_i <= b``.
    lower, upper : array_like or float, optional
        Bounds on ``x_i`` (default unbounded).
    start : int
        Index of the player's first variable in the stacked ``z``.
    n : int
        Length of ``z`` (all players).
    A_shared, b_shared : array_like, shape (s, n) and (s,), optional
        Shared rows ``A_shared z <= b_shared``; the rows that involve the
        player become parametric rows of its set
        ``A_shared[:, own] x_i <= b_shared - A_shared[:, others] x_{-i}``.

    Returns
    -------
    gnep.Player
        With exact ``grad``, ``cvxpy_cost`` (when ``Q`` is PSD),
        ``convex = True`` iff ``Q`` is positive semidefinite (checked by
        eigenvalues), and an exact closed-form ``best_response`` when ``Q``
        is positive definite (a clip for a diagonal ``Q`` over a box, else
        :class:`gnep.qp.DenseQP`). A singular PSD ``Q`` leaves the best
        response to gnep's generic cvxpy path; an indefinite one to scipy.

    Raises
    ------
    InvalidInputError
        Shapes that do not fit ``start``/``n``, non-finite data, ``lower > upper``.

    Examples
    --------
    >>> import numpy as np
    >>> p = quadratic_player("a", [[2.0]], [[1.0]], [-4.0], lower=0.0, upper=1.5, start=0, n=2)
    >>> p.best_response(np.array([0.0, 1.0])).tolist(), p.convex
    ([1.5], True)
    """
    from .game import Player
    from .sets import Box, Polyhedron

    QQ = np.asarray(Q, dtype=float)
    if QQ.ndim == 0:
        QQ = QQ.reshape(1, 1)
    k = QQ.shape[0] if QQ.ndim == 2 else -1
    if k < 1 or QQ.shape != (k, k):
        raise InvalidInputError(f"player {name!r}: Q has shape {QQ.shape}; expected square (k, k)")
    if not isinstance(start, int | np.integer) or not isinstance(n, int | np.integer):
        raise InvalidInputError(f"player {name!r}: start={start!r} and n={n!r} must be integers")
    if start < 0 or start + k > n:
        raise InvalidInputError(
            f"player {name!r}: start={start} with size {k} does not fit n={n}; need 0 <= start <= n - k"
        )
    QQ = _matrix(QQ, (k, k), f"player {name!r}: Q")
    QQ = 0.5 * (QQ + QQ.T)
    CC = _matrix(C, (k, n - k), f"player {name!r}: C")
    cc = _vector(c, k, f"player {name!r}: c")
    if not np.all(np.isfinite(cc)):
        raise InvalidInputError(f"player {name!r}: c contains inf")
    lo = _vector(lower, k, f"player {name!r}: lower", -np.inf)
    up = _vector(upper, k, f"player {name!r}: upper", np.inf)
    if np.any(lo > up):
        raise InvalidInputError(f"player {name!r}: lower > upper at {np.flatnonzero(lo > up).tolist()}")
    if (A is None) != (b is None):
        raise InvalidInputError(f"player {name!r}: pass both A and b, or neither")
    AA = np.zeros((0, k)) if A is None else np.atleast_2d(np.asarray(A, dtype=float))
    m = AA.shape[0]
    AA = _matrix(AA, (m, k), f"player {name!r}: A")
    bb = np.zeros(0) if b is None else _vector(np.atleast_1d(b), m, f"player {name!r}: b")
    if (A_shared is None) != (b_shared is None):
        raise InvalidInputError(f"player {name!r}: pass both A_shared and b_shared, or neither")
    if A_shared is None or b_shared is None:  # both None, by the check above
        AS = np.zeros((0, n))
        bS = np.zeros(0)
    else:
        AS = np.atleast_2d(np.asarray(A_shared, dtype=float))
        AS = _matrix(AS, (AS.shape[0], n), f"player {name!r}: A_shared")
        bS = _vector(np.atleast_1d(b_shared), AS.shape[0], f"player {name!r}: b_shared")
    own = np.zeros(n, dtype=bool)
    own[start:start + k] = True
    involved = np.any(AS[:, own] != 0.0, axis=1)
    A_cpl, A_cpl_other, b_cpl = AS[involved][:, own], AS[involved][:, ~own], bS[involved]
    psd, definite = _psd(QQ)
    impl = _QuadraticPlayer(QQ, CC, cc, int(start), int(n), AA, bb, lo, up,
                            A_cpl, A_cpl_other, b_cpl, definite, name)
    if m == 0 and A_cpl.shape[0] == 0:
        fset: Any = Box(lo, up)
    elif A_cpl.shape[0] == 0:
        fset = Polyhedron(AA, bb, lower=lo, upper=up)
    else:
        rows = np.vstack([AA, A_cpl])

        def rhs(z: np.ndarray) -> np.ndarray:
            return np.concatenate([bb, impl.coupling_rhs(np.asarray(z, dtype=float))])

        fset = Polyhedron(rows, rhs, lower=lo, upper=up)
    return Player(
        name, k, impl.cost, fset, impl.grad,
        impl.best_response if definite else None,
        impl.cvxpy_cost if psd else None,
        convex=psd,
    )


def _ro(a: Any) -> np.ndarray:
    arr = np.array(a, dtype=float, copy=True)
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, init=False)
class LQGame:
    """All players' data of a linear-quadratic game (see the module docstring).

    Parameters
    ----------
    Q : sequence of array_like, shape (k_i, k_i)
        Own Hessians (symmetrized).
    C : sequence of array_like, shape (k_i, n - k_i)
        Couplings with the others' stacked variables.
    c : sequence of array_like, shape (k_i,)
    lower, upper : array_like, shape (n,), optional
        Bounds on ``z`` (default unbounded).
    A, b : sequence (one entry per player) of array_like or None, optional
        Own rows ``A_i x_i <= b_i``.
    A_shared, b_shared : array_like, shape (s, n) and (s,), optional
        Shared rows ``A_shared z <= b_shared`` (jointly convex coupling).
    names : sequence of str, optional
        Default ``"p0", "p1", ...``.

    Raises
    ------
    InvalidInputError
        Inconsistent shapes, non-finite data, duplicate names.
    """

    # The fields hold the normalized data (read-only float arrays, one per
    # player where a tuple); ``__init__`` takes the looser documented input.
    Q: tuple[np.ndarray, ...]
    C: tuple[np.ndarray, ...]
    c: tuple[np.ndarray, ...]
    lower: np.ndarray
    upper: np.ndarray
    A: tuple[np.ndarray, ...]
    b: tuple[np.ndarray, ...]
    A_shared: np.ndarray
    b_shared: np.ndarray
    names: tuple[str, ...]
    sizes: tuple[int, ...] = field(init=False)
    _cache: dict[str, Any] = field(init=False, repr=False, compare=False)

    def __init__(
        self,
        Q: Sequence[Any],
        C: Sequence[Any],
        c: Sequence[Any],
        lower: Any | None = None,
        upper: Any | None = None,
        A: Sequence[Any | None] | None = None,
        b: Sequence[Any | None] | None = None,
        A_shared: Any | None = None,
        b_shared: Any | None = None,
        names: Sequence[str] | None = None,
    ) -> None:
        N = len(Q)
        if N == 0 or len(C) != N or len(c) != N:
            raise InvalidInputError(
                f"Q, C, c need one entry per player; got {len(Q)}, {len(C)}, {len(c)}"
            )
        Qs = [np.atleast_2d(np.asarray(q, dtype=float)) for q in Q]
        sizes = tuple(int(q.shape[0]) for q in Qs)
        n = sum(sizes)
        names_t = tuple(f"p{i}" for i in range(N)) if names is None else tuple(names)
        if len(names_t) != N or len(set(names_t)) != N:
            raise InvalidInputError(f"names={list(names_t)} must be {N} distinct strings")
        Qs = [_matrix(q, (k, k), f"Q[{i}]") for i, (q, k) in enumerate(zip(Qs, sizes, strict=True))]
        Cs = [_matrix(np.atleast_2d(np.asarray(Ci, dtype=float)) if n - k else np.zeros((k, 0)),
                      (k, n - k), f"C[{i}]")
              for i, (Ci, k) in enumerate(zip(C, sizes, strict=True))]
        cs = [_vector(np.atleast_1d(ci), k, f"c[{i}]") for i, (ci, k) in enumerate(zip(c, sizes, strict=True))]
        lo = _vector(lower, n, "lower", -np.inf)
        up = _vector(upper, n, "upper", np.inf)
        if np.any(lo > up):
            raise InvalidInputError(f"lower > upper at indices {np.flatnonzero(lo > up).tolist()}")
        As: list[np.ndarray] = []
        bs: list[np.ndarray] = []
        for i, k in enumerate(sizes):
            ai = None if A is None else A[i]
            bi = None if b is None else b[i]
            if (ai is None) != (bi is None):
                raise InvalidInputError(f"A[{i}] and b[{i}] must both be given or both be None")
            if ai is None or bi is None:  # both None, by the check above
                As.append(np.zeros((0, k)))
                bs.append(np.zeros(0))
                continue
            aa = np.atleast_2d(np.asarray(ai, dtype=float))
            As.append(_matrix(aa, (aa.shape[0], k), f"A[{i}]"))
            bs.append(_vector(np.atleast_1d(bi), aa.shape[0], f"b[{i}]"))
            if not np.all(np.isfinite(bs[-1])):
                raise InvalidInputError(f"b[{i}] contains inf; drop the row instead")
        if (A_shared is None) != (b_shared is None):
            raise InvalidInputError("A_shared and b_shared must both be given or both be None")
        if A_shared is None or b_shared is None:  # both None, by the check above
            AS, bS = np.zeros((0, n)), np.zeros(0)
        else:
            AS = np.atleast_2d(np.asarray(A_shared, dtype=float))
            AS = _matrix(AS, (AS.shape[0], n), "A_shared")
            bS = _vector(np.atleast_1d(b_shared), AS.shape[0], "b_shared")
            if not np.all(np.isfinite(bS)):
                raise InvalidInputError("b_shared contains inf; drop the row instead")
        object.__setattr__(self, "Q", tuple(_ro(0.5 * (q + q.T)) for q in Qs))
        object.__setattr__(self, "C", tuple(_ro(Ci) for Ci in Cs))
        object.__setattr__(self, "c", tuple(_ro(ci) for ci in cs))
        object.__setattr__(self, "lower", _ro(lo))
        object.__setattr__(self, "upper", _ro(up))
        object.__setattr__(self, "A", tuple(_ro(a) for a in As))
        object.__setattr__(self, "b", tuple(_ro(v) for v in bs))
        object.__setattr__(self, "A_shared", _ro(AS))
        object.__setattr__(self, "b_shared", _ro(bS))
        object.__setattr__(self, "names", names_t)
        object.__setattr__(self, "sizes", sizes)
        object.__setattr__(self, "_cache", {})

    # -- structure ------------------------------------------------------------
    @property
    def n(self) -> int:
        """Length of the stacked vector ``z``."""
        return sum(self.sizes)

    @property
    def n_players(self) -> int:
        """Number of players."""
        return len(self.sizes)

    @property
    def slices(self) -> tuple[slice, ...]:
        """Each player's slice of ``z``."""
        if "slices" not in self._cache:
            starts = np.concatenate([[0], np.cumsum(self.sizes)])
            self._cache["slices"] = tuple(slice(int(a), int(e)) for a, e in itertools.pairwise(starts))
        return self._cache["slices"]

    def pseudo_jacobian(self) -> np.ndarray:
        """``J`` with ``F(z) = J z + r``: row block ``i`` is ``[C_i`` with ``Q_i`` inserted at ``i]``.

        Returns
        -------
        numpy.ndarray, shape (n, n)
        """
        if "J" not in self._cache:
            J = np.zeros((self.n, self.n))
            for s, Q, C in zip(self.slices, self.Q, self.C, strict=True):
                J[s, : s.start] = C[:, : s.start]
                J[s, s] = Q
                J[s, s.stop:] = C[:, s.start:]
            J.setflags(write=False)
            self._cache["J"] = J
        return self._cache["J"]

    def offset(self) -> np.ndarray:
        """``r`` with ``F(z) = J z + r`` (the stacked ``c_i``)."""
        return np.concatenate(self.c)

    def own_rows(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Own rows embedded in ``z`` space: ``(A_full, b, owner)`` with ``owner[j]`` the player index."""
        if "own_rows" not in self._cache:
            rows, rhs, owner = [], [], []
            for i, (s, A, b) in enumerate(zip(self.slices, self.A, self.b, strict=True)):
                full = np.zeros((A.shape[0], self.n))
                full[:, s] = A
                rows.append(full)
                rhs.append(b)
                owner.extend([i] * A.shape[0])
            out = (np.vstack([np.zeros((0, self.n)), *rows]), np.concatenate([np.zeros(0), *rhs]),
                   np.array(owner, dtype=int))
            for arr in out:
                arr.setflags(write=False)
            self._cache["own_rows"] = out
        return self._cache["own_rows"]

    def _kkt_data(self, w: np.ndarray, cache: bool) -> tuple[np.ndarray, ...]:
        """Weighted ``(w per variable, W J, W r, G, h)`` of the KKT system (cached for unit weights)."""
        if cache and "kkt" in self._cache:
            return self._cache["kkt"]
        wvar = np.repeat(w, self.sizes)
        A_own, b_own, _ = self.own_rows()
        out = (wvar, wvar[:, None] * self.pseudo_jacobian(), wvar * self.offset(),
               np.vstack([self.A_shared, A_own]), np.concatenate([self.b_shared, b_own]))
        if cache:
            self._cache["kkt"] = out
        return out

    def involvement(self) -> np.ndarray:
        """Boolean ``(m_shared, N)``: whether shared row ``j`` involves player ``i``'s variables."""
        if "involvement" not in self._cache:
            inv = np.array([np.any(self.A_shared[:, s] != 0.0, axis=1) for s in self.slices]).T
            inv = inv.reshape(self.A_shared.shape[0], self.n_players)
            inv.setflags(write=False)
            self._cache["involvement"] = inv
        return self._cache["involvement"]

    def cost(self, i: int, z: Any) -> float:
        """Cost of player ``i`` at ``z``."""
        zz = np.asarray(z, dtype=float)
        s = self.slices[i]
        v = zz[s]
        others = np.concatenate([zz[: s.start], zz[s.stop:]])
        return float(0.5 * v @ self.Q[i] @ v + v @ (self.C[i] @ others + self.c[i]))

    def game(self, name: str = "") -> Any:
        """The :class:`gnep.Game` with :func:`quadratic_player` players.

        Shared rows become parametric rows of the players they involve, and
        the game's ``shared_constraint`` is the polyhedron of all rows (own
        ones embedded) with the bounds, when there is any shared row.

        Returns
        -------
        gnep.Game

        Raises
        ------
        InvalidInputError
            Propagated from :func:`quadratic_player` or :class:`gnep.Game`.
        """
        from .game import Game
        from .sets import Polyhedron

        has_shared = self.A_shared.shape[0] > 0
        players = [
            quadratic_player(
                nm, Q, C, c, A if A.shape[0] else None, b if A.shape[0] else None,
                self.lower[s], self.upper[s], start=s.start, n=self.n,
                A_shared=self.A_shared if has_shared else None,
                b_shared=self.b_shared if has_shared else None,
            )
            for nm, s, Q, C, c, A, b in zip(self.names, self.slices, self.Q, self.C, self.c, self.A, self.b, strict=True)
        ]
        shared = None
        if has_shared:
            A_own, b_own, _ = self.own_rows()
            shared = Polyhedron(np.vstack([self.A_shared, A_own]), np.concatenate([self.b_shared, b_own]),
                                lower=self.lower, upper=self.upper)
        return Game(players, shared_constraint=shared, name=name)

    def is_monotone(self) -> bool:
        """Whether ``J + J^T`` is positive semidefinite (then the VE's LCP is solvable by Lemke or infeasible)."""
        return _psd(0.5 * (self.pseudo_jacobian() + self.pseudo_jacobian().T))[0]


@dataclass(frozen=True)
class LQResult:
    """An exact equilibrium of an LQ game (:func:`solve_lq`).

    Attributes
    ----------
    z : numpy.ndarray
        The equilibrium (zeros when not solved).
    status : str
        ``"solved"``, ``"infeasible"`` (Lemke's ray on a monotone game: no
        equilibrium), ``"ray"`` (ray on a non-monotone game: no conclusion),
        ``"maxiter"`` or ``"singular"``.
    converged : bool
    message : str
    nit : int
        Active-set steps or Lemke pivots.
    method : str
        ``"active-set"`` or ``"lemke"``: the method that produced ``z``.
    shared_prices : numpy.ndarray, shape (m_shared,)
        Common multipliers ``lam_j`` of the shared rows (player ``i`` pays ``lam_j / w_i``).
    own_prices : numpy.ndarray
        Multipliers of all own rows, stacked in player order [player's cost units].
    lower, upper : numpy.ndarray, shape (n,)
        Multipliers of the bounds, stacked [player's cost units].
    weights : numpy.ndarray
        The players' weights ``w_i``.
    game : LQGame
        The game solved (for :attr:`multipliers` and :attr:`kkt_residual`).
    """

    z: np.ndarray
    status: str
    converged: bool
    message: str
    nit: int
    method: str
    shared_prices: np.ndarray
    own_prices: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    weights: np.ndarray
    game: LQGame = field(repr=False, compare=False)

    def __post_init__(self) -> None:
        for name in ("z", "shared_prices", "own_prices", "lower", "upper", "weights"):
            object.__setattr__(self, name, _ro(getattr(self, name)))

    @functools.cached_property
    def kkt_residual(self) -> float:
        """Max over stationarity, primal feasibility and complementarity [units of F and of the rows].

        Recomputed from the game data at ``z`` with these multipliers (on
        first access); ``nan`` when not solved.
        """
        if not self.converged:
            return float("nan")
        return _kkt_residual(self.game, self.z, self.shared_prices, self.own_prices, self.lower,
                             self.upper, self.weights)

    def to_solve_result(self) -> SolveResult:
        """This result as a :class:`gnep.SolveResult` (the common result type), multipliers included.

        ``status``: ``"solved"`` becomes ``"converged"``, ``"maxiter"`` stays,
        ``"infeasible"``, ``"ray"`` and ``"singular"`` become ``"failed"`` (the
        message keeps the original status). ``multipliers`` is
        :attr:`multipliers` when solved, else None; ``residual`` (the
        best-response fixed-point residual of the iterative schemes) is NaN:
        this method's own check is :attr:`kkt_residual`.

        Returns
        -------
        SolveResult
        """
        status = {"solved": "converged", "maxiter": "maxiter"}.get(self.status, "failed")
        return SolveResult(
            z=self.z, converged=status == "converged", status=status,
            message=f"{self.status}: {self.message}", nit=self.nit, method=f"lq-{self.method}",
            multipliers=self.multipliers if self.converged else None,
        )

    @functools.cached_property
    def multipliers(self) -> tuple[PlayerMultipliers, ...]:
        """Per player, the multipliers of every constraint (:class:`PlayerMultipliers`)."""
        lq = self.game
        involved = lq.involvement()
        out = []
        start = 0
        for i, (nm, s) in enumerate(zip(lq.names, lq.slices, strict=True)):
            m_i = lq.A[i].shape[0]
            out.append(PlayerMultipliers(
                nm, np.where(involved[:, i], self.shared_prices / self.weights[i], 0.0),
                self.own_prices[start: start + m_i], self.lower[s], self.upper[s],
            ))
            start += m_i
        return tuple(out)


def _weights(lq: LQGame, weights: Any | None) -> np.ndarray:
    if weights is None:
        return np.ones(lq.n_players)
    w = np.asarray(weights, dtype=float).reshape(-1)
    if w.shape != (lq.n_players,) or not np.all(np.isfinite(w)) or np.any(w <= 0.0):
        raise InvalidInputError(
            f"weights={np.asarray(weights).tolist()} must be {lq.n_players} finite positive numbers"
        )
    return w


def _kkt_residual(lq: LQGame, z: np.ndarray, shared: np.ndarray, own: np.ndarray,
                  mu_lo: np.ndarray, mu_up: np.ndarray, w: np.ndarray) -> float:
    """Max of stationarity, feasibility and complementarity of ``z`` (per-player units)."""
    owner = np.repeat(np.arange(lq.n_players), lq.sizes)
    F = lq.pseudo_jacobian() @ z + lq.offset()
    P = lq.involvement().T * (shared[None, :] / w[:, None])  # (N, m_shared) per-player prices
    A_own, b_own, _ = lq.own_rows()
    stat = F + np.sum(lq.A_shared.T * P[owner], axis=1) + A_own.T @ own - mu_lo + mu_up
    slack_sh = lq.b_shared - lq.A_shared @ z
    slack_own = b_own - A_own @ z
    lo_gap = np.where(np.isfinite(lq.lower), z - lq.lower, 0.0)
    up_gap = np.where(np.isfinite(lq.upper), lq.upper - z, 0.0)
    parts = [np.abs(stat), -slack_sh, -slack_own, -lo_gap, -up_gap, np.abs(P * slack_sh),
             np.abs(own * slack_own), np.abs(mu_lo * lo_gap), np.abs(mu_up * up_gap)]
    return max(0.0, *(float(np.max(p, initial=0.0)) for p in parts))


@dataclass(frozen=True)
class _ActiveSetSystem:
    """The data of :func:`_box_active_set` that depend only on the game and the weights."""

    K: np.ndarray  # [[J, G^T], [G, 0]]
    rhs: np.ndarray  # (-r, h)
    r: np.ndarray
    h: np.ndarray
    lo: np.ndarray
    up: np.ndarray
    ztol: float
    jscale: float
    rscale: float


def _active_set_system(J: np.ndarray, r: np.ndarray, lo: np.ndarray, up: np.ndarray,
                       G: np.ndarray, h: np.ndarray) -> _ActiveSetSystem:
    n, m = r.shape[0], G.shape[0]
    finite = np.concatenate([lo[np.isfinite(lo)], up[np.isfinite(up)], h])
    # The whole KKT matrix once; each step takes the rows and columns of the free
    # variables and active rows from it (two fancy indexings instead of four np.ix_).
    K = np.zeros((n + m, n + m))
    K[:n, :n] = J
    K[:n, n:] = G.T
    K[n:, :n] = G
    return _ActiveSetSystem(
        K, np.concatenate([-r, h]), r, h, lo, up,
        1e-9 * (1.0 + float(np.max(np.abs(finite), initial=0.0))),
        float(np.max(np.abs(J), initial=0.0)) + float(np.max(np.abs(G), initial=0.0)),
        1.0 + float(np.max(np.abs(r), initial=0.0)),
    )


def _box_active_set(
    sys_: _ActiveSetSystem, maxiter: int,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, int] | None:
    """Exact active-set method on the box- and row-constrained KKT system (Newton on the min-map).

    Each variable is free or held at a bound, each row active or not; one
    dense solve of ``[[J_FF, G_AF^T], [G_AF, 0]]`` per step, then variables
    leaving their box are fixed, bound multipliers of the wrong sign free
    their variable, rows with a negative multiplier drop out and violated
    rows enter. Returns ``(z, lam, mu_lower, mu_upper, steps)`` or None on a
    repeated state, a singular system or the step limit (the caller then
    uses Lemke's method).
    """
    K_full, rhs_full, r, h, lo, up = sys_.K, sys_.rhs, sys_.r, sys_.h, sys_.lo, sys_.up
    ztol, jscale, rscale = sys_.ztol, sys_.jscale, sys_.rscale
    n, m = r.shape[0], h.shape[0]
    state = np.zeros(n, dtype=np.int8)  # 0 free, -1 at lower, +1 at upper
    act = np.zeros(m, dtype=bool)
    seen: set[bytes] = set()
    for step in range(1, maxiter + 1):
        key = state.tobytes() + act.tobytes()
        if key in seen:
            return None
        seen.add(key)
        free = state == 0
        sel = np.concatenate([free, act])
        z = np.where(state < 0, lo, np.where(state > 0, up, 0.0))
        x = np.concatenate([z, np.zeros(m)])
        rows = K_full[sel]
        if rows.shape[0]:
            try:
                x[sel] = np.linalg.solve(rows[:, sel], rhs_full[sel] - rows[:, :n] @ z)
            except np.linalg.LinAlgError:
                return None
        z, lam = x[:n], x[n:]
        size = float(np.max(np.abs(x), initial=0.0))
        if jscale * size > GROWTH_LIMIT * (rscale + jscale * ztol / 1e-9):
            return None  # a nearly singular system: its signs are round-off
        kx = K_full @ x
        grad = kx[:n] + r
        slack = h - kx[n:]
        gtol = 1e-9 * (rscale + jscale * size)
        below = free & (z < lo - ztol)
        above = free & (z > up + ztol)
        wrong = ((state < 0) & (grad < -gtol)) | ((state > 0) & (grad > gtol))
        neg = act & (lam < -gtol)
        violated = ~act & (slack < -ztol)
        if not (below.any() or above.any() or wrong.any() or neg.any() or violated.any()):
            z = np.clip(z, lo, up)
            lam = np.maximum(lam, 0.0)
            mu_lo = np.where(state < 0, np.maximum(grad, 0.0), 0.0)
            mu_up = np.where(state > 0, np.maximum(-grad, 0.0), 0.0)
            return z, lam, mu_lo, mu_up, step
        state[below] = -1
        state[above] = 1
        state[wrong] = 0
        act[neg] = False
        act[violated] = True
    return None


def _lemke_route(
    lq: LQGame, J: np.ndarray, r: np.ndarray, G: np.ndarray, h: np.ndarray, method: str,
    maxiter: int | None,
) -> tuple[Any, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The KKT system as one LCP (module docstring); returns (LCPResult, z, lam, mu_lo, mu_up)."""
    n = lq.n
    lo, up = lq.lower, lq.upper
    # z = d + T y with y >= 0: shift up from a finite lower bound, down from a finite
    # upper bound, or split a free variable into two nonnegative parts.
    d = np.zeros(n)
    cols: list[tuple[int, float]] = []
    for k in range(n):
        if np.isfinite(lo[k]):
            d[k] = lo[k]
            cols.append((k, 1.0))
        elif np.isfinite(up[k]):
            d[k] = up[k]
            cols.append((k, -1.0))
        else:
            cols.extend([(k, 1.0), (k, -1.0)])
    T = np.zeros((n, len(cols)))
    for j, (k, sgn) in enumerate(cols):
        T[k, j] = sgn
    ub_rows = np.flatnonzero(np.isfinite(lo) & np.isfinite(up))
    GG = np.vstack([G, np.eye(n)[ub_rows]])
    hh = np.concatenate([h, up[ub_rows]])
    p, mg = T.shape[1], GG.shape[0]
    M = np.zeros((p + mg, p + mg))
    M[:p, :p] = T.T @ J @ T
    M[:p, p:] = T.T @ GG.T
    M[p:, :p] = -GG @ T
    q = np.concatenate([T.T @ (J @ d + r), hh - GG @ d])
    res = solve_lcp(q, M, method, maxiter=maxiter)
    y, lam_all = res.u[:p], res.u[p:]
    z = np.clip(d + T @ y, lo, up)
    wy = res.w[:p]
    mu_lo = np.zeros(n)
    mu_up = np.zeros(n)
    for j, (k, sgn) in enumerate(cols):
        if np.isfinite(lo[k]) and sgn > 0:
            mu_lo[k] = wy[j]
        elif not np.isfinite(lo[k]) and np.isfinite(up[k]):
            mu_up[k] = wy[j]
    mu_up[ub_rows] = lam_all[G.shape[0]:]
    return res, z, lam_all[: G.shape[0]], mu_lo, mu_up


def solve_lq(lq: LQGame, *, weights: Any | None = None, method: str = "auto",
             maxiter: int | None = None) -> LQResult:
    """The variational (or normalized) equilibrium of an LQ game, exactly, with multipliers.

    Parameters
    ----------
    lq : LQGame
    weights : array_like, shape (N,), optional
        Positive player weights of Rosen's normalized equilibrium; player
        ``i``'s shared prices are ``lam / w_i``. Default all 1: the
        variational equilibrium (common prices).
    method : {"auto", "active-set", "lemke"}, optional
        ``"active-set"``: Newton's method on the min-map of the box- and
        row-constrained KKT system (one dense solve per step, exact on its
        final active set); ``"lemke"``: the whole KKT system as one LCP
        (module docstring) solved by :func:`gnep.lcp.lemke`, which for a
        monotone game finds the equilibrium or proves there is none;
        ``"auto"``: the active set, and Lemke if it stalls.
    maxiter : int, optional
        Step limit (active set: default 50 steps; Lemke: default ``50 (m + 1)`` pivots).

    Returns
    -------
    LQResult
        Non-convergence is reported in ``status``, not raised.

    Raises
    ------
    InvalidInputError
        Not an :class:`LQGame`, bad weights or an unknown method.

    Examples
    --------
    >>> harker = LQGame([[[2.0]], [[2.0]]], [[[8 / 3]], [[5 / 4]]], [[-34.0], [-24.25]],
    ...                 [0, 0], [10, 10], A_shared=[[1, 1]], b_shared=[15])
    >>> solve_lq(harker).z.round(12).tolist()
    [5.0, 9.0]
    """
    if not isinstance(lq, LQGame):
        raise InvalidInputError(f"lq={lq!r} must be a gnep.lq.LQGame")
    if method not in LCP_METHODS:
        raise InvalidInputError(f"method={method!r} is not one of {list(LCP_METHODS)}")
    w = _weights(lq, weights)
    wvar, J, r, G, h = lq._kkt_data(w, weights is None)
    found = None
    steps = 0
    if method != "lemke":
        if weights is None:
            if "active_set" not in lq._cache:
                lq._cache["active_set"] = _active_set_system(J, r, lq.lower, lq.upper, G, h)
            system = lq._cache["active_set"]
        else:
            system = _active_set_system(J, r, lq.lower, lq.upper, G, h)
        found = _box_active_set(system, 50 if maxiter is None else int(maxiter))
    if found is not None:
        z, lam, mu_lo, mu_up, steps = found
        used, message = "active-set", f"active set found in {steps} steps"
    elif method == "active-set":
        return _failed(lq, w, "maxiter", "the active-set method did not settle (repeated set, "
                       "singular system or step limit); try method='lemke'", 50, "active-set")
    else:
        res, z, lam, mu_lo, mu_up = _lemke_route(lq, J, r, G, h, "lemke", maxiter)
        used, message = "lemke", res.message
        if method == "auto":
            message += " (the active-set method did not settle first)"
        if not res.converged:
            status = res.status
            if status == "ray":
                if lq.is_monotone():
                    status = "infeasible"
                    message += "; the game is monotone, so it has no variational/normalized equilibrium"
                else:
                    message += "; the game is not monotone, so the ray proves nothing"
            return _failed(lq, w, status, message, res.nit, "lemke")
        steps = res.nit
    ms = lq.A_shared.shape[0]
    lam_sh = lam[:ms]
    # Own rows and bounds belong to one player each: divide by that player's weight.
    own = lam[ms:] / w[lq.own_rows()[2]] if lam.shape[0] > ms else np.zeros(0)
    mu_lo = mu_lo / wvar
    mu_up = mu_up / wvar
    return LQResult(z, "solved", True, message, steps, used, lam_sh, own, mu_lo, mu_up, w, lq)


def _failed(lq: LQGame, w: np.ndarray, status: str, message: str, nit: int, method: str) -> LQResult:
    ms, mo = lq.A_shared.shape[0], lq.own_rows()[0].shape[0]
    return LQResult(np.zeros(lq.n), status, False, message, nit, method, np.zeros(ms), np.zeros(mo),
                    np.zeros(lq.n), np.zeros(lq.n), w, lq)


def random_lq_game(
    n_players: int,
    size: int = 1,
    *,
    rng: np.random.Generator | int | None = None,
    coupling: float = 0.3,
    shared_rows: int = 0,
    lower: float = 0.0,
    upper: float = 10.0,
) -> LQGame:
    """A random strongly monotone LQ game (for tests and benchmarks).

    ``Q_i = B_i B_i^T + k I`` (positive definite), couplings ``C_i`` with
    entries ``N(0, coupling^2 / N)`` so that ``J + J^T`` stays positive
    definite for ``coupling`` well below 1, ``c_i ~ N(-5, 2^2)`` (players
    want to produce), bounds ``[lower, upper]``, and ``shared_rows``
    capacity rows with nonnegative coefficients and a right-hand side of
    about a third of what the players would use unconstrained.

    Parameters
    ----------
    n_players : int
    size : int, optional
        Variables per player.
    rng : numpy.random.Generator or int, optional
        Seed or generator.
    coupling : float, optional
    shared_rows : int, optional
    lower, upper : float, optional
        Bounds of every variable.

    Returns
    -------
    LQGame

    Raises
    ------
    InvalidInputError
        Non-positive ``n_players`` or ``size``.
    """
    if n_players < 1 or size < 1:
        raise InvalidInputError(f"n_players={n_players} and size={size} must be positive")
    gen = np.random.default_rng(rng)
    n = n_players * size
    Qs, Cs, cs = [], [], []
    for _ in range(n_players):
        B = gen.normal(size=(size, size))
        Qs.append(B @ B.T / size + size * np.eye(size))
        Cs.append(gen.normal(scale=coupling / np.sqrt(n_players), size=(size, n - size)))
        cs.append(gen.normal(-5.0, 2.0, size=size))
    A_sh = b_sh = None
    if shared_rows:
        A_sh = gen.uniform(0.5, 1.5, size=(shared_rows, n))
        b_sh = A_sh.sum(axis=1) * 0.3 * min(upper, 5.0)
    return LQGame(Qs, Cs, cs, np.full(n, lower), np.full(n, upper), A_shared=A_sh, b_shared=b_sh)

