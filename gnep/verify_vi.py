"""Projections in each player's own scales, and the variational test, for :func:`gnep.verify`.

:func:`gnep.verify` measures first-order stationarity by the natural map
``h = proj_{S(z), D}(z - D^{-1} F(z))`` in the diagonal metric ``D_k = Delta_i /
w_k^2`` (each block in its owner's scales, see :mod:`gnep.verify`). The
projections are computed in units of the widths ``w``, where a polyhedron's QP
and a cvxpy set's conic program are well conditioned however the variables and
costs are scaled (the solvers' tolerances are absolute). ``variational`` asks
the same of the shared set ``X``; where the projection's metric is too
ill-conditioned to answer (players' cost scales ``1e8`` apart), the KKT side,
:mod:`gnep.prices` (common prices fitting every player's stationarity in its
own scales), decides.

The functions here are verify's internals; the module holds them apart from the
report so that each file stays readable.
"""

from __future__ import annotations

from typing import Any

import cvxpy as cp
import numpy as np

from gnep.certify import interval, parametric_magnitude, round_off
from gnep.exceptions import GNEPError, InfeasibleError
from gnep.game import Game
from gnep.prices import SharedPrices
from gnep.sets import Box, CvxpySet, Polyhedron

__all__: list[str] = []


def _metric(game: Game, lines: list[Any]) -> np.ndarray:
    """Diagonal metric ``D_k = Delta_i / w_k^2`` (each block in its owner's scales)."""
    out = np.empty(game.n)
    for sl, line in zip(game.slices, lines, strict=True):
        delta = line.scales.cost_range
        # Delta = 0 means a zero gradient and a flat cost: any positive weight has the
        # same fixed points; 1 / w^2 keeps the step in the block's units.
        out[sl] = (delta if delta > 0.0 else 1.0) / line.scales.width ** 2
    return out


def _block_residuals(
    game: Game, z: np.ndarray, F: np.ndarray, h: np.ndarray, free: np.ndarray,
    weights: np.ndarray, lines: list[Any],
) -> None:
    for k, (sl, line) in enumerate(zip(game.slices, lines, strict=True)):
        f = free[sl]
        d = (z - h)[sl][f]
        w = line.scales.width[f]
        # A step below the round-off of the numbers that define it is no evidence: the
        # projection is computed from z_k and h_k and, for a parametric set, from the
        # others' variables (x2 <= 1 - x1 at x1 = 1 reads x2 <= 0 against x2 = 3e-16).
        ref = np.maximum(np.maximum(np.abs(z[sl][f]), np.abs(h[sl][f])),
                         parametric_magnitude(game.players[k].feasible_set, z))
        resolved = np.maximum(np.abs(d) - round_off(ref), 0.0)
        line.residual = float(np.max(resolved / w, initial=0.0))
        u = float(F[sl][f] @ d) - 0.5 * float(d @ (weights[sl][f] * d))
        delta = line.scales.cost_range
        line.merit = u / delta if delta > 0.0 else 0.0


def _scaled_builder(fset: CvxpySet, w: np.ndarray) -> Any:
    """The builder of ``{u : w * u in fset}`` (the set in units of the widths ``w``)."""

    def builder(u: Any, zz: Any) -> Any:
        return fset.builder(cp.multiply(w, u), zz)

    return builder


def _unit_project(
    fset: Any, z_at: np.ndarray | None, target: np.ndarray, metric: np.ndarray,
    width: np.ndarray, free: np.ndarray, current: np.ndarray, cache: dict[Any, Any],
) -> np.ndarray:
    """``proj_{S, diag(metric)}(target)`` computed in units of the widths.

    Coordinates not in ``free`` stay at ``current``. A projection does not
    change when its metric is multiplied by a constant, so the metric is
    normalized to at most 1; in width units a polyhedron's QP is well conditioned
    however the variables and costs are scaled (Clarabel's tolerances are absolute).
    """
    out = current.copy()
    if not free.any():
        return out
    if isinstance(fset, Box):
        out[free] = np.clip(target[free], fset.lower[free], fset.upper[free])
        return out
    if isinstance(fset, CvxpySet):
        # In width units too: Clarabel's tolerances are absolute, and a disc of radius
        # 1e-6 projected in its own units came back 1e-8 off, a false first-order residual.
        cvx_key = ("cvxpy", id(fset), width.tobytes())
        unit_set = cache.get(cvx_key)
        if unit_set is None:
            unit_set = CvxpySet(_scaled_builder(fset, width.copy()), fset.dim, fset.bounded,
                                parametric=fset.parametric)
            cache[cvx_key] = unit_set
        sub = np.where(free, target, current) / width
        mu = metric * width ** 2
        h = unit_set.project(sub, z_at, np.where(free, mu / np.max(mu[free]), 1.0)) * width
        out[free] = h[free]
        return out
    if not isinstance(fset, Polyhedron):
        sub = np.where(free, target, current)
        h = fset.project(sub, z_at, np.where(free, metric / np.max(metric[free]), 1.0))
        out[free] = h[free]
        return out
    if fset.dim == 1:
        iv = interval(fset, z_at)
        if iv is None:
            raise InfeasibleError(f"the one-dimensional set {fset!r} is empty at z")
        out[0] = min(max(target[0], iv[0]), iv[1])
        return out
    f = free
    wf = width[f]
    key = (id(fset), wf.tobytes(), f.tobytes())
    unit = None if fset.parametric else cache.get(key)
    if unit is None:
        d = fset.data(z_at)
        parts: dict[str, Any] = {}
        for mat, rhs in (("A", "b"), ("A_eq", "b_eq")):
            m = d[mat]
            if m.shape[0]:
                parts[mat] = m[:, f] * wf
                parts[rhs] = d[rhs] - m[:, ~f] @ current[~f]
        unit = Polyhedron(**parts, lower=fset.lower[f] / wf, upper=fset.upper[f] / wf,
                          dim=int(f.sum()))
        if not fset.parametric and f.all() and np.all(np.isfinite(fset.lower)) and np.all(
                np.isfinite(fset.upper)):
            cache[key] = unit  # keeps its own cached QP; constant data, same widths
    mu = metric[f] * wf ** 2
    out[f] = unit.project(target[f] / wf, None, mu / np.max(mu)) * wf
    return out


