"""Newton's method on the concatenated KKT system of a smooth GNEP, with multipliers.

Every player's constraints are written as rows ``g_k(z) <= 0``: the bounds
of its :class:`~gnep.sets.Box` or :class:`~gnep.sets.Polyhedron` and the
polyhedron's rows ``A(z) z_i - b(z) <= 0`` (parametric data allowed). With
player weights ``w_i > 0`` (all 1 unless given) and scaled multipliers
``nu`` the KKT system of all players at once is

    L(z, nu) = W F(z) + sum_k nu_k * mask_k(grad g_k(z)) = 0,
    nu_k >= 0,  -g_k(z) >= 0,  nu_k g_k(z) = 0,

where ``mask_k`` keeps the gradient's entries in the block of the player
that owns row ``k`` (an own row) or in every block (a *shared* row with
one common multiplier). The complementarity conditions are replaced by the
Fischer–Burmeister equation ``phi(nu_k, -g_k(z)) = 0`` with
``phi(a, b) = sqrt(a^2 + b^2) - a - b``, which holds iff ``a >= 0``,
``b >= 0``, ``a b = 0``. The square system ``Phi(z, nu) = 0`` is
semismooth and is solved by the semismooth Newton method with an Armijo
line search on the merit ``Psi = 0.5 ||Phi||^2``, falling back to the
steepest-descent direction ``-grad Psi`` when the Newton direction is not
a sufficient descent direction (De Luca, Facchinei & Kanzow, *Math.
Programming* 75, 1996; the GNEP form: Facchinei & Kanzow, *4OR* 5, 2007).

Concepts (``variational``):

* ``False`` (default): a generalized Nash equilibrium. Each player's own
  set is used as declared (with a parametric set, its rows carry the
  coupling), each row with the player's own multiplier.
* ``True``: the variational (``weights`` all 1) or Rosen-normalized
  equilibrium of the game's jointly convex ``shared_constraint`` (a
  constant :class:`~gnep.sets.Polyhedron`): its rows get one common price
  ``lam_j``, player ``i`` pays ``lam_j / w_i``; its bounds are per
  variable; the players' own (parametric) sets are not used, since by
  :class:`gnep.Game`'s convention they are slices of the shared set.

Derivatives: the players' ``grad`` (or gnep's finite differences) for
``F``; ``jacobian`` for ``dF/dz`` if given, else central finite
differences of ``F``; constant polyhedra have exact row gradients,
parametric ones central differences, and the second-order terms of the
rows enter the Newton matrix (by differences) only for blocks whose row
gradients change between two points. Derivatives only shape the Newton
step: convergence is judged on ``Phi`` itself. Convergence is local
(fast near a solution whose KKT Jacobian is nonsingular); a point with
small ``Psi`` is a KKT point, which is an equilibrium when every player is
convex, so check it with :func:`gnep.verify`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from .exceptions import InvalidInputError
from .game import FD_STEP, Game
from .multipliers import PlayerMultipliers
from .results import SolveResult
from .sets import Box, Polyhedron

__all__ = ["KKTResult", "solve_kkt"]

#: Armijo constant and backtracking factor of the line search.
ARMIJO: float = 1e-4
BACKTRACK: float = 0.5
#: Newton direction accepted if ``grad Psi . d <= -DESCENT * ||d||^2.1`` (else steepest descent).
DESCENT: float = 1e-8


def _ro(a: Any) -> np.ndarray:
    arr = np.array(a, dtype=float, copy=True)
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True)
class KKTResult:
    """Result of :func:`solve_kkt`.

    Attributes
    ----------
    z : numpy.ndarray
        Last iterate.
    status : str
        ``"converged"`` (``||Phi||_inf <= tol``), ``"maxiter"`` or
        ``"stalled"`` (the line search found no decrease: a local minimum of
        ``Psi`` that is not a solution, or a kink).
    converged : bool
    message : str
    nit : int
        Newton iterations.
    multipliers : tuple of PlayerMultipliers
        Per player (in the player's cost units; for ``variational=True``
        the shared prices are ``lam / w_i``, 0 for rows that do not involve
        the player; for a GNE the rows of a parametric own set are ``own``).
    shared_prices : numpy.ndarray
        Common prices ``lam`` of the shared rows (``variational=True``; empty otherwise).
    residual : float
        ``||Phi(z, nu)||_inf`` at the last iterate (stationarity [units of
        ``w F``] and Fischer–Burmeister complementarity [units of the rows]).
    merit_history : tuple of float
        ``Psi`` at every iterate.
    variational : bool
        Which KKT system was solved.
    weights : numpy.ndarray
    """

    z: np.ndarray
    status: str
    converged: bool
    message: str
    nit: int
    multipliers: tuple[PlayerMultipliers, ...]
    shared_prices: np.ndarray
    residual: float
    merit_history: tuple[float, ...]
    variational: bool
    weights: np.ndarray

    def __post_init__(self) -> None:
        for name in ("z", "shared_prices", "weights"):
            object.__setattr__(self, name, _ro(getattr(self, name)))

    def to_solve_result(self) -> SolveResult:
        """This result as a :class:`gnep.SolveResult` (the common result type), multipliers included.

        The statuses (``"converged"``, ``"maxiter"``, ``"stalled"``) carry
        over; ``multipliers`` is :attr:`multipliers` when converged, else None
        (the last iterate's multipliers stay here); ``residual`` (the
        best-response fixed-point residual of the iterative schemes) is NaN:
        this method's own measure is :attr:`residual`.

        Returns
        -------
        SolveResult
        """
        return SolveResult(
            z=self.z, converged=self.converged, status=self.status, message=self.message,
            nit=self.nit, method="kkt-newton",
            multipliers=self.multipliers if self.converged else None,
        )


@dataclass
class _Rows:
    """Constraint rows g(z) <= 0 of one block and where their multipliers go."""

    evaluate: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]  # z -> (g, Jg (m, n))
    player: int  # -1: a shared block (common multiplier)
    kinds: list[tuple[str, int]]  # per row: ("lower"|"upper"|"own"|"shared", index)
    constant: bool


def _fd_jacobian(fun: Callable[[np.ndarray], np.ndarray], z: np.ndarray, m: int) -> np.ndarray:
    jac = np.zeros((m, z.shape[0]))
    for k in range(z.shape[0]):
        h = FD_STEP * max(1.0, abs(z[k]))
        zp, zm = z.copy(), z.copy()
        zp[k] += h
        zm[k] -= h
        jac[:, k] = (fun(zp) - fun(zm)) / (zp[k] - zm[k])
    return jac


def _looks_affine(block: _Rows, z: np.ndarray) -> bool:
    """Whether a parametric block's row gradients are the same at ``z`` and at a shifted point.

    Used only to skip the second-order terms of the Newton matrix: a wrong
    answer costs convergence speed, never correctness (the stop rule is on ``Phi``).
    """
    shift = 0.1 * np.maximum(1.0, np.abs(z)) * np.where(np.arange(z.shape[0]) % 2 == 0, 1.0, -0.7)
    j0 = block.evaluate(z)[1]
    j1 = block.evaluate(z + shift)[1]
    return bool(np.allclose(j0, j1, rtol=1e-6, atol=1e-8 * max(1.0, float(np.max(np.abs(j0), initial=0.0)))))


def _bound_rows(lower: np.ndarray, upper: np.ndarray, cols: np.ndarray, n: int,
                player: int) -> _Rows | None:
    """Rows lower - z <= 0 and z - upper <= 0 over the columns ``cols`` (finite bounds only)."""
    lo_idx = np.flatnonzero(np.isfinite(lower))
    up_idx = np.flatnonzero(np.isfinite(upper))
    if lo_idx.size + up_idx.size == 0:
        return None
    jac = np.zeros((lo_idx.size + up_idx.size, n))
    jac[np.arange(lo_idx.size), cols[lo_idx]] = -1.0
    jac[lo_idx.size + np.arange(up_idx.size), cols[up_idx]] = 1.0
    jac.setflags(write=False)
    lo_v, up_v = lower[lo_idx], upper[up_idx]
    lo_c, up_c = cols[lo_idx], cols[up_idx]

    def evaluate(z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return np.concatenate([lo_v - z[lo_c], z[up_c] - up_v]), jac

    kinds = [("lower", int(k)) for k in lo_idx] + [("upper", int(k)) for k in up_idx]
    return _Rows(evaluate, player, kinds, True)


def _polyhedron_rows(fset: Polyhedron, sl: slice, n: int, player: int, kind: str) -> _Rows | None:
    """Rows A(z) z_s - b(z) <= 0 of a (possibly parametric) polyhedron over the slice ``sl``."""
    data0 = fset.data(np.zeros(n) if fset.parametric else None)
    if data0["A_eq"].shape[0]:
        raise InvalidInputError(
            "solve_kkt does not handle equality rows (A_eq) yet; write each as two inequalities"
        )
    m = data0["A"].shape[0]
    if m == 0:
        return None
    kinds = [(kind, j) for j in range(m)]
    if not fset.parametric:
        jac = np.zeros((m, n))
        jac[:, sl] = data0["A"]
        jac.setflags(write=False)
        A, b = data0["A"], data0["b"]

        def evaluate(z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            return A @ z[sl] - b, jac

        return _Rows(evaluate, player, kinds, True)

    def g(z: np.ndarray) -> np.ndarray:
        d = fset.data(z)
        return d["A"] @ z[sl] - d["b"]

    def evaluate_p(z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return g(z), _fd_jacobian(g, z, m)

    return _Rows(evaluate_p, player, kinds, False)


def _blocks(game: Game, variational: bool) -> list[_Rows]:
    n = game.n
    blocks: list[_Rows | None] = []
    if variational:
        shared = game.shared_constraint
        if not isinstance(shared, Polyhedron | Box):
            raise InvalidInputError(
                "variational=True needs the game's shared_constraint as a constant gnep.Polyhedron "
                f"(or Box); got {type(shared).__name__}"
            )
        cols = np.arange(n)
        for i, s in enumerate(game.slices):
            blocks.append(_bound_rows(shared.lower[s], shared.upper[s], cols[s], n, i))
        if isinstance(shared, Polyhedron):
            blocks.append(_polyhedron_rows(shared, slice(0, n), n, -1, "shared"))
        return [b for b in blocks if b is not None]
    for i, (p, s) in enumerate(zip(game.players, game.slices, strict=True)):
        fset = p.feasible_set
        if not isinstance(fset, Box | Polyhedron):
            raise InvalidInputError(
                f"player {p.name!r}: solve_kkt needs a Box or Polyhedron feasible set (rows it can "
                f"differentiate); got {type(fset).__name__}"
            )
        blocks.append(_bound_rows(fset.lower, fset.upper, np.arange(s.start, s.stop), n, i))
        if isinstance(fset, Polyhedron):
            blocks.append(_polyhedron_rows(fset, s, n, i, "own"))
    return [b for b in blocks if b is not None]


def _fischer_burmeister(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """phi(a, b) and an element (da, db) of its generalized gradient."""
    r = np.hypot(a, b)
    phi = r - a - b
    kink = r == 0.0
    rs = np.where(kink, 1.0, r)
    # At the kink every (xi - 1, rho - 1) with xi^2 + rho^2 <= 1 is in the generalized
    # Jacobian; (1/sqrt 2, 1/sqrt 2) keeps both partial derivatives nonzero.
    da = np.where(kink, np.sqrt(0.5), a / rs) - 1.0
    db = np.where(kink, np.sqrt(0.5), b / rs) - 1.0
    return phi, da, db


def solve_kkt(
    game: Game,
    z0: Any,
    *,
    variational: bool = False,
    weights: Any | None = None,
    tol: float = 1e-10,
    maxiter: int = 100,
    jacobian: Callable[[np.ndarray], np.ndarray] | None = None,
) -> KKTResult:
    """Solve the players' concatenated KKT system by semismooth Newton (Fischer–Burmeister).

    Parameters
    ----------
    game : Game
        Players with :class:`~gnep.sets.Box` or :class:`~gnep.sets.Polyhedron`
        sets (parametric allowed) and smooth costs.
    z0 : array_like, shape (n,)
        Start (multipliers start at 0).
    variational : bool, optional
        Solve for the variational / normalized equilibrium of the game's
        ``shared_constraint`` (see the module docstring).
    weights : array_like, shape (N,), optional
        Positive player weights of the normalized equilibrium (default 1).
        For a GNE (``variational=False``) they only rescale the equations.
    tol : float, optional
        Stop when ``||Phi||_inf <= tol * max(1, ||F(z0)||_inf)``.
    maxiter : int, optional
    jacobian : callable, optional
        ``jacobian(z) -> (n, n)``: the Jacobian of the pseudo-gradient
        ``F``; default finite differences.

    Returns
    -------
    KKTResult
        Non-convergence is reported in ``status``, not raised.

    Raises
    ------
    InvalidInputError
        Bad arguments, a set the method cannot write as rows
        (:class:`~gnep.sets.CvxpySet`, equality rows), or ``variational=True``
        without a polyhedral ``shared_constraint``.

    Examples
    --------
    >>> from gnep.examples import harker
    >>> res = solve_kkt(harker().game, [0.0, 0.0], variational=True)
    >>> res.status, res.z.round(8).tolist(), res.shared_prices.round(8).tolist()
    ('converged', [5.0, 9.0], [0.0])
    """
    if not isinstance(game, Game):
        raise InvalidInputError(f"game={game!r} must be a gnep.Game")
    z = game.check_z(z0, "z0")
    if not (isinstance(tol, float | int) and tol > 0 and np.isfinite(tol)):
        raise InvalidInputError(f"tol={tol!r} must be a positive finite number")
    if isinstance(maxiter, bool) or not isinstance(maxiter, int) or maxiter < 0:
        raise InvalidInputError(f"maxiter={maxiter!r} must be a nonnegative integer")
    N, n = game.n_players, game.n
    if weights is None:
        w = np.ones(N)
    else:
        w = np.asarray(weights, dtype=float).reshape(-1)
        if w.shape != (N,) or not np.all(np.isfinite(w)) or np.any(w <= 0):
            raise InvalidInputError(f"weights={np.asarray(weights).tolist()} must be {N} positive numbers")
    if variational and game.shared_constraint is None:
        raise InvalidInputError("variational=True needs a game with a shared_constraint")
    wvar = np.repeat(w, [p.size for p in game.players])
    blocks = _blocks(game, variational)
    sizes = [len(b.kinds) for b in blocks]
    p_rows = int(sum(sizes))
    offsets = np.concatenate([[0], np.cumsum(sizes)]).astype(int)
    masks = np.zeros((p_rows, n))
    for b, o, m in zip(blocks, offsets[:-1], sizes, strict=True):
        if b.player < 0:
            masks[o: o + m] = 1.0
        else:
            masks[o: o + m, game.slices[b.player]] = 1.0
    affine = all(b.constant or _looks_affine(b, z) for b in blocks)

    def rows(zz: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        gs, js = [np.zeros(0)], [np.zeros((0, n))]
        for b in blocks:
            g, jg = b.evaluate(zz)
            gs.append(g)
            js.append(jg)
        return np.concatenate(gs), np.vstack(js)

    def phi(x: np.ndarray) -> tuple[np.ndarray, Any]:
        zz, nu = x[:n], x[n:]
        g, jg = rows(zz)
        fb, da, db = _fischer_burmeister(nu, -g)
        # Stationarity sees each row only in its owner's block(s); complementarity sees all of g.
        return np.concatenate([wvar * game.pseudo_gradient(zz) + (jg * masks).T @ nu, fb]), (jg, da, db)

    def newton_matrix(x: np.ndarray, parts: Any) -> np.ndarray:
        zz, nu = x[:n], x[n:]
        jg, da, db = parts
        H = np.zeros((n + p_rows, n + p_rows))
        if jacobian is not None:
            jf = np.asarray(jacobian(zz), dtype=float)
            if jf.shape != (n, n) or not np.all(np.isfinite(jf)):
                raise InvalidInputError(f"jacobian returned shape {jf.shape} or non-finite values; expected ({n}, {n})")
        else:
            jf = _fd_jacobian(game.pseudo_gradient, zz, n)
        H[:n, :n] = wvar[:, None] * jf
        if not affine:
            # Second-order terms of curved rows: differences of sum_k nu_k grad g_k.
            H[:n, :n] += _fd_jacobian(lambda y: (rows(y)[1] * masks).T @ nu, zz, n)
        H[:n, n:] = (jg * masks).T
        H[n:, :n] = -db[:, None] * jg
        H[n:, n:] = np.diag(da)
        return H

    x = np.concatenate([z, np.zeros(p_rows)])
    Phi, parts = phi(x)
    scale = max(1.0, float(np.max(np.abs(game.pseudo_gradient(z)), initial=0.0)))
    target = tol * scale
    psi = 0.5 * float(Phi @ Phi)
    history = [psi]
    status, message, nit = "maxiter", f"||Phi|| above {target:.3g} after {maxiter} iterations", maxiter
    for it in range(maxiter + 1):
        if float(np.max(np.abs(Phi), initial=0.0)) <= target:
            status, message, nit = "converged", f"||Phi||_inf <= {target:.3g} after {it} iterations", it
            break
        if it == maxiter:
            break
        H = newton_matrix(x, parts)
        grad_psi = H.T @ Phi
        try:
            d = np.linalg.solve(H, -Phi)
            if not np.all(np.isfinite(d)) or grad_psi @ d > -DESCENT * float(np.linalg.norm(d)) ** 2.1:
                d = -grad_psi
        except np.linalg.LinAlgError:
            d = -grad_psi
        slope = float(grad_psi @ d)
        t = 1.0
        accepted = False
        for _ in range(40):
            x_new = x + t * d
            Phi_new, parts_new = phi(x_new)
            psi_new = 0.5 * float(Phi_new @ Phi_new)
            if psi_new <= psi + ARMIJO * t * slope:
                accepted = True
                break
            t *= BACKTRACK
        if not accepted:
            status, message, nit = "stalled", (
                f"the line search found no decrease of Psi = {psi:.3g} at iteration {it} (a local "
                "minimum of the merit that is not a KKT point, or a kink); try another start"
            ), it
            break
        x, Phi, parts, psi = x_new, Phi_new, parts_new, psi_new
        history.append(psi)
    z = x[:n]
    nu = np.maximum(x[n:], 0.0)  # FB keeps nu >= 0 at a solution; remove round-off below 0
    mult, shared = _split_multipliers(game, blocks, offsets, nu, w, variational)
    return KKTResult(z, status, status == "converged", message, nit, mult, shared,
                     float(np.max(np.abs(Phi), initial=0.0)), tuple(history), variational, w)


def _split_multipliers(
    game: Game, blocks: list[_Rows], offsets: np.ndarray, nu: np.ndarray, w: np.ndarray,
    variational: bool,
) -> tuple[tuple[PlayerMultipliers, ...], np.ndarray]:
    N = game.n_players
    lower = [np.zeros(p.size) for p in game.players]
    upper = [np.zeros(p.size) for p in game.players]
    own: list[list[float]] = [[] for _ in range(N)]
    shared = np.zeros(0)
    shared_jac = None
    for b, o in zip(blocks, offsets[:-1], strict=True):
        vals = nu[o: o + len(b.kinds)]
        if b.player < 0:
            shared = vals.copy()
            shared_jac = b.evaluate(np.zeros(game.n))[1]
            continue
        for (kind, idx), v in zip(b.kinds, vals, strict=True):
            if variational:
                # Shared-set bounds are indexed within the owner's slice.
                target = lower if kind == "lower" else upper
                target[b.player][idx] = v / w[b.player]
            elif kind == "lower":
                lower[b.player][idx] = v / w[b.player]
            elif kind == "upper":
                upper[b.player][idx] = v / w[b.player]
            else:
                own[b.player].append(v / w[b.player])
    out = []
    for i, (p, s) in enumerate(zip(game.players, game.slices, strict=True)):
        if shared_jac is not None:
            involved = np.any(shared_jac[:, s] != 0.0, axis=1)
            sh = np.where(involved, shared / w[i], 0.0)
        else:
            sh = np.zeros(0)
        out.append(PlayerMultipliers(p.name, sh, np.array(own[i]), lower[i], upper[i]))
    return tuple(out), shared
