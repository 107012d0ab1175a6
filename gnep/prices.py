"""Prices of a game's shared constraint rows, estimated per player at a point.

A *price* is a KKT multiplier. Player ``i``'s problem at ``z`` is
``min_v cost_i(v, z_{-i})`` over the slice of the shared polyhedron
``X = {z : A z <= b, A_eq z = b_eq, lower <= z <= upper}``; if ``z`` solves it
(and the rows are linear, so a constraint qualification holds) there are
multipliers with

    g_i + sum_j lam_ij A[j, i]^T + sum_j nu_ij A_eq[j, i]^T - mu_lower + mu_upper = 0,

``lam_ij >= 0`` zero on slack rows, ``nu_ij`` of either sign, the bound
multipliers nonnegative and zero on slack bounds (``g_i`` the gradient of the
player's cost in its own block, ``A[j, i]`` row ``j``'s entries in its
block). ``lam_ij`` is what one unit of row ``j``'s right-hand side is worth
to player ``i`` [player i's cost units per unit of the row].

Equal prices and variational equilibria: ``z`` solves VI(F, X) exactly when
the stacked KKT system holds with **one** multiplier per shared row, common to
all players (the VI's KKT conditions are the players' conditions with
``lam_ij = lam_j``). So at a GNE of convex players with polyhedral ``X``, the
players' prices can be chosen equal if and only if ``z`` is a variational
equilibrium; a Rosen-normalized equilibrium with weights ``w_i > 0`` has
``lam_ij = lam_j / w_i``.

Estimate (:func:`estimate_prices`). In player ``i``'s own scales (widths
``w_k`` and cost range ``Delta_i``, :mod:`gnep.certify`) the stationarity
condition reads ``M_i x + g_hat = 0`` with ``g_hat_k = g_k w_k / Delta_i`` and
unknowns the *relative prices* ``x_j = lam_ij r_ij / Delta_i``, ``r_ij = sum_k
|A[j, k]| w_k`` over the player's coordinates (the row's variation over the
player's box): every column of ``M_i`` then has unit 1-norm, whatever the
units of costs and variables. The columns are the rows that involve the
player and are active at ``z`` (slack at most ``tol max_i r_ij``: one decision
per row, for all its players), the equality rows and the active bounds. A bounded least-squares solve (BVLS: ``x >= 0``,
equality prices free) gives the estimate and its residual
``max_k |M_i x + g_hat|_k`` (dimensionless: the natural residual's scale).

* Residual above ``tol``: no nonnegative prices of the active rows balance the
  gradient; ``z`` is not a KKT point of the player's problem (or it has
  active constraints outside ``X``): "not estimated", no number.
* ``M_i`` of full column rank: the prices are unique. Otherwise (a row active
  together with a bound in the same direction, redundant rows) they are not:
  each shared price's range over all multipliers that fit as well is computed
  by two linear programs (one HiGHS model re-solved from its last basis for
  each objective), and reported as ``lower``/``upper``.

Summary: on each row that involves two players or more (a *coupled* row) the
prices are compared in the players' own cost units, as the VE notion does.
Player ``i`` tolerates a change of its price by ``tol * Delta_i / r_ij`` (its
stationarity residual moves by at most ``tol`` in its own relative units)
plus its estimate's error (residual over the smallest singular value of
``M_i``). "no" (unequal) when the players' ranges widened by these amounts
do not meet on some row; otherwise, when every player in a coupled row has
an estimate, one linear program (HiGHS) asks whether prices common to all
players fit every player's stationarity within ``tol`` at once: "yes" if
they do (the KKT conditions of VI(F, X)), "no" if not; "inconclusive" when a
player has no estimate. Rows involving one player only (a player's own
rows embedded in ``X``) are reported but not compared.
"""

from __future__ import annotations

import html
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.optimize
import scipy.sparse

from gnep.certify import PlayerScales, round_off
from gnep.exceptions import InvalidInputError
from gnep.game import Game
from gnep.results import _jsonable
from gnep.sets import Box, Polyhedron

__all__ = [
    "EQUAL_PRICES",
    "PRICE_STATUSES",
    "PlayerPrices",
    "SharedPrices",
    "estimate_prices",
]

#: Values of :attr:`PlayerPrices.status` and :attr:`SharedPrices.status`.
PRICE_STATUSES: tuple[str, ...] = ("estimated", "not estimated", "not applicable")
#: Values of :attr:`SharedPrices.equal`.
EQUAL_PRICES: tuple[str, ...] = ("yes", "no", "inconclusive", "not applicable")

