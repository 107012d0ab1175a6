"""Verification report: is a given point a Nash / generalized Nash equilibrium?

:func:`verify` recomputes everything from the game itself (a solver's
"success" flag is never trusted). Every test is made relative to the
tested player's *own* scales (:mod:`gnep.certify`): the width ``w_k`` of
each of its coordinates and the variation ``Delta_i`` of its cost over its
set. Nothing is compared with another player's magnitudes or with an
absolute number in the user's units, so verdicts do not change when a
player's cost is multiplied by a positive constant or shifted, when a
variable and its set are rescaled together, or when an unrelated player is
added.

What a verdict means (``tol`` is the relative tolerance given):

``"equilibrium"``
    ``z`` is feasible (every violation at most ``tol`` of the set's own
    size), and for **every** player i no feasible deviation lowers its cost
    by more than ``eps_i = tol * Delta_i + resolution_i`` [units of player
    i's cost]. This needs a *global* certificate for every player
    (:data:`gnep.certify.CERTIFICATE_KINDS`): a convex cost, where the
    bound ``gain_bound_i`` (linearization / LP dual, independent of the
    best-response solver's accuracy) is at most ``eps_i``; a user's
    closed-form best response, whose gain is at most ``eps_i``; or an exact
    global minimum. When the merit is computed (default), each player's
    first-order stationarity residual is also at most ``tol``.
``"not an equilibrium"``
    Positive evidence: ``z`` is infeasible beyond tolerance; or some
    player has a feasible deviation (the witness, reported) that lowers its
    own cost by more than ``eps_i``, whatever its convexity; or some
    player's scaled natural residual exceeds ``tol`` (a feasible first-order
    descent direction exists, so a strictly better deviation exists, though
    possibly one smaller than ``eps_i``).
``"inconclusive"``
    Neither: some player has only a local certificate (nonconvex or unknown
    convexity: a local best response proves nothing globally, and the
    seeded global search found no better response); a certificate built on
    finite differences, or the closed form of a cost declared nonconvex, that
    no search can challenge (a block beyond ``SEARCH_MAX_SIZE``, a
    ``CvxpySet``); a finite-difference residual whose descent direction does
    not lower the cost (a kink); or a best response, bound or projection
    failed. Never read as "equilibrium".

``variational`` (games with a shared constraint ``X``): ``"yes"`` only when
the verdict is "equilibrium" and ``z`` solves VI(F, X), tested by the
fixed-point residual ``z = proj_{X,D}(z - D^{-1} F(z))`` in the metric
``D_k = Delta_i / w_k^2`` (every positive ``D`` has the same fixed points,
and this one measures each block in its owner's scales), relative residual
at most ``tol`` -- or, for a polyhedral ``X`` whose bounds are the players'
own, when that residual is larger but prices common to all players fit every
player's stationarity within ``tol`` (the VI's KKT conditions, computed in
each player's own scales by :mod:`gnep.prices`; with players' cost scales
``1e8`` apart the projection's metric is too ill-conditioned to trust);
``"no"`` when the residual exceeds ``tol`` (and no common prices fit) or the
verdict is "not an equilibrium"; ``"inconclusive"`` when the residual is within
tolerance but the verdict is "inconclusive". A variational equilibrium is
the normalized equilibrium with equal weights, so this answer (not the
verdict) depends on the players' cost scales relative to each other; it is
unchanged under a common scaling, offsets and variable rescaling.

``prices`` (a polyhedral shared constraint): each player's KKT multipliers of
the shared rows at ``z``, estimated from its own stationarity, with ranges
where they are not unique, and whether they can be chosen equal
(:class:`gnep.prices.SharedPrices`; the theory page, "Prices of the shared
constraint").
"""

from __future__ import annotations

import html
import json
import math
import zlib
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from gnep.certify import (
    FACE_POINTS_MAX_SIZE,
    SEARCH_MAX_SIZE,
    PlayerScales,
    certificate_kind,
    convex_gain_bound,
    empty_at,
    global_search,
    player_scales,
    relative_violation,
    round_off,
)
from gnep.exceptions import GNEPError, InvalidInputError
from gnep.game import Game
from gnep.merit import _check_tol, _free_gradient, nikaido_isoda
from gnep.prices import SharedPrices, estimate_prices
from gnep.results import _jsonable
from gnep.search import descent_point, is_feasible_deviation
from gnep.sets import Polyhedron
from gnep.verify_vi import (
    _block_residuals,
    _metric,
    _shared_violation,
    _unit_project,
    _variational,
)
from gnep.vi import free_mask