def _variational(
    game: Game, z: np.ndarray, F: np.ndarray, verdict: str, rel: float, weights: np.ndarray,
    lines: list[Any], prices: SharedPrices | None = None,
) -> tuple[str, float | None, str]:
    shared = game.shared_constraint
    if shared is None:
        if game.is_generalized:
            why = (
                "the game has no jointly convex shared constraint (its coupling is in the "
                "players' own parametric sets), so the variational-equilibrium notion does not apply"
            )
        else:
            why = "a Nash game (no coupling): every NE solves the VI; the notion concerns GNEPs"
        return "not applicable", None, why
    width = np.concatenate([line.scales.width for line in lines])
    coupled = np.ones(game.n, dtype=bool)
    try:
        target = z - F / weights
        if isinstance(shared, Polyhedron):
            # Coordinates in no row of X (an unrelated player) project by a clip, so a
            # player with huge scales cannot degrade the QP of the others.
            d = shared.data()
            coupled = np.zeros(game.n, dtype=bool)
            for mat in (d["A"], d["A_eq"]):
                if mat.shape[0]:
                    coupled |= np.any(mat != 0.0, axis=0)
            h = np.clip(target, shared.lower, shared.upper)
            if coupled.any():
                h = _unit_project(shared, None, target, weights, width, coupled, h,
                                  game._verify_cache)
        else:
            h = _unit_project(shared, None, target, weights, width,
                              np.ones(game.n, dtype=bool), z, game._verify_cache)
    except GNEPError as exc:
        return "not applicable", None, f"projection onto the shared set failed: {exc}"
    vi_residual = float(np.max(np.abs(z - h) / width))
    if verdict == "not an equilibrium":
        return "no", vi_residual, "z is not an equilibrium"
    kkt = ""
    # The prices speak for the coordinates in X's rows only, and only at a point of X (R4):
    # the others project by a clip, exact, whose residual stands on its own.
    outside = _shared_violation(shared, z, width) if isinstance(shared, Polyhedron) else 0.0
    loose = float(np.max(np.abs(z - h)[~coupled] / width[~coupled], initial=0.0))
    if (vi_residual > rel and prices is not None and prices.equal == "yes" and _same_bounds(game)
            and outside <= rel and loose <= rel):
        # The KKT side of the same question, solved in each player's own scales: with
        # players' cost scales 1e8 apart the projection's metric is that ill-conditioned,
        # and its residual is the QP solver's, not the point's.
        kkt = (f" (the projection's residual {vi_residual:.3g} > {rel:g} is not trusted: "
               "prices common to all players fit every player's stationarity within tol, "
               "see prices)")
    if vi_residual > rel and not kkt:
        why = f"VI residual over the shared set {vi_residual:.3g} > {rel:g}"
        if outside > rel:
            why += f" (z violates the shared set by {outside:.3g} of its size)"
        if verdict == "equilibrium":
            why += ": a GNE but not a variational one"
        return "no", vi_residual, why
    if verdict == "equilibrium":
        return "yes", vi_residual, "z solves VI(F, X) over the shared set X" + kkt
    return (
        "inconclusive", vi_residual,
        "z satisfies the VI's fixed-point equation over X, but the equilibrium is not certified"
        + kkt,
    )


def _shared_violation(shared: Polyhedron, z: np.ndarray, width: np.ndarray) -> float:
    """Violation of ``z in X`` relative to X's size (bounds per width, rows per their variation).

    The rows' residuals carry the round-off of ``A z`` and ``b`` (a precision floor,
    as in :func:`gnep.certify.relative_violation`).
    """
    with np.errstate(invalid="ignore", over="ignore"):
        parts = [0.0, float(np.max(np.maximum(shared.lower - z, z - shared.upper) / width))]
    d = shared.data()
    for mat, rhs, eq in ((d["A"], d["b"], False), (d["A_eq"], d["b_eq"], True)):
        if mat.shape[0]:
            r = mat @ z - rhs
            r = np.abs(r) if eq else r
            r = r - round_off(np.abs(mat) @ np.abs(z) + np.abs(rhs))
            scale = np.abs(mat) @ width
            parts.append(float(np.max(r / np.where(scale > 0.0, scale, 1.0))))
    return max(parts)


def _same_bounds(game: Game) -> bool:
    """Whether the shared set's bounds are at least as tight as each player's own.

    The prices use the tighter of the two; only then is their KKT system that of VI(F, X).
    """
    shared = game.shared_constraint
    assert shared is not None
    for p, sl in zip(game.players, game.slices, strict=True):
        fset = p.feasible_set
        if isinstance(fset, Box | Polyhedron) and isinstance(shared, Box | Polyhedron) and (
                np.any(shared.lower[sl] < fset.lower) or np.any(shared.upper[sl] > fset.upper)):
            return False
    return True