#: ``M_i`` has full column rank when its smallest singular value is above this
#: fraction of its largest (its columns have unit 1-norm, so the ratio is
#: scale-free).
RANK_RTOL: float = 1e-9
#: Range programs are solved for at most this many active coupled rows per player
#: (two LPs each); beyond it a non-unique estimate is reported without ranges (the
#: joint common-price program still decides ``equal``).
MAX_RANGE_COLUMNS: int = 16
#: Slack [relative units] added to the best fit in the range programs: the ranges are
#: those of multipliers that fit as well as the estimate, up to this.
RANGE_FIT: float = 1e-9
# The range and common-price programs are in relative units (columns of unit 1-norm);
# HiGHS's default feasibility tolerance (1e-7) would blur ranges at that level.
_HIGHS = {"primal_feasibility_tolerance": 1e-10, "dual_feasibility_tolerance": 1e-10}


def _ro(a: Any, dtype: Any = float) -> np.ndarray:
    out = np.array(a, dtype=dtype, copy=True).reshape(-1)
    out.setflags(write=False)
    return out


@dataclass(frozen=True)
class PlayerPrices:
    """One player's prices of the shared rows at a point.

    Rows are numbered as the stacked ``(A; A_eq)`` of the shared polyhedron:
    first its ``m`` inequality rows, then its ``p`` equality rows.

    Attributes
    ----------
    name : str
        The player's name.
    status : str
        One of :data:`PRICE_STATUSES` ("not applicable": the player is in no
        shared row).
    reason : str
        How the prices were estimated, or why not.
    prices : numpy.ndarray, shape (m + p,)
        The estimate [player's cost units per unit of the row]: 0 on slack
        inequality rows (complementarity), NaN on rows that do not involve the
        player and everywhere when not estimated. With non-unique multipliers,
        the least-squares choice (a point of the ``lower``..``upper`` ranges).
    lower, upper : numpy.ndarray, shape (m + p,)
        Range of each price over all multipliers that fit as well (equal to
        ``prices`` when unique). When not unique, computed for the active rows
        shared with another player; elsewhere (and beyond
        :data:`MAX_RANGE_COLUMNS`) only the sign is known: ``[0, inf]`` for an
        inequality row, ``[-inf, inf]`` for an equality. NaN on rows that do
        not involve the player, ±inf where unbounded.
    relative : numpy.ndarray, shape (m + p,)
        ``prices * r_ij / Delta_i`` [dimensionless]: invariant under scaling
        the player's cost and under rescaling its variables with the set.
    residual : float
        Stationarity residual of the estimate, ``max_k |M_i x + g_hat|_k``
        [dimensionless, relative to the player's scales]; NaN if not computed.
    unique : bool
        Whether the multipliers are unique (``M_i`` of full column rank).
    active : numpy.ndarray of bool, shape (m + p,)
        Rows involving the player that are active at the point (equalities always).
    error : float
        Bound on the estimate's error from its residual, relative units
        (``residual * sqrt(n_i) / s_min(M_i)``; inf when not unique).
    unit : numpy.ndarray, shape (m + p,)
        ``Delta_i / r_ij``: the price of relative price 1 [cost units per unit
        of the row]; NaN on rows that do not involve the player.
    """

    name: str
    status: str
    reason: str
    prices: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    relative: np.ndarray
    residual: float = float("nan")
    unique: bool = False
    active: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))
    error: float = float("inf")
    unit: np.ndarray = field(default_factory=lambda: np.zeros(0))

    def __post_init__(self) -> None:
        if self.status not in PRICE_STATUSES:
            raise InvalidInputError(f"status={self.status!r}; use one of {PRICE_STATUSES}")
        for name in ("prices", "lower", "upper", "relative", "unit"):
            object.__setattr__(self, name, _ro(getattr(self, name)))
        object.__setattr__(self, "active", _ro(self.active, bool))

    def to_dict(self) -> dict[str, Any]:
        """Plain-Python dict (NaN/inf become None)."""
        return _jsonable({
            "name": self.name, "status": self.status, "reason": self.reason,
            "prices": self.prices, "lower": self.lower, "upper": self.upper,
            "relative": self.relative, "residual": self.residual, "unique": self.unique,
            "active": [bool(a) for a in self.active], "error": self.error, "unit": self.unit,
        })