__all__ = [
    "CONCEPTS",
    "VARIATIONAL",
    "VERDICTS",
    "PlayerReport",
    "VerificationReport",
    "verify",
]

#: Equilibrium concepts: Nash (no set depends on the others) or generalized Nash.
CONCEPTS: tuple[str, ...] = ("NE", "GNE")
#: Verdicts of :class:`VerificationReport`.
VERDICTS: tuple[str, ...] = ("equilibrium", "not an equilibrium", "inconclusive")
#: Values of :attr:`VerificationReport.variational`.
VARIATIONAL: tuple[str, ...] = ("yes", "no", "inconclusive", "not applicable")


def _readonly(a: Any) -> np.ndarray:
    out = np.array(a, dtype=float, copy=True)
    out.setflags(write=False)
    return out



@dataclass(frozen=True)
class PlayerReport:
    """One player's line of a :class:`VerificationReport`.

    Attributes
    ----------
    name : str
    cost : float
        ``cost_i(z)`` [units of player i's cost].
    best_response_cost : float
        Cost of the best deviation found (best response, exact minimum or
        global search), recomputed with the player's cost (NaN if none).
    deviation_gain : float
        ``cost - best_response_cost``: a gain actually achieved by the
        feasible point ``witness`` (tiny negative round-off clipped to 0).
    feasibility_violation : float
        Violation of ``z_i in S_i(z)`` relative to the set's own size
        (bounds per coordinate width, rows per their variation over the box);
        inf when ``S_i(z)`` is empty (:func:`gnep.certify.empty_at`).
    best_response_status : str
        Status of the library's best response (:data:`gnep.merit.BR_STATUSES`).
    best_response : numpy.ndarray
        The best response computed (read-only).
    tolerance : float
        ``eps_i = tol * cost_range + resolution`` [units of cost].
    message : str
        Method used or why the best response failed.
    certificate : str
        One of :data:`gnep.certify.CERTIFICATE_KINDS`.
    certificate_basis : str
        What the certificate rests on (``"convex=True"``, ``"DCP-convex
        cvxpy cost"``, ``"closed-form best response"``, ...).
    gain_bound : float
        Upper bound on any feasible deviation's gain [units of cost]: the
        convex linearization/dual bound, or the exact gain for "global
        (exact)"; NaN when no bound is available.
    cost_range : float
        ``Delta_i``, the player's cost variation over its set [units of cost].
    residual : float
        First-order stationarity residual relative to the block's widths
        (NaN when the merit was not computed).
    witness : numpy.ndarray
        The feasible deviation achieving ``deviation_gain`` (read-only).
    certified : bool
        Whether this player's part of an "equilibrium" claim holds.
    """

    name: str
    cost: float
    best_response_cost: float
    deviation_gain: float
    feasibility_violation: float
    best_response_status: str
    best_response: np.ndarray = field(default_factory=lambda: np.zeros(0))
    tolerance: float = 0.0
    message: str = ""
    certificate: str = "local only"
    certificate_basis: str = ""
    gain_bound: float = float("nan")
    cost_range: float = float("nan")
    residual: float = float("nan")
    witness: np.ndarray = field(default_factory=lambda: np.zeros(0))
    certified: bool = False

    def __post_init__(self) -> None:
        object.__setattr__(self, "best_response", _readonly(self.best_response))
        object.__setattr__(self, "witness", _readonly(self.witness))

    def to_dict(self) -> dict[str, Any]:
        """Plain-Python dict (NaN/inf become None)."""
        return _jsonable(
            {
                "name": self.name,
                "cost": self.cost,
                "best_response_cost": self.best_response_cost,
                "deviation_gain": self.deviation_gain,
                "feasibility_violation": self.feasibility_violation,
                "best_response_status": self.best_response_status,
                "best_response": self.best_response,
                "tolerance": self.tolerance,
                "message": self.message,
                "certificate": self.certificate,
                "certificate_basis": self.certificate_basis,
                "gain_bound": self.gain_bound,
                "cost_range": self.cost_range,
                "residual": self.residual,
                "witness": self.witness,
                "certified": self.certified,
            }
        )


@dataclass(frozen=True)
class VerificationReport:
    """Result of :func:`verify` (frozen; ``to_dict`` / ``to_json`` for export).

    Attributes
    ----------
    concept : str
        ``"NE"`` or ``"GNE"`` (some feasible set depends on the others, or a
        shared constraint).
    verdict : str
        One of :data:`VERDICTS` (meanings in the module docstring).
    reason : str
        Why.
    players : tuple of PlayerReport
    ni_gap : float
        Sum of the achieved deviation gains (a lower bound on the
        Nikaido–Isoda gap; NaN if a player has no deviation at all).
    regularized_gap : float or None
        Largest per-player Fukushima gap ``u_i(z) / Delta_i`` in the scaled
        metric ``D`` (dimensionless; None if ``merit=False``).
    natural_residual : float or None
        Largest per-player relative residual ``max_k |z_k - h_k| / w_k``,
        ``h = proj_{S(z), D}(z - D^{-1} F(z))`` (None if ``merit=False``).
    variational : str
        One of :data:`VARIATIONAL`.
    variational_residual : float or None
        ``max_k |z_k - h_k| / w_k`` with ``h = proj_{X,D}(z - D^{-1} F(z))``.
    variational_reason : str
    tol : float
        The relative tolerance given.
    tolerances : dict
        ``feasibility``, ``residual``, ``merit``, ``variational`` (all equal
        to ``tol``: relative to each player's own scales) and ``ni`` (the
        sum of the players' ``eps_i``, in mixed units, for reading only).
    z : numpy.ndarray
        The point checked (read-only).
    game : str
        Name of the game.
    merit_status : str or None
        Status of the merit projection (:data:`gnep.merit.MERIT_STATUSES`).
    prices : SharedPrices or None
        For a game with a ``shared_constraint``: each player's prices
        (multipliers) of the shared rows at ``z``, estimated from its own
        stationarity, and whether they are equal (:mod:`gnep.prices`); None
        without a shared constraint (or with ``prices=False``). Equal prices
        are the KKT side of ``variational``.
    """

    concept: str
    verdict: str
    reason: str
    players: tuple[PlayerReport, ...]
    ni_gap: float
    regularized_gap: float | None
    natural_residual: float | None
    variational: str
    variational_residual: float | None
    variational_reason: str
    tol: float
    tolerances: dict[str, float]
    z: np.ndarray
    game: str = ""
    merit_status: str | None = None
    prices: SharedPrices | None = None

    def __post_init__(self) -> None:
        if self.concept not in CONCEPTS:
            raise InvalidInputError(f"concept={self.concept!r}; use one of {CONCEPTS}")
        if self.verdict not in VERDICTS:
            raise InvalidInputError(f"verdict={self.verdict!r}; use one of {VERDICTS}")
        if self.variational not in VARIATIONAL:
            raise InvalidInputError(f"variational={self.variational!r}; use one of {VARIATIONAL}")
        if self.variational == "yes" and self.verdict != "equilibrium":
            raise InvalidInputError(
                f"variational='yes' with verdict={self.verdict!r}: a variational equilibrium "
                "is an equilibrium; use 'inconclusive' or 'no'"
            )
        object.__setattr__(self, "z", _readonly(self.z))
        object.__setattr__(self, "tolerances", dict(self.tolerances))

    @property
    def is_equilibrium(self) -> bool:
        """True iff the verdict is ``"equilibrium"``."""
        return self.verdict == "equilibrium"

    def to_dict(self) -> dict[str, Any]:
        """Plain-Python dict (lists and floats; NaN/inf become None)."""
        out: dict[str, Any] = {
            "game": self.game,
            "concept": self.concept,
            "verdict": self.verdict,
            "reason": self.reason,
            "ni_gap": self.ni_gap,
            "regularized_gap": self.regularized_gap,
            "natural_residual": self.natural_residual,
            "merit_status": self.merit_status,
            "variational": self.variational,
            "variational_residual": self.variational_residual,
            "variational_reason": self.variational_reason,
            "tol": self.tol,
            "tolerances": self.tolerances,
            "z": self.z,
            "players": [p.to_dict() for p in self.players],
            "prices": None if self.prices is None else self.prices.to_dict(),
        }
        return _jsonable(out)

    def to_json(self, **kwargs: Any) -> str:
        """JSON text of :meth:`to_dict` (strict JSON: no NaN). ``kwargs`` go to ``json.dumps``."""
        return json.dumps(self.to_dict(), allow_nan=False, **kwargs)

    def __str__(self) -> str:
        def num(x: float | None) -> str:
            return "n/a" if x is None or not math.isfinite(x) else f"{x:.3g}"

        title = f"Verification of {self.game!r}" if self.game else "Verification"
        lines = [
            f"{title} ({self.concept}, tol={self.tol:g})",
            f"verdict: {self.verdict} ({self.reason})",
            "",
            f"{'player':<12} {'cost':>12} {'gain':>10} {'bound':>10} {'eps':>10} "
            f"{'residual':>9}  certificate",
        ]
        for p in self.players:
            lines.append(
                f"{p.name:<12} {p.cost:>12.6g} {num(p.deviation_gain):>10} "
                f"{num(p.gain_bound):>10} {p.tolerance:>10.3g} {num(p.residual):>9}  "
                f"{p.certificate}"
            )
        lines += [
            "",
            f"Nikaido-Isoda gap   {num(self.ni_gap)}",
            f"regularized gap     {num(self.regularized_gap)} (largest u_i / Delta_i)",
            f"natural residual    {num(self.natural_residual)} (largest, relative)",
            f"variational         {self.variational}"
            + (f" (VI residual {num(self.variational_residual)})"
               if self.variational_residual is not None else ""),
        ]
        if self.prices is not None:
            lines += self.prices.lines()
        return "\n".join(lines)

    def _repr_html_(self) -> str:
        """A small HTML table (Jupyter)."""
        def cell(x: Any) -> str:
            if isinstance(x, float):
                return "n/a" if not math.isfinite(x) else f"{x:.3g}"
            return html.escape(str(x))

        head = ("player", "cost", "gain", "gain bound", "ε", "residual", "certificate",
                "certified")
        rows = "".join(
            "<tr>" + "".join(f"<td>{cell(v)}</td>" for v in (
                p.name, p.cost, p.deviation_gain, p.gain_bound, p.tolerance, p.residual,
                p.certificate, "yes" if p.certified else "no")) + "</tr>"
            for p in self.players
        )
        title = html.escape(self.game or "game")
        return (
            f"<div><p><b>{title}</b> ({self.concept}, tol={self.tol:g}): "
            f"<b>{html.escape(self.verdict)}</b> — {html.escape(self.reason)}</p>"
            "<table><thead><tr>" + "".join(f"<th>{h}</th>" for h in head) + "</tr></thead>"
            f"<tbody>{rows}</tbody></table>"
            f"<p>variational: {html.escape(self.variational)}</p>"
            + ("" if self.prices is None else self.prices.html()) + "</div>"
        )