@dataclass(frozen=True)
class SharedPrices:
    """The players' prices of the shared rows and whether they are equal.

    Attributes
    ----------
    status : str
        One of :data:`PRICE_STATUSES`: "estimated" when every player in a
        shared row has an estimate, "not estimated" otherwise (``reason``
        says why), "not applicable" when the shared set has no rows.
    reason : str
    players : tuple of PlayerPrices
        One per player, in the game's order.
    coupled : numpy.ndarray of bool, shape (m + p,)
        Rows involving at least two players (the rows compared).
    scale : numpy.ndarray, shape (m + p,)
        Price scale of a coupled row, ``sigma_j = min_i Delta_i / r_ij`` over
        the players in it (the player most sensitive to a price difference)
        [cost units per unit of the row]; NaN on other rows.
    spread : numpy.ndarray, shape (m + p,)
        Row-wise distance between the players' price ranges, ``max_i lower_ij
        - min_i upper_ij`` clipped at 0 (for unique prices ``max - min``) over
        the estimated players in a coupled row; NaN elsewhere.
    relative_spread : numpy.ndarray, shape (m + p,)
        ``spread / scale`` [dimensionless].
    equal : str
        One of :data:`EQUAL_PRICES` (module docstring).
    equal_reason : str
    tol : float
        The relative tolerance used.
    """

    status: str
    reason: str
    players: tuple[PlayerPrices, ...] = ()
    coupled: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))
    scale: np.ndarray = field(default_factory=lambda: np.zeros(0))
    spread: np.ndarray = field(default_factory=lambda: np.zeros(0))
    relative_spread: np.ndarray = field(default_factory=lambda: np.zeros(0))
    equal: str = "not applicable"
    equal_reason: str = ""
    tol: float = float("nan")

    def __post_init__(self) -> None:
        if self.status not in PRICE_STATUSES:
            raise InvalidInputError(f"status={self.status!r}; use one of {PRICE_STATUSES}")
        if self.equal not in EQUAL_PRICES:
            raise InvalidInputError(f"equal={self.equal!r}; use one of {EQUAL_PRICES}")
        object.__setattr__(self, "players", tuple(self.players))
        object.__setattr__(self, "coupled", _ro(self.coupled, bool))
        for name in ("scale", "spread", "relative_spread"):
            object.__setattr__(self, name, _ro(getattr(self, name)))

    def to_dict(self) -> dict[str, Any]:
        """Plain-Python dict (NaN/inf become None)."""
        return _jsonable({
            "status": self.status, "reason": self.reason,
            "players": [p.to_dict() for p in self.players],
            "coupled": [bool(c) for c in self.coupled], "scale": self.scale,
            "spread": self.spread, "relative_spread": self.relative_spread,
            "equal": self.equal, "equal_reason": self.equal_reason, "tol": self.tol,
        })

    def lines(self) -> list[str]:
        """Text lines for :class:`gnep.verify.VerificationReport`'s ``str``."""
        out = [f"shared prices       {self.status}: {self.reason}"]
        if self.status == "not applicable":
            return out
        rows = np.flatnonzero(self.coupled) if self.coupled.size else np.zeros(0, int)
        for p in self.players:
            if p.status == "estimated":
                shown = ", ".join(
                    f"row {j}: {_num(p.prices[j])}"
                    + (" (slack row)" if not p.active[j] else
                       "" if p.unique else f" [{_num(p.lower[j])}, {_num(p.upper[j])}]")
                    for j in np.flatnonzero(np.isfinite(p.unit))
                )
                out.append(f"  {p.name:<12} {shown or 'no shared row'} "
                           f"(residual {_num(p.residual)})")
            else:
                out.append(f"  {p.name:<12} {p.status}: {p.reason}")
        if rows.size:
            spread = ", ".join(f"row {j}: {_num(self.relative_spread[j])}" for j in rows)
            out.append(f"  relative spread on coupled rows: {spread}")
        out.append(f"equal prices        {self.equal} ({self.equal_reason})")
        return out

    def html(self) -> str:
        """An HTML fragment for :class:`gnep.verify.VerificationReport`'s ``_repr_html_``."""
        head = (f"<p>shared prices: {html.escape(self.status)} — {html.escape(self.reason)}"
                f"; equal: <b>{html.escape(self.equal)}</b> ({html.escape(self.equal_reason)})</p>")
        if self.status == "not applicable" or not self.players:
            return head
        m = self.coupled.size
        cells = []
        for p in self.players:
            vals = "".join(f"<td>{html.escape(_num(p.prices[j]))}</td>" for j in range(m))
            cells.append(f"<tr><td>{html.escape(p.name)}</td>{vals}"
                         f"<td>{html.escape(_num(p.residual))}</td>"
                         f"<td>{html.escape(p.status)}</td></tr>")
        spread = "".join(f"<td>{html.escape(_num(self.relative_spread[j]))}</td>"
                         for j in range(m))
        cols = "".join(f"<th>row {j}</th>" for j in range(m))
        return (head + f"<table><thead><tr><th>player</th>{cols}<th>residual</th>"
                "<th>status</th></tr></thead><tbody>" + "".join(cells)
                + f"<tr><td>relative spread</td>{spread}<td></td><td></td></tr></tbody></table>")


def _num(x: float) -> str:
    return "n/a" if math.isnan(x) else f"{x:.4g}"