@dataclass
class _Line:
    """Mutable per-player working record of :func:`verify`."""

    kind: str
    convex: bool
    basis: str
    scales: PlayerScales
    eps: float
    gain: float = float("nan")
    best_cost: float = float("nan")
    witness: np.ndarray | None = None
    bound: float = float("nan")
    residual: float = float("nan")
    merit: float = float("nan")
    searched: bool = False
    unchallenged: str = ""
    descent_unconfirmed: bool = False
    unbounded: bool = False
    br_ok: bool = False
    br_status: str = ""
    br_message: str = ""


def verify(
    game: Game,
    z: Any,
    tol: float = 1e-6,
    *,
    merit: bool = True,
    exclude: Any | None = None,
    seed: int = 0,
    prices: bool = True,
) -> VerificationReport:
    """Check numerically whether ``z`` is a (generalized) Nash equilibrium of ``game``.

    Verdicts and their precise meaning are in the module docstring (and in
    the theory page, "What a verdict means"). In short, "equilibrium" means:
    no player can lower its own cost by more than ``eps_i = tol * Delta_i +
    resolution_i`` by any feasible deviation, ``Delta_i`` its cost variation
    over its set; it needs a global certificate for every player.

    Parameters
    ----------
    game : Game
    z : array_like, shape (n,)
        Stacked vector of all players' variables.
    tol : float, optional
        Relative tolerance (dimensionless), applied to each player's own scales.
    merit : bool, optional
        Also compute the per-player first-order residuals and Fukushima gaps
        (one projection onto ``S(z)``), and require them within ``tol`` for
        "equilibrium". The deviation gains are always computed.
    exclude : boolean mask or integer indices, optional
        Coordinates left out of the merit and residuals (held fixed; passed
        to :func:`gnep.merit.regularized_gap`).
    seed : int, optional
        Seed of the global search for better responses of local-only players.
    prices : bool, optional
        Estimate each player's prices of the shared rows (games with a
        ``shared_constraint``; :mod:`gnep.prices`). A few small least-squares
        solves, and linear programs where the multipliers are not unique;
        False skips them (``VerificationReport.prices`` is None, and
        ``variational`` rests on the projection alone).

    Returns
    -------
    VerificationReport

    Raises
    ------
    InvalidInputError
        Bad ``game``, ``z`` (shape, NaN/inf) or ``tol``; a cost or gradient
        returning NaN/inf.

    Examples
    --------
    >>> import numpy as np
    >>> from gnep import Box, Game, Player
    >>> a = Player("a", 1, lambda z: (z[0] - z[1]) ** 2, Box(0, 1), convex=True)
    >>> b = Player("b", 1, lambda z: (z[1] - 0.5) ** 2, Box(0, 1), convex=True)
    >>> verify(Game([a, b]), [0.5, 0.5]).verdict
    'equilibrium'
    >>> verify(Game([a, b]), [0.0, 0.5]).verdict
    'not an equilibrium'
    """
    if not isinstance(game, Game):
        raise InvalidInputError(f"game={game!r} must be a gnep.Game")
    zz = game.check_z(z)
    rel = _check_tol(tol)
    concept = "GNE" if (game.is_generalized or game.shared_constraint is not None) else "NE"
    free = free_mask(game.n, exclude)
    F = _free_gradient(game, zz, free)
    costs = game.costs(zz)
    all_scales = [player_scales(game, k, zz, F[sl], free=free[sl])
                  for k, sl in enumerate(game.slices)]
    ni = nikaido_isoda(game, zz, tol=rel, scales=all_scales)
    for k, sl in enumerate(game.slices):
        if ni.statuses[k] == "ok" and not all_scales[k].bounded:
            # An unbounded coordinate has no size of its own until the best response
            # shows how far the player would move it.
            all_scales[k] = player_scales(game, k, zz, F[sl], br=ni.best_responses[k],
                                          free=free[sl])

    lines: list[_Line] = []
    violations = np.zeros(game.n_players)
    for k, scales in enumerate(all_scales):
        sl = game.slices[k]
        kind, convex, basis = certificate_kind(game, k, zz)
        line = _Line(kind, convex, basis, scales, scales.epsilon(rel),
                     br_status=ni.statuses[k], br_message=ni.messages[k])
        violations[k] = relative_violation(game, k, zz[sl], zz, scales.width)
        if violations[k] > 0.0 and empty_at(game.players[k].feasible_set, zz,
                                            game.players[k].size):
            # No point of S_i(z) at all (R2): measured against the declared box, a loose
            # bound read the violation 2e-8.
            violations[k] = float("inf")
        if ni.statuses[k] == "ok":
            line.br_ok = True
            line.gain, line.best_cost, line.witness = (
                float(ni.raw_gains[k]), float(ni.best_response_costs[k]), ni.best_responses[k])
        lines.append(line)

    feasible = bool(np.all(violations <= rel))
    for k, line in enumerate(lines):
        _certify(game, k, zz, float(costs[k]), line, ni, feasible, seed)

    merit_value = residual = None
    merit_status = None
    problems: list[str] = []
    weights = _metric(game, lines)
    if merit:
        target = zz - F / weights
        h = zz.copy()
        merit_status = "ok" if feasible else "infeasible"
        try:
            for k, (p, sl) in enumerate(zip(game.players, game.slices, strict=True)):
                at = zz if p.feasible_set.parametric else None
                h[sl] = _unit_project(p.feasible_set, at, target[sl], weights[sl],
                                      lines[k].scales.width, free[sl], zz[sl],
                                      game._verify_cache)
        except GNEPError as exc:
            merit_status = "failed"
            problems.append(f"projection onto S(z) failed: {type(exc).__name__}: {exc}")
        if merit_status != "failed":
            _block_residuals(game, zz, F, h, free, weights, lines)
            merit_value = max(line.merit for line in lines)
            residual = max(line.residual for line in lines)
            if feasible:
                for k, line in enumerate(lines):
                    if line.residual > rel and game.players[k].grad is None:
                        # A central difference at a kink is no gradient (R5): the cost must
                        # confirm the descent direction, else the residual is no evidence.
                        found = descent_point(game, k, zz, float(costs[k]), h[game.slices[k]],
                                              4.0 * line.scales.resolution)
                        if found is None:
                            line.descent_unconfirmed = True
                        else:
                            _improve(line, float(costs[k]), *found)

    verdict, reason = _decide(game, lines, violations, rel, feasible, merit, problems)
    # Prices are multipliers of X's rows: at a point outside X (player sets that omit a
    # row of X, R4) they mean nothing, as at a point outside the players' sets.
    in_shared = not isinstance(game.shared_constraint, Polyhedron) or _shared_violation(
        game.shared_constraint, zz, np.concatenate([line.scales.width for line in lines])) <= rel
    shared_prices = (estimate_prices(game, zz, F, [line.scales for line in lines], rel, free,
                                     feasible and in_shared) if prices else None)
    variational, vi_residual, vi_reason = _variational(game, zz, F, verdict, rel, weights, lines,
                                                       shared_prices)
    players = tuple(_player_report(game, k, line, ni, float(costs[k]), violations[k], rel)
                    for k, line in enumerate(lines))
    gains = [line.gain for line in lines]
    ni_gap = float(np.sum(np.maximum(gains, 0.0))) if np.all(np.isfinite(gains)) else float("nan")
    return VerificationReport(
        concept=concept,
        verdict=verdict,
        reason=reason,
        players=players,
        ni_gap=ni_gap,
        regularized_gap=merit_value,
        natural_residual=residual,
        variational=variational,
        variational_residual=vi_residual,
        variational_reason=vi_reason,
        tol=rel,
        tolerances={
            "feasibility": rel,
            "merit": rel,
            "residual": rel,
            "variational": rel,
            "ni": float(sum(line.eps for line in lines)),
        },
        z=zz,
        game=game.name,
        merit_status=merit_status,
        prices=shared_prices,
    )


def _improve(line: _Line, cost_z: float, v: np.ndarray, value: float) -> None:
    """Record a feasible deviation ``v`` of cost ``value`` if it beats the best so far."""
    if not math.isfinite(line.best_cost) or value < line.best_cost:
        line.best_cost, line.gain, line.witness = value, cost_z - value, np.asarray(v, float)


def _certify(
    game: Game, k: int, z: np.ndarray, cost_z: float, line: _Line, ni: Any, feasible: bool,
    seed: int,
) -> None:
    """Fill ``line``'s gain, witness and bound according to its certificate kind."""
    sl = game.slices[k]
    player = game.players[k]
    symbolic = line.kind == "global (exact)" and player.best_response is None
    if symbolic:
        exact = game.exact_best_response(k, z)  # type: ignore[attr-defined]
        if exact is not None:
            v, value = exact
            _improve(line, cost_z, v, value)
            line.bound = max(0.0, cost_z - value)
    elif line.convex and feasible:
        # Linearize at the current block and, if it is better, at the best response: a
        # slightly better but inaccurate best response can give the weaker bound.
        points = [z[sl]]
        if line.witness is not None and line.gain > 0.0:
            points.append(line.witness)
        bounds = []
        for v in points:
            try:
                g_v = game.gradient(k, game.with_block(z, k, v))
                known = line.scales.gradient
                # The LP for min g^T w over the set, solved already for the cost range.
                lin = (line.scales.gradient_minimum
                       if known is not None and np.array_equal(g_v, known) else None)
                bounds.append(convex_gain_bound(game, k, z, cost_z, v, g_v, line.scales.width,
                                                linear_min=lin))
            except GNEPError:
                continue
        line.bound = min(bounds, default=float("nan"))
        # +inf: no finite linear bound exists (the linearized cost is unbounded below on
        # an unbounded set, its gradient not exactly 0; or the set has no LP form, a
        # CvxpySet): the convex best response's gain decides. NaN: the bound could not
        # be formed at all (a non-finite gradient, a failed LP).
        line.unbounded = line.bound == float("inf")
        if not math.isfinite(line.bound):
            line.bound = float("nan")
        broken = _convexity_broken(game, k, z, cost_z, line)
        if broken is not None:
            # The bound rests on f(v) >= f(z) + g^T (v - z); a point where that fails shows
            # a wrong gradient or a cost that is not convex: no certificate from it.
            line.bound, line.unbounded = float("nan"), False
            line.basis += f"; but the convexity inequality fails at {broken}"
    # Evidence against, where the certificate rests on something verify cannot check: a
    # local best response, the user's closed form of a cost not declared convex, or a
    # convexity bound built on finite differences (whose error nothing here bounds).
    falsify = (line.kind == "local only"
               or (player.best_response is not None and player.convex is not True)
               or (line.convex and player.grad is None))
    if falsify:
        # Seeded by the player's name, not its position: reordering players changes nothing.
        rng = np.random.default_rng([seed, zlib.crc32(player.name.encode())])
        found = global_search(game, k, z, rng, width=line.scales.width)
        line.searched = found is not None
        if found is not None:
            _improve(line, cost_z, found[0], found[1])
        elif (line.convex and player.grad is None) or (
                not line.convex and line.kind != "local only" and player.convex is False):
            # Nothing challenged the certificate: a bound from finite differences (F4, R9)
            # or the closed form of a cost the user declared nonconvex (F9, R10) proves
            # nothing by itself. (A closed form with convex=None stays the user's claim.)
            line.unchallenged = ("a finite-difference gradient" if line.convex
                                 else "the closed form of a cost declared nonconvex")