def _not_estimated(name: str, reason: str, unit: np.ndarray, status: str = "not estimated",
                   active: np.ndarray | None = None, residual: float = float("nan"),
                   ) -> PlayerPrices:
    nan = np.full(unit.size, np.nan)
    return PlayerPrices(name, status, reason, nan, nan, nan, nan, residual, False,
                        np.zeros(unit.size, bool) if active is None else active, unit=unit)


def _units(rows_all: np.ndarray, sl: slice, scales: PlayerScales) -> tuple[np.ndarray, np.ndarray]:
    """``r_ij`` (the row's variation over the player's box) and ``Delta_i / r_ij``."""
    r = np.abs(rows_all[:, sl]) @ scales.width
    delta = scales.cost_range if scales.cost_range > 0.0 else 1.0
    return r, np.where(r > 0.0, delta / np.where(r > 0.0, r, 1.0), np.nan)


def _player_bounds(game: Game, k: int, shared: Polyhedron) -> tuple[np.ndarray, np.ndarray]:
    """The tighter of the shared set's and the player's own declared bounds."""
    sl = game.slices[k]
    lo, up = shared.lower[sl].copy(), shared.upper[sl].copy()
    own = game.players[k].feasible_set
    if isinstance(own, Box | Polyhedron):
        lo, up = np.maximum(lo, own.lower), np.minimum(up, own.upper)
    return lo, up