def _convexity_broken(
    game: Game, k: int, z: np.ndarray, cost_z: float, line: _Line
) -> list[float] | None:
    """A point of the player's box where ``f(v) < f(z) + g(z)^T (v - z)``, or None.

    Checked at the current block moved to each of its implied bounds, one
    coordinate at a time, and at the best response; a shortfall beyond the
    cost's floating-point resolution is reported (the points found better are
    recorded as deviations too).
    """
    sl = game.slices[k]
    zi = z[sl]
    g = game.gradient(k, z)
    lo, up = line.scales.lower, line.scales.upper
    points = [] if line.witness is None else [np.asarray(line.witness, float)]
    if zi.size <= FACE_POINTS_MAX_SIZE:
        for j in range(zi.size):
            for bound in (lo[j], up[j]):
                if np.isfinite(bound) and bound != zi[j]:
                    v = zi.copy()
                    v[j] = bound
                    points.append(v)
    slack = 4.0 * line.scales.resolution + round_off(abs(cost_z))
    for v in points:
        try:
            value = game.cost(k, game.with_block(z, k, v))
        except GNEPError:
            continue
        if is_feasible_deviation(game, k, v, z):
            _improve(line, cost_z, v, value)
        if value < cost_z + float(g @ (v - zi)) - slack:
            return [float(x) for x in np.round(v, 6)]
    return None


def _decide(
    game: Game, lines: list[_Line], violations: np.ndarray, rel: float, feasible: bool,
    merit: bool, problems: list[str],
) -> tuple[str, str]:
    names = game.names
    if not feasible:
        bad = [f"{names[k]}'s feasible set is empty at z" if violations[k] == float("inf")
               else f"{names[k]} violates its feasible set by {violations[k]:.3g} of its size"
               for k in range(len(lines)) if violations[k] > rel]
        return "not an equilibrium", "z is infeasible: " + "; ".join(bad)
    against = [
        f"{names[k]} can lower its cost by {line.gain:.3g} > eps {line.eps:.3g} "
        f"(witness {_witness_text(line.witness)})"
        for k, line in enumerate(lines)
        if math.isfinite(line.gain) and line.gain > line.eps
    ]
    stationary = [
        f"{names[k]}'s first-order residual {line.residual:.3g} > {rel:g}"
        for k, line in enumerate(lines)
        if merit and math.isfinite(line.residual) and line.residual > rel
        and not line.descent_unconfirmed
    ]
    if against or stationary:
        reason = "; ".join(against + stationary)
        if not against:
            reason += (
                " (a feasible descent direction exists; the deviation gains found are within "
                "eps, being second order in the distance to an equilibrium)"
            )
        return "not an equilibrium", reason
    unproven = list(problems)
    unproven += [
        f"{names[k]}'s first-order residual {line.residual:.3g} > {rel:g} rests on a "
        "finite-difference gradient, and no step along its descent direction lowers the cost "
        "(a kink of a nonsmooth cost, where the difference is no gradient)"
        for k, line in enumerate(lines)
        if merit and line.descent_unconfirmed and line.residual > rel]
    if merit:
        unproven += [f"{names[k]}'s first-order residual is not finite ({line.residual})"
                     for k, line in enumerate(lines) if not math.isfinite(line.residual)
                     and not problems]
    for k, line in enumerate(lines):
        if line.kind == "local only":
            searched = ("a seeded global search found no better response"
                        if line.searched else "no global search for this set")
            unproven.append(
                f"{names[k]}: local best response only ({line.basis}; {searched})"
            )
        elif line.unchallenged:
            unproven.append(
                f"{names[k]}: its certificate rests on {line.unchallenged}, and no seeded "
                f"global search can run on its set ({line.basis}; the search covers boxes and "
                f"polyhedra of at most {SEARCH_MAX_SIZE} coordinates)")
        elif not _player_certified(line):
            why = "no gain bound within eps" if line.convex else "no checked global best response"
            if not line.br_ok:
                why += f"; best response {line.br_status}: {line.br_message}"
            unproven.append(f"{names[k]}: {why} ({line.basis})")
    if unproven:
        return "inconclusive", "; ".join(unproven)
    checks = ["every player's deviation gain bounded by its eps (global certificates)"]
    if merit:
        checks.append("first-order residuals within tolerance")
    return "equilibrium", "; ".join(checks)