def _ranges(M: np.ndarray, rhs: np.ndarray, lb: np.ndarray, ub: np.ndarray, fit: float,
            cols: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
    """Min and max of each ``x[cols]`` over ``{x : |M x - rhs| <= fit, lb <= x <= ub}``.

    One HiGHS model (ranged rows), re-solved from the previous basis for each of the
    ``2 len(cols)`` objectives; None if HiGHS fails on any of them.
    """
    import highspy

    h = highspy.Highs()
    h.setOptionValue("output_flag", False)
    for name, value in _HIGHS.items():
        h.setOptionValue(name, value)
    inf = highspy.kHighsInf
    n = M.shape[1]
    A = scipy.sparse.csc_matrix(M)
    lp = highspy.HighsLp()
    lp.num_col_ = n
    lp.num_row_ = M.shape[0]
    lp.col_cost_ = np.zeros(n)
    lp.col_lower_ = np.where(np.isfinite(lb), lb, -inf)
    lp.col_upper_ = np.where(np.isfinite(ub), ub, inf)
    lp.row_lower_ = rhs - fit
    lp.row_upper_ = rhs + fit
    lp.a_matrix_.format_ = highspy.MatrixFormat.kColwise
    lp.a_matrix_.start_ = A.indptr
    lp.a_matrix_.index_ = A.indices
    lp.a_matrix_.value_ = A.data
    if h.passModel(lp) != highspy.HighsStatus.kOk:
        return None
    lo, hi = np.empty(cols.size), np.empty(cols.size)
    for t, j in enumerate(cols):
        for sign, out in ((1.0, lo), (-1.0, hi)):
            h.changeColCost(int(j), sign)
            h.run()
            status = h.getModelStatus()
            if status == highspy.HighsModelStatus.kOptimal:
                out[t] = float(h.getSolution().col_value[int(j)])
            elif status in (highspy.HighsModelStatus.kUnbounded,
                            highspy.HighsModelStatus.kUnboundedOrInfeasible):
                # The least-squares estimate fits, so the program is feasible: unbounded.
                out[t] = -sign * np.inf
            else:
                return None
        h.changeColCost(int(j), 0.0)
    return lo, hi


@dataclass(frozen=True)
class _System:
    """A player's scaled stationarity system ``M x + g_hat = 0`` (columns: ``cols``, then bounds)."""

    M: np.ndarray
    g_hat: np.ndarray
    cols: np.ndarray
    lb: np.ndarray
    ub: np.ndarray


def _player_prices(
    game: Game, k: int, z: np.ndarray, F: np.ndarray, scales: PlayerScales, tol: float,
    free: np.ndarray, shared: Polyhedron, data: dict[str, np.ndarray], involved: np.ndarray,
    coupled: np.ndarray, row_scale: np.ndarray,
) -> tuple[PlayerPrices, _System | None]:
    name = game.players[k].name
    sl = game.slices[k]
    m_in = data["A"].shape[0]
    rows_all = np.vstack([data["A"], data["A_eq"]])
    rhs_all = np.concatenate([data["b"], data["b_eq"]])
    r, unit = _units(rows_all, sl, scales)
    if not involved.any():
        return _not_estimated(name, "in no shared row", unit, "not applicable"), None
    f = free[sl]
    if not f.any():
        return _not_estimated(name, "every coordinate of the player is excluded", unit), None
    width = scales.width
    delta = scales.cost_range if scales.cost_range > 0.0 else 1.0
    block = rows_all[:, sl]
    lhs = rows_all @ z
    slack = rhs_all - lhs
    floor = round_off(np.abs(rows_all) @ np.abs(z) + np.abs(rhs_all))
    active = involved.copy()
    # One decision per row for all its players (R6): the largest of their variations
    # r_ij. Per player, a slack of 1e-8 was active for a player of width 1 and slack for
    # one of width 1e-3, whose price complementarity then set to 0.
    active[:m_in] &= slack[:m_in] <= tol * row_scale[:m_in] + floor[:m_in]
    # Columns: active shared rows (relative prices), then active bounds.
    cols = np.flatnonzero(active)
    lo, up = _player_bounds(game, k, shared)
    zi = z[sl]
    at_lo = np.isfinite(lo) & (zi - lo <= tol * width + round_off(np.abs(zi) + np.abs(lo)))
    at_up = np.isfinite(up) & (up - zi <= tol * width + round_off(np.abs(zi) + np.abs(up)))
    pinned = at_lo & at_up
    scaled = (block[cols] * width).T / r[cols]  # (n_i, c) columns of unit 1-norm
    bound_cols, bound_lb, bound_ub = [], [], []
    for j in range(zi.size):
        if not (at_lo[j] or at_up[j]):
            continue
        e = np.zeros(zi.size)
        # mu_upper e_j - mu_lower e_j; a pinned coordinate has one free multiplier.
        e[j] = 1.0
        if pinned[j]:
            bound_cols.append(e)
            bound_lb.append(-np.inf)
            bound_ub.append(np.inf)
            continue
        bound_cols.append(e if at_up[j] else -e)
        bound_lb.append(0.0)
        bound_ub.append(np.inf)
    M = np.hstack([scaled, np.array(bound_cols).T.reshape(zi.size, -1)])[f]
    g_hat = (F[sl] * width / delta)[f]
    lb = np.concatenate([np.where(cols < m_in, 0.0, -np.inf), bound_lb])
    ub = np.concatenate([np.full(cols.size, np.inf), bound_ub])
    if M.shape[1] == 0:
        x = np.zeros(0)
        resid = g_hat
    else:
        if np.all(lb == 0.0) and np.all(np.isinf(ub)):
            # Only sign-constrained columns: scipy's NNLS, an order of magnitude quicker.
            x = np.asarray(scipy.optimize.nnls(M, -g_hat)[0], dtype=float)
        else:
            sol = scipy.optimize.lsq_linear(M, -g_hat, bounds=(lb, ub), method="bvls")
            x = np.asarray(sol.x, dtype=float)
        resid = M @ x + g_hat
    residual = float(np.max(np.abs(resid), initial=0.0))
    if residual > tol:
        return _not_estimated(
            name,
            f"stationarity residual {residual:.3g} > tol {tol:g}: no nonnegative prices of the "
            f"{cols.size} active shared row(s) and active bounds balance the player's gradient "
            "(z is not a KKT point of its problem, or it has active constraints outside the "
            "shared set)",
            unit, active=active, residual=residual), None
    if M.shape[1]:
        s = np.linalg.svd(M, compute_uv=False)
        full_rank = M.shape[1] <= M.shape[0] and s[-1] > RANK_RTOL * s[0]
    else:
        s, full_rank = np.zeros(0), True
    rel = np.where(involved, 0.0, np.nan)
    rel[cols] = x[:cols.size]
    rel_lo, rel_hi = rel.copy(), rel.copy()
    slack_rows = int(np.sum(involved & ~active))
    if full_rank:
        error = residual * math.sqrt(max(M.shape[0], 1)) / (s[-1] if s.size else 1.0)
        reason = (f"unique multipliers of {cols.size} active shared row(s) (least squares "
                  "on the player's stationarity)")
    else:
        error = float("inf")
        reason = "multipliers not unique (the active constraints' gradients are dependent)"
        fit = residual + RANGE_FIT
        # Ranges of the rows the comparison reads (those two players or more share),
        # two LPs each; beyond MAX_RANGE_COLUMNS the joint program alone decides.
        wanted = np.flatnonzero(coupled[cols])
        rel_lo[cols], rel_hi[cols] = -np.inf, np.inf
        rel_lo[cols[cols < m_in]] = 0.0
        rng = None
        if 0 < wanted.size <= MAX_RANGE_COLUMNS:
            rng = _ranges(M, -g_hat, lb, ub, fit, wanted)
        if rng is None:
            reason += "; price ranges not computed"
        else:
            rel_lo[cols[wanted]], rel_hi[cols[wanted]] = rng
            reason += ("; the range of each shared price over the multipliers that fit is "
                       "reported")
    if slack_rows:
        reason += f"; {slack_rows} slack row(s): price 0 by complementarity"
    with np.errstate(invalid="ignore"):
        prices = rel * unit
        lower, upper = rel_lo * unit, rel_hi * unit
    return (PlayerPrices(name, "estimated", reason, prices, lower, upper, rel, residual,
                         bool(full_rank), active, error, unit), _System(M, g_hat, cols, lb, ub))


def estimate_prices(
    game: Game, z: np.ndarray, F: np.ndarray, scales: list[PlayerScales], tol: float,
    free: np.ndarray | None = None, feasible: bool = True,
) -> SharedPrices | None:
    """Each player's prices of the shared rows at ``z`` and whether they are equal.

    Parameters
    ----------
    game : Game
        Its ``shared_constraint`` is used (None: returns None).
    z : numpy.ndarray, shape (n,)
        The point (validated).
    F : numpy.ndarray, shape (n,)
        The pseudo-gradient at ``z`` [each player's cost units per unit of its variables].
    scales : list of PlayerScales
        Each player's scales at ``z`` (:func:`gnep.certify.player_scales`).
    tol : float
        Relative tolerance (dimensionless): active rows, residual, equality.
    free : numpy.ndarray of bool, optional
        Coordinates that may move (others are held fixed: their stationarity
        is not required).
    feasible : bool, optional
        Whether ``z`` is feasible, for the players' sets and the shared set
        (prices at an infeasible point mean nothing: not estimated).

    Returns
    -------
    SharedPrices or None
        None when the game has no shared constraint.

    Raises
    ------
    InvalidInputError
        ``F`` or ``scales`` of the wrong size.
    """
    shared = game.shared_constraint
    if shared is None:
        return None
    if F.shape != (game.n,) or len(scales) != game.n_players:
        raise InvalidInputError(
            f"F has shape {F.shape} and scales {len(scales)} entries; expected ({game.n},) "
            f"and {game.n_players}")
    if isinstance(shared, Box) or (isinstance(shared, Polyhedron)
                                   and shared.data()["A"].shape[0] + shared.data()["A_eq"].shape[0] == 0):
        return SharedPrices("not applicable", "the shared set has bounds only (no rows to price)",
                            tol=tol)
    if not isinstance(shared, Polyhedron):
        return SharedPrices(
            "not estimated",
            f"the shared set is a {type(shared).__name__}, not a gnep.Polyhedron: its "
            "constraints are not rows whose prices can be read off (a nonlinear set's "
            "multipliers need its constraint functions; gnep.solve_kkt computes them)",
            tol=tol)
    data = shared.data()
    size = data["A"].shape[0] + data["A_eq"].shape[0]
    rows_all = np.vstack([data["A"], data["A_eq"]])
    involved = np.array([np.any(rows_all[:, sl] != 0.0, axis=1) for sl in game.slices])
    involved = involved.reshape(game.n_players, size)
    coupled = involved.sum(axis=0) >= 2
    free_mask = np.ones(game.n, bool) if free is None else np.asarray(free, bool)
    if not feasible:
        players = tuple(_not_estimated(p.name, "z is infeasible (or outside the shared set)",
                                       _units(rows_all, sl, sc)[1])
                        for p, sl, sc in zip(game.players, game.slices, scales, strict=True))
        return SharedPrices("not estimated", "z is infeasible (or outside the shared set): "
                            "multipliers at an infeasible "
                            "point mean nothing", players, coupled, np.full(size, np.nan),
                            np.full(size, np.nan), np.full(size, np.nan), "inconclusive",
                            "no prices", tol)
    row_scale = np.max([_units(rows_all, sl, sc)[0] for sl, sc in zip(game.slices, scales,
                                                                      strict=True)], axis=0)
    results = [_player_prices(game, k, z, F, scales[k], tol, free_mask, shared, data, involved[k],
                              coupled, row_scale)
               for k in range(game.n_players)]
    players = tuple(p for p, _ in results)
    missing = [p for p, inv in zip(players, involved, strict=True)
               if inv.any() and p.status != "estimated"]
    status = "not estimated" if missing else "estimated"
    reason = (f"for {', '.join(p.name for p in missing)} (see their lines)" if missing
              else "every player in a shared row has an estimate")
    scale, spread, rel_spread, equal, why = _compare(players, involved, coupled, tol)
    if equal == "candidate":
        # No row tells the prices apart: ask directly whether prices common to all
        # players fit every player's stationarity within tol (the VI's KKT system), which
        # also settles non-unique multipliers and several rows at once.
        common = _common_unique_prices(players, involved, coupled, tol)
        if common is None:
            common = _common_prices_fit([sys_ for _, sys_ in results], players, coupled,
                                        data["A"].shape[0], tol)
        equal, why = common if common is not None else (
            "inconclusive", "the linear program for common prices failed, or its solution "
            "did not fit every player's stationarity within tol when checked")
    return SharedPrices(status, reason, players, coupled, scale, spread, rel_spread, equal, why,
                        tol)


def _compare(
    players: tuple[PlayerPrices, ...], involved: np.ndarray, coupled: np.ndarray, tol: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, str, str]:
    """Row-wise comparison; returns ``equal`` "no", "inconclusive", "not applicable" or
    "candidate" (no row tells the prices apart: the caller's linear program decides)."""
    size = coupled.size
    spread = np.full(size, np.nan)
    rel_spread = np.full(size, np.nan)
    if not coupled.any():
        return (np.full(size, np.nan), spread, rel_spread, "not applicable",
                "no shared row involves two players")
    units = np.array([np.where(inv, p.unit, np.nan) for p, inv in zip(players, involved,
                                                                       strict=True)])
    # The row's price scale: the smallest price unit Delta_i / r_ij among its players,
    # the one whose stationarity a price difference disturbs most.
    scale = np.where(coupled, np.min(np.where(np.isfinite(units), units, np.inf), axis=0),
                     np.nan)
    proven: list[tuple[int, str, float, str, float]] = []
    unknown: list[int] = []
    for j in np.flatnonzero(coupled):
        est = [p for i, p in enumerate(players) if involved[i, j] and p.status == "estimated"]
        if len(est) < int(involved[:, j].sum()):
            unknown.append(int(j))
        if len(est) < 2:
            continue
        lows = np.array([p.lower[j] for p in est])
        highs = np.array([p.upper[j] for p in est])
        a, b = int(np.argmax(lows)), int(np.argmin(highs))
        spread[j] = max(float(lows[a] - highs[b]), 0.0)
        rel_spread[j] = spread[j] / scale[j] if scale[j] > 0.0 else np.nan
        # A common price must keep each player's stationarity within tol in its own
        # relative units: player i tolerates a change of tol * unit_ij (plus the error
        # of its estimate). The widened ranges must meet.
        slack = np.array([tol * p.unit[j] + (p.error * p.unit[j] if math.isfinite(p.error)
                                             else 0.0) for p in est])
        lo_w, hi_w = lows - slack, highs + slack
        a, b = int(np.argmax(lo_w)), int(np.argmin(hi_w))
        if lo_w[a] > hi_w[b]:
            proven.append((int(j), est[a].name, float(lows[a]), est[b].name, float(highs[b])))
    if proven:
        row, na, la, nb, hb = proven[0]
        extra = f" (and {len(proven) - 1} more row(s))" if len(proven) > 1 else ""
        return scale, spread, rel_spread, "no", (
            f"row {row}: {na}'s price {la:.4g} vs {nb}'s {hb:.4g}, apart by {rel_spread[row]:.3g} "
            f"of the row's price scale, more than tol {tol:g} of each player's own{extra}: z "
            "is not a variational equilibrium")
    if unknown:
        return scale, spread, rel_spread, "inconclusive", (
            f"coupled row(s) {sorted(set(unknown))}: some player's prices are not estimated")
    return scale, spread, rel_spread, "candidate", ""


def _common_unique_prices(
    players: tuple[PlayerPrices, ...], involved: np.ndarray, coupled: np.ndarray, tol: float,
) -> tuple[str, str] | None:
    """The linear program's "yes" without solving it, when unique prices make it plain.

    With unique estimates of residual ``r_i`` and ``k_i`` active coupled rows per
    player, moving each price by at most ``d u_ij``, ``d = (tol - max r_i) / max k_i``,
    keeps every residual within ``tol`` (each price column has entries of at most 1
    in relative units). So if, row by row, the players' prices lie within ``d u_ij`` of a
    common value (0 on a row slack for one of them), common prices fit. None: undecided
    here (the program decides).
    """
    est = [p for p in players if p.status == "estimated"]
    if not all(p.unique for p in est):
        return None
    k_max = max((int(np.sum(p.active & coupled)) for p in est), default=0)
    r_max = max((p.residual for p in est), default=0.0)
    d = (tol - r_max) / max(k_max, 1)
    if d <= 0.0:
        return None
    for j in np.flatnonzero(coupled):
        inv = [p for i, p in enumerate(players) if involved[i, j]]
        lo = np.array([p.prices[j] - d * p.unit[j] for p in inv])
        hi = np.array([p.prices[j] + d * p.unit[j] for p in inv])
        if all(p.active[j] for p in inv):
            if np.max(lo) > np.min(hi):
                return None
        elif np.any(lo > 0.0) or np.any(hi < 0.0):
            return None
    return "yes", (f"the players' prices agree: on every coupled row they lie within tol {tol:g} "
                   "of a common price in each player's own price unit (the KKT conditions of "
                   "the VI over the shared set hold with common prices)")


def _common_prices_fit(
    systems: list[_System | None], players: tuple[PlayerPrices, ...], coupled: np.ndarray,
    m_in: int, tol: float,
) -> tuple[str, str] | None:
    """Whether one price per coupled row fits every player's stationarity within ``tol`` (LP).

    Unknowns: the common price of each coupled row active for every player in it
    (a row slack for one of them has price 0 for all), in units of the row's price
    scale ``sigma_j = min_i unit_ij`` (dimensionless, so the coefficients
    ``M[:, c] sigma_j / unit_ij`` are at most 1 whatever the costs' common scale:
    raw prices made them ``1 / unit_ij``, which HiGHS drops below 1e-9 and rejects
    above 1e15), and each player's other columns; constraints ``|M_i x_i + g_hat_i|
    <= tol`` per player. Feasible, and the solution's residuals recomputed here
    within ``tol`` (up to HiGHS's feasibility tolerance): "yes"; infeasible: "no";
    a solver failure or a solution that does not check: None.
    """
    common = [j for j in np.flatnonzero(coupled)
              if all(p.active[j] for p in players if math.isfinite(p.unit[j]))]
    index = {j: t for t, j in enumerate(common)}
    sigma = {j: min(p.unit[j] for p in players if math.isfinite(p.unit[j])) for j in common}
    n_var = len(common)
    owners: list[tuple[int, list[int], list[int]]] = []
    bounds: list[tuple[float | None, float | None]] = [
        (0.0 if j < m_in else None, None) for j in common]
    for i, sys_ in enumerate(systems):
        if sys_ is None:
            continue
        own_cols, var_ids = [], []
        for c, j in enumerate(sys_.cols):
            if coupled[j]:
                continue  # a coupled row: the common price (or 0 when not common)
            own_cols.append(c)
        for c in range(sys_.cols.size, sys_.M.shape[1]):
            own_cols.append(c)
        for c in own_cols:
            var_ids.append(n_var)
            lo, hi = sys_.lb[c], sys_.ub[c]
            bounds.append((float(lo) if math.isfinite(lo) else None,
                           float(hi) if math.isfinite(hi) else None))
            n_var += 1
        owners.append((i, own_cols, var_ids))
    blocks_ub, rhs_ub = [], []
    for i, own_cols, var_ids in owners:
        sys_ = systems[i]
        assert sys_ is not None
        rows = np.zeros((sys_.M.shape[0], n_var))
        for c, j in enumerate(sys_.cols):
            if j in index:
                # relative price = raw / unit_ij = u_j sigma_j / unit_ij
                rows[:, index[j]] = sys_.M[:, c] * (sigma[j] / players[i].unit[j])
        for c, v in zip(own_cols, var_ids, strict=True):
            rows[:, v] = sys_.M[:, c]
        blocks_ub += [rows, -rows]
        rhs_ub += [tol - sys_.g_hat, tol + sys_.g_hat]
    if n_var == 0:
        # No active row or bound anywhere: the prices are all 0, and every player's
        # residual was within tol already.
        return "yes", (f"no shared row or bound is active: every price is 0 and every player's "
                       f"stationarity holds within tol {tol:g}")
    res = scipy.optimize.linprog(np.zeros(n_var), A_ub=np.vstack(blocks_ub),
                                 b_ub=np.concatenate(rhs_ub), bounds=bounds, method="highs",
                                 options=_HIGHS)
    unique = all(p.unique for p in players if p.status == "estimated")
    if res.status == 0:
        # HiGHS's answer is checked in numpy: its feasibility tolerance is absolute, and a
        # price column of entries far below 1 (players' price units far apart) may be
        # dropped from its model.
        x = np.asarray(res.x, dtype=float)
        g_all = np.concatenate(rhs_ub[1::2]) - tol  # the g_hat of each player, stacked
        worst = float(np.max(np.abs(np.vstack(blocks_ub[::2]) @ x + g_all)))
        if worst > tol + 10.0 * _HIGHS["primal_feasibility_tolerance"]:
            return None
    if res.status == 0:
        return "yes", (
            ("the players' prices agree" if unique else "the multipliers are not unique, but")
            + f" prices common to all players fit every player's stationarity within tol "
            f"{tol:g} (a linear program: the KKT conditions of the VI over the shared set "
            "hold)")
    if res.status == 2:
        return "no", (
            f"no prices common to all players fit every player's stationarity within tol "
            f"{tol:g} (an infeasible linear program): z is not a variational equilibrium")
    return None