def _witness_text(witness: np.ndarray | None) -> str:
    return "not recorded" if witness is None else str(np.round(witness, 6).tolist())


def _player_certified(line: _Line) -> bool:
    if line.kind == "local only" or line.unchallenged:
        return False
    if math.isfinite(line.bound):
        return line.bound <= line.eps
    if line.convex and not line.unbounded:
        # The convexity bound was expected and could not be formed (a failed LP, a
        # non-finite gradient, a broken convexity inequality): the best response's own
        # gain proves nothing then.
        return False
    # No bound (a closed form, or an unbounded direction of a convex player): the gain
    # of a global best response decides.
    return line.br_ok and math.isfinite(line.gain) and line.gain <= line.eps


def _player_report(
    game: Game, k: int, line: _Line, ni: Any, cost: float, violation: float, rel: float
) -> PlayerReport:
    gain = line.gain
    if math.isfinite(gain) and -line.eps <= gain < 0.0:
        gain = 0.0
    return PlayerReport(
        name=game.players[k].name,
        cost=cost,
        best_response_cost=(line.best_cost if math.isfinite(line.best_cost)
                            else float(ni.best_response_costs[k])),
        deviation_gain=gain,
        feasibility_violation=float(violation),
        best_response_status=ni.statuses[k],
        best_response=ni.best_responses[k],
        tolerance=line.eps,
        message=ni.messages[k],
        certificate=line.kind,
        certificate_basis=line.basis,
        gain_bound=line.bound,
        cost_range=line.scales.cost_range,
        residual=line.residual,
        witness=line.witness if line.witness is not None else np.full(game.players[k].size,
                                                                       np.nan),
        certified=_player_certified(line),
    )
