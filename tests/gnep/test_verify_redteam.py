"""Red-team tests of gnep.verify and its shared-constraint prices (findings R1-R10).

Each finding is a test asserting the correct behaviour; they were strict ``xfail`` until
fixed, and all are fixed now (branch fixverify; the findings, their reproducers and the
suggested fixes are in the red team's report). A few tests added with the fixes check
the other side of a fix (a round-off inversion is no empty set, a smooth residual with
finite differences still refutes, a player in no shared row).
The other tests are attacks that the verifier withstood; they pin the behaviour. Ground
truth: hand-derived KKT multipliers and equilibria (stated next to each test), and for the
slot game the players' problems re-solved by cvxpy from their own data.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from gnep import Box, Game, Player, Polyhedron, verify

pytestmark = pytest.mark.filterwarnings("ignore")


def _verify(game, z, **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return verify(game, z, **kw)


def _quad(name, i, t, c=1.0, fset=None):
    """Player ``i`` with cost ``c (z_i - t)^2`` (exact gradient, convex)."""
    return Player(name, 1, lambda z: c * (z[i] - t) ** 2, fset,
                  grad=lambda z: np.array([2.0 * c * (z[i] - t)]), convex=True)


def shared_game(A, b, t, c=None, lower=0.0, upper=1.0, A_eq=None, b_eq=None):
    """Scalar players ``c_i (x_i - t_i)^2`` on ``X = {A x <= b, A_eq x = b_eq, box}``.

    Each player's set is its slice of ``X`` (parametric rows ``A[:, i] x_i <= b - A_{-i}
    x_{-i}``), as the Game docstring asks.
    """
    A = np.atleast_2d(np.asarray(A, float)) if A is not None else None
    A_eq = np.atleast_2d(np.asarray(A_eq, float)) if A_eq is not None else None
    n = (A if A is not None else A_eq).shape[1]
    c = np.ones(n) if c is None else np.asarray(c, float)
    players = []
    for i in range(n):
        kw = {}
        if A is not None:
            kw.update(A=A[:, [i]], b=lambda z, i=i: np.asarray(b, float) - A @ z + A[:, i] * z[i])
        if A_eq is not None:
            kw.update(A_eq=A_eq[:, [i]],
                      b_eq=lambda z, i=i: np.asarray(b_eq, float) - A_eq @ z + A_eq[:, i] * z[i])
        S = Polyhedron(**kw, lower=lower, upper=upper, dim=1)
        players.append(_quad(f"p{i}", i, t[i], c[i], S))
    kw = {}
    if A is not None:
        kw.update(A=A, b=b)
    if A_eq is not None:
        kw.update(A_eq=A_eq, b_eq=b_eq)
    X = Polyhedron(**kw, lower=[lower] * n, upper=[upper] * n)
    return Game(players, shared_constraint=X)


def prices(r):
    return [np.asarray(p.prices, float) for p in r.prices.players]


# R1 -------------------------------------------------------------------------------------
@pytest.mark.parametrize("s", [1e-300, 1e-20, 1e9, 1e12, 1e300])
def test_r1_common_cost_scale_keeps_equal_prices_equal(s):
    # By hand: f_i = s (x_i - 1)^2, x1 + x2 <= 1. At (1/2, 1/2) both prices are
    # 2 s (1 - 1/2) = s: the VE. A common positive cost scale changes no equilibrium notion.
    r = _verify(shared_game([[1, 1]], [1], [1, 1], c=[s, s]), [0.5, 0.5])
    assert r.verdict == "equilibrium" and r.variational == "yes"
    assert [float(p[0]) for p in prices(r)] == pytest.approx([s, s], rel=1e-9)
    assert r.prices.equal == "yes"


@pytest.mark.parametrize("s", [1e-12, 1e-6, 1.0, 1e6, 1e8])
def test_common_cost_scale_equal_prices_below_the_lp_threshold(s):
    r = _verify(shared_game([[1, 1]], [1], [1, 1], c=[s, s]), [0.5, 0.5])
    assert r.variational == "yes" and r.prices.equal == "yes"
    # and the non-VE GNE (0.3, 0.7): prices 1.4 s and 0.6 s, unequal
    r = _verify(shared_game([[1, 1]], [1], [1, 1], c=[s, s]), [0.3, 0.7])
    assert r.verdict == "equilibrium" and r.variational == "no" and r.prices.equal == "no"
    assert [float(p[0]) for p in prices(r)] == pytest.approx([1.4 * s, 0.6 * s], rel=1e-9)


# R2 -------------------------------------------------------------------------------------
def test_r2_point_with_empty_slices_is_infeasible_whatever_the_loose_bound():
    # By hand: x1 + x2 <= 1, x >= 0. At (1.5, 1.5) each slice {v >= 0 : v <= 1 - 1.5} is
    # empty: z is infeasible (z is not in X either: 3 > 1). The redundant upper bound
    # (1e8 instead of 10) must not change that.
    r = _verify(shared_game([[1, 1]], [1], [1, 1], upper=1e8), [1.5, 1.5])
    assert r.verdict == "not an equilibrium"


def test_empty_slices_with_a_moderate_bound_are_infeasible():
    r = _verify(shared_game([[1, 1]], [1], [1, 1], upper=10.0), [1.5, 1.5])
    assert r.verdict == "not an equilibrium" and "infeasible" in r.reason


# R3 -------------------------------------------------------------------------------------
def _budget3(grouped):
    """x1 + x2 + x3 <= 1 on [0, 1]^3, f_i = (x_i - 1)^2 - 1; rhs written two ways."""

    def rhs(z, i):
        o = [z[j] for j in range(3) if j != i]
        return [1.0 - (o[0] + o[1])] if grouped else [1.0 - o[0] - o[1]]

    players = [Player(f"p{i}", 1, lambda z, i=i: (z[i] - 1.0) ** 2 - 1.0,
                      Polyhedron(A=[[1.0]], b=lambda z, i=i: rhs(z, i), lower=0.0, upper=1.0,
                                 dim=1),
                      grad=lambda z, i=i: np.array([2.0 * (z[i] - 1.0)]), convex=True)
               for i in range(3)]
    X = Polyhedron(A=[[1.0, 1.0, 1.0]], b=[1.0], lower=[0, 0, 0], upper=[1, 1, 1])
    return Game(players, shared_constraint=X)


@pytest.mark.parametrize("grouped", [
    True,
    False,
])
def test_r3_gne_with_a_player_pinned_by_an_active_row(grouped):
    # By hand: 0.7 + 0.3 == 1.0 exactly in floating point, so at (0.7, 0.3, 0) the budget is
    # exactly used. p1's slice is [0, 0.7] and its target 1 is beyond: BR 0.7; p2 likewise;
    # p3's slice is {0}. Every player is at its best response: a GNE. Writing the
    # right-hand side as 1 - x1 - x2 or 1 - (x1 + x2) is the same game.
    assert 1.0 - 0.7 - 0.3 > 0.0 and 1.0 - (0.7 + 0.3) == 0.0  # the round-off in question
    r = _verify(_budget3(grouped), [0.7, 0.3, 0.0])
    assert r.verdict == "equilibrium"


# R4 -------------------------------------------------------------------------------------
def test_r4_no_variational_yes_outside_the_shared_set():
    # p0, p1: (x - 1)^2 on the budget x0 + x1 <= 1 (VE (1/2, 1/2)); q: (x - 1.5)^2 on its own
    # Box(0, 2), in no row, while X bounds it by 1. z = (1/2, 1/2, 3/2) is a GNE of the
    # players' sets, but z is not in X (x_q = 1.5 > 1), so z cannot solve VI(F, X).
    pl = [_quad("p0", 0, 1.0, 1.0, Polyhedron(A=[[1.0]], b=lambda z: [1.0 - z[1]], lower=0.0,
                                              upper=1.0, dim=1)),
          _quad("p1", 1, 1.0, 1.0, Polyhedron(A=[[1.0]], b=lambda z: [1.0 - z[0]], lower=0.0,
                                              upper=1.0, dim=1)),
          _quad("q", 2, 1.5, 1.0, Box(0.0, 2.0))]
    X = Polyhedron(A=[[1.0, 1.0, 0.0]], b=[1.0], lower=[0, 0, 0], upper=[1, 1, 1])
    r = _verify(Game(pl, shared_constraint=X), [0.5, 0.5, 1.5])
    assert r.verdict == "equilibrium"  # of the players' own sets: true
    assert r.variational != "yes"


def test_r4_no_variational_yes_when_z_violates_a_shared_row():
    # f_i = (x_i - 1)^2 on Box(0, 1) each (the budget is not in the players' sets: a game
    # that does not follow the Game docstring, but Game accepts it). By hand (1, 1) is the
    # Nash equilibrium of the boxes and violates x0 + x1 <= 1 by 1: not a solution of
    # VI(F, X) (the VI residual 0.5 says so).
    pl = [_quad(f"p{i}", i, 1.0, 1.0, Box(0.0, 1.0)) for i in range(2)]
    X = Polyhedron(A=[[1.0, 1.0]], b=[1.0], lower=[0, 0], upper=[1, 1])
    r = _verify(Game(pl, shared_constraint=X), [1.0, 1.0])
    assert r.verdict == "equilibrium"
    assert r.variational != "yes"
    # and the prices of X's rows at a point outside X mean nothing: not "equal"
    assert r.prices.status == "not estimated" and r.prices.equal == "inconclusive"


# R5 -------------------------------------------------------------------------------------
def test_r5_nonsmooth_convex_minimizer_is_not_refuted():
    # By hand: f = max(2 (x - 0.3), -(x - 0.3)) on [0, 1] is convex with minimum 0 at 0.3;
    # no feasible direction descends there. "inconclusive" would be honest; "not" is false.
    p = Player("a", 1, lambda z: max(2.0 * (z[0] - 0.3), -(z[0] - 0.3)), Box(0.0, 1.0),
               convex=True)
    assert _verify(Game([p]), [0.3]).verdict != "not an equilibrium"


# R6 -------------------------------------------------------------------------------------
def _narrow_budget():
    """x0 + x1 <= 1, x0 in [0, 1e-3], x1 in [0, 1]; f0 = (x0 - 2)^2, f1 = (x1 - 2)^2."""
    u0 = 1e-3
    S0 = Polyhedron(A=[[1.0]], b=lambda z: [1.0 - z[1]], lower=0.0, upper=u0, dim=1)
    S1 = Polyhedron(A=[[1.0]], b=lambda z: [1.0 - z[0]], lower=0.0, upper=1.0, dim=1)
    X = Polyhedron(A=[[1.0, 1.0]], b=[1.0], lower=[0, 0], upper=[u0, 1.0])
    return Game([_quad("p0", 0, 2.0, 1.0, S0), _quad("p1", 1, 2.0, 1.0, S1)],
                shared_constraint=X), u0


@pytest.mark.parametrize("d", [
    0.0,
    1e-8,
])
def test_r6_row_active_for_one_player_only_within_tolerance(d):
    # By hand at (u0, 1 - u0): p0 at its upper bound with g0 = -4 needs lam + mu = 4, lam in
    # [0, 4]; p1 needs lam = 2 (2 - x1) = 2.002: common price 2.002, an exact VE. At slack
    # d = 1e-8 (1e-8 of p1's width) the point is within tol of it: the VI residual is 1e-8
    # and variational says "yes"; the prices must not say the contrary.
    g, u0 = _narrow_budget()
    r = _verify(g, [u0, 1.0 - u0 - d])
    assert r.verdict == "equilibrium" and r.variational == "yes"
    assert r.prices.equal == "yes"


# R7 -------------------------------------------------------------------------------------
def _strip_player(K=1e8, d=1e-5):
    """f = K (x1 - x2)^2 + (x1 + x2 - 1)^2 on the strip |x1 - x2| <= d of [0, 1]^2."""
    S = Polyhedron(A=[[1.0, -1.0], [-1.0, 1.0]], b=[d, d], lower=[0, 0], upper=[1, 1])
    return Player("a", 2, lambda z: K * (z[0] - z[1]) ** 2 + (z[0] + z[1] - 1) ** 2, S,
                  grad=lambda z: np.array([2 * K * (z[0] - z[1]) + 2 * (z[0] + z[1] - 1),
                                           -2 * K * (z[0] - z[1]) + 2 * (z[0] + z[1] - 1)]),
                  convex=True)


def test_r7_cost_range_not_inflated_by_box_corners_outside_the_set():
    # By hand: on the strip (x1 - x2)^2 <= d^2, so f <= 1 + K d^2 = 1.01 there, and f >= 0
    # with f(1/2, 1/2) = 0. At (0, 0) f = 1: the player gains 1, 99 % of its cost's variation
    # over its set. (The corners (1, 0), (0, 1), where f = 1e8, are not in the set.)
    r = _verify(Game([_strip_player()]), [0.0, 0.0])
    assert r.players[0].deviation_gain == pytest.approx(1.0, abs=1e-9)
    assert r.verdict == "not an equilibrium"


def test_r7_first_order_cost_range_not_inflated_across_a_thin_set():
    # f = K (x1 - x2) + (x1 + x2 - 1)^2 on |x1 - x2| <= d, K d = 1. By hand: over the set
    # K (x1 - x2) is in [-1, 1] and the square in [0, 1], so f varies by at most 3; f(0, 0) = 1
    # and f(1/2 - d/2, 1/2 + d/2) = -1: a gain of 2, two thirds of that variation.
    K, d = 1e8, 1e-8
    S = Polyhedron(A=[[1.0, -1.0], [-1.0, 1.0]], b=[d, d], lower=[0, 0], upper=[1, 1])
    p = Player("a", 2, lambda z: K * (z[0] - z[1]) + (z[0] + z[1] - 1) ** 2, S,
               grad=lambda z: np.array([K + 2 * (z[0] + z[1] - 1), -K + 2 * (z[0] + z[1] - 1)]),
               convex=True)
    r = _verify(Game([p]), [0.0, 0.0])
    assert r.players[0].deviation_gain == pytest.approx(2.0, abs=1e-6)
    assert r.verdict == "not an equilibrium"


def test_strip_player_minimizer_is_certified():
    assert _verify(Game([_strip_player()]), [0.5, 0.5]).verdict == "equilibrium"


# R8 -------------------------------------------------------------------------------------
def _offset_budget(c, w):
    """x0 + x1 <= 2 c + w, x_i in [c, c + w], f_i = (x_i - c - w)^2: the budget moved by c."""
    players = [Player(f"p{i}", 1, lambda z, i=i: (z[i] - c - w) ** 2,
                      Polyhedron(A=[[1.0]], b=lambda z, i=i: [2 * c + w - z[1 - i]], lower=c,
                                 upper=c + w, dim=1),
                      grad=lambda z, i=i: np.array([2.0 * (z[i] - c - w)]), convex=True)
               for i in range(2)]
    X = Polyhedron(A=[[1.0, 1.0]], b=[2 * c + w], lower=[c, c], upper=[c + w, c + w])
    return Game(players, shared_constraint=X)


@pytest.mark.parametrize(("c", "w"), [
    (0.0, 1.0), (0.0, 1e-2), (1e3, 1e-2), (1e6, 1.0),
    (1e6, 1e-2), (1e8, 1.0),
])
def test_r8_offset_budget_ve_is_certified_whatever_the_origin(c, w):
    # By hand: at (c + w/2, c + w/2) each slice is [c, c + w/2] and each target c + w lies
    # beyond it, so each player is at its best response; both prices are 2 (w / 2) = w: the
    # VE. Moving the origin of the variables by c changes nothing.
    r = _verify(_offset_budget(c, w), [c + w / 2, c + w / 2])
    assert r.verdict == "equilibrium"
    assert r.variational == "yes"


# R9 -------------------------------------------------------------------------------------
@pytest.mark.parametrize("tol", [1e-6, 1e-8])
@pytest.mark.parametrize("kind", ["smooth", "kink"])
@pytest.mark.parametrize("form", ["box", "polyhedron", "polyhedron+row"])
def test_r9_fd_gradient_fooled_on_a_polyhedron_no_false_certificate(form, kind, tol):
    from gnep.game import FD_STEP

    # F4's costs, tuned to the difference step at 0 (h = FD_STEP * 2, the width of [-1, 1]).
    h = FD_STEP * 2.0
    if kind == "smooth":
        c, d = 0.5, 1e-9
        a = h * c

        def f(z):
            return float(np.sqrt((z[0] - a) ** 2 + d * d) + c * (z[0] - a))
    else:
        K, Kp = 1.0, np.sqrt(2) - 1
        a = h * (K - Kp) / (K + Kp)  # f(h) == f(-h): the central difference at 0 is 0

        def f(z):
            return float(max(K * (z[0] - a), -Kp * (z[0] - a)))
    S = {"box": Box(-1.0, 1.0), "polyhedron": Polyhedron(lower=[-1.0], upper=[1.0], dim=1),
         "polyhedron+row": Polyhedron(A=[[1.0]], b=[5.0], lower=[-1.0], upper=[1.0], dim=1)}[form]
    r = _verify(Game([Player("a", 1, f, S, convex=True)]), [0.0], tol=tol)
    # By hand: the minimizer is a (in [-1, 1] for every form), so the gain at 0 is f(0) - f(a).
    true_gain = f([0.0]) - f([a])
    assert true_gain > r.players[0].tolerance
    assert r.verdict != "equilibrium"


# R10 ------------------------------------------------------------------------------------
@pytest.mark.parametrize("convex", [False, None])
@pytest.mark.parametrize("form", ["box", "polyhedron", "parametric"])
def test_r10_wrong_closed_form_on_a_polyhedron_not_certified(form, convex):
    # F9's game. f1 = -(x1 - 0.2)^2 + x1 x2 is concave in x1; the "closed form" returns the
    # current x1. By hand at (0.4, 0.4): f1'(0.4) = -0.4 + 0.4 = 0 (a stationary point, the
    # maximum), f1 = 0.12 there and f1(1, 0.4) = -0.64 + 0.4 = -0.24: a gain of 0.36.
    # p1's set is [0, 1] in every form (the parametric row x1 <= 2 - x2 is slack).
    S = {"box": Box(0.0, 1.0), "polyhedron": Polyhedron(lower=[0.0], upper=[1.0], dim=1),
         "parametric": Polyhedron(A=[[1.0]], b=lambda z: [2.0 - z[1]], lower=0.0, upper=1.0,
                                  dim=1)}[form]
    p1 = Player("p1", 1, lambda z: -(z[0] - 0.2) ** 2 + z[0] * z[1], S,
                best_response=lambda z: np.array([z[0]]), convex=convex)
    p2 = Player("p2", 1, lambda z: (z[1] - z[0]) ** 2, Box(0.0, 1.0), convex=True)
    r = _verify(Game([p1, p2]), [0.4, 0.4])
    assert r.verdict != "equilibrium"


# Attacks that held: prices against hand-derived KKT multipliers ---------------------------
@pytest.mark.parametrize(("form", "a_", "b_", "aeq", "beq"), [
    ("one row", [[1, 1]], [1], None, None),
    ("duplicate rows", [[1, 1], [1, 1]], [1, 1], None, None),
    ("scaled duplicate", [[1, 1], [2, 2]], [1, 2], None, None),
    ("equality", None, None, [[1, 1]], [1]),
    ("equality as two rows", [[1, 1], [-1, -1]], [1, -1], None, None),
    ("row and equality", [[1, 1]], [1], [[1, 1]], [1]),
])
def test_budget_line_in_every_degenerate_form(form, a_, b_, aeq, beq):
    # By hand: f_i = (x_i - 1)^2 on the line x1 + x2 = 1. At (a, 1 - a) player 1 needs a total
    # multiplier 2 (1 - a), player 2 needs 2 a: common only at a = 1/2 (the VE). With several
    # rows (LICQ fails) the split between rows is free, the total is not.
    g = shared_game(a_, b_, [1, 1], A_eq=aeq, b_eq=beq)
    r = _verify(g, [0.5, 0.5])
    assert (r.verdict, r.variational, r.prices.equal) == ("equilibrium", "yes", "yes"), form
    r = _verify(g, [0.3, 0.7])
    assert (r.verdict, r.variational, r.prices.equal) == ("equilibrium", "no", "no"), form
    # the total price in units of the first row (a row 2x + 2y <= 2 counts twice)
    weight = np.abs(np.vstack([np.atleast_2d(m) for m in (a_, aeq) if m is not None]))[:, 0]
    sign = np.sign(np.vstack([np.atleast_2d(m) for m in (a_, aeq) if m is not None])[:, 0])
    for p, total in zip(r.prices.players, (1.4, 0.6), strict=True):
        assert float(np.sum(sign * weight * p.prices)) == pytest.approx(total, abs=1e-9), form


def test_equality_and_duplicate_price_ranges_by_hand():
    # x1 + x2 <= 1 and x1 + x2 = 1 at (1/2, 1/2): lam + nu = 1, lam >= 0, nu free, so
    # lam in [0, inf), nu in (-inf, 1]. The equality written as two rows: lam+ - lam- = 1,
    # lam+ in [1, inf), lam- in [0, inf). Duplicate rows: lam_a + lam_b = 1, each in [0, 1].
    r = _verify(shared_game([[1, 1]], [1], [1, 1], A_eq=[[1, 1]], b_eq=[1]), [0.5, 0.5])
    p = r.prices.players[0]
    assert list(p.lower) == [0.0, -np.inf] and p.upper[0] == np.inf
    assert p.upper[1] == pytest.approx(1.0, abs=1e-6)
    r = _verify(shared_game([[1, 1], [-1, -1]], [1, -1], [1, 1]), [0.5, 0.5])
    p = r.prices.players[0]
    assert p.lower[0] == pytest.approx(1.0, abs=1e-6) and p.lower[1] == pytest.approx(0.0, abs=1e-6)
    assert list(p.upper) == [np.inf, np.inf]
    r = _verify(shared_game([[1, 1], [1, 1]], [1, 1], [1, 1]), [0.5, 0.5])
    p = r.prices.players[0]
    assert p.lower == pytest.approx([0.0, 0.0], abs=1e-6)
    assert p.upper == pytest.approx([1.0, 1.0], abs=1e-6)


@pytest.mark.parametrize(("t2", "variational"), [(0.5, "yes"), (2.0, "no")])
def test_row_and_bound_active_together(t2, variational):
    # (1, 0) on x1 + x2 <= 1, [0, 1]^2, f1 = (x1 - 2)^2, f2 = (x2 - t2)^2. By hand: player 1
    # has g = -2 and lam + mu_up = 2 (lam in [0, 2]); player 2 has g = -2 t2 and lam - mu_lo =
    # 2 t2 (lam >= 2 t2). Common lam exists iff 2 t2 <= 2: t2 = 0.5 yes, t2 = 2 no. (The VI
    # check: -F = (2, 2 t2) in the cone of (1, 1), (1, 0), (0, -1) iff 2 t2 <= 2.)
    r = _verify(shared_game([[1, 1]], [1], [2.0, t2]), [1.0, 0.0])
    assert r.verdict == "equilibrium"
    assert r.variational == variational and r.prices.equal == variational
    p1, p2 = r.prices.players
    assert (p1.lower[0], p1.upper[0]) == pytest.approx((0.0, 2.0), abs=1e-6)
    assert p2.lower[0] == pytest.approx(2 * t2, abs=1e-6) and p2.upper[0] == np.inf


@pytest.mark.parametrize(("z", "variational"), [
    ([2 / 3, 1 / 3, 2 / 3], "yes"), ([0.5, 0.5, 0.5], "no"), ([0.7, 0.3, 0.7], "no")])
def test_three_player_chain_of_rows(z, variational):
    # x1 + x2 <= 1, x2 + x3 <= 1, f_i = (x_i - 1)^2. At (a, 1 - a, a), both rows active:
    # player 1's price of row 0 is 2 (1 - a), player 3's of row 1 is 2 (1 - a), player 2 only
    # fixes their sum, 2 a. Common prices iff 4 (1 - a) = 2 a: a = 2/3. Every such point is
    # a GNE.
    r = _verify(shared_game([[1, 1, 0], [0, 1, 1]], [1, 1], [1, 1, 1]), z)
    assert r.verdict == "equilibrium"
    assert (r.variational, r.prices.equal) == (variational, variational)
    a = z[0]
    assert r.prices.players[0].prices[0] == pytest.approx(2 * (1 - a), abs=1e-9)
    assert r.prices.players[2].prices[1] == pytest.approx(2 * (1 - a), abs=1e-9)
    assert float(np.sum(r.prices.players[1].prices)) == pytest.approx(2 * a, abs=1e-9)


@pytest.mark.parametrize(("z", "expected"), [
    ([1 / 3, 1 / 3, 1 / 3], [4 / 3] * 3), ([0.2, 0.3, 0.5], [1.6, 1.4, 1.0]),
    ([0.25, 0.25, 0.5], [1.5, 1.5, 1.0])])
def test_three_player_budget_prices(z, expected):
    # By hand: player i's price is 2 (1 - x_i); equal only at (1/3, 1/3, 1/3).
    r = _verify(shared_game([[1, 1, 1]], [1], [1, 1, 1]), z)
    assert r.verdict == "equilibrium"
    assert [float(p[0]) for p in prices(r)] == pytest.approx(expected, abs=1e-9)
    ve = np.allclose(z, 1 / 3)
    assert r.prices.equal == ("yes" if ve else "no")
    assert r.variational == ("yes" if ve else "no")


@pytest.mark.parametrize(("t1", "variational"), [(1.0, "yes"), (2.0, "no")])
def test_a_row_of_one_player_in_the_shared_set(t1, variational):
    # X = {x0 + x1 <= 1, x0 <= 0.4}; f0 = (x0 - 1)^2, f1 = (x1 - t1)^2 at (0.4, 0.6). By hand:
    # player 0 needs lam_a + lam_own = 1.2, player 1 lam_a = 2 (t1 - 0.6). t1 = 1: lam_a = 0.8,
    # lam_own = 0.4 >= 0, a VE; t1 = 2: lam_a = 2.8 > 1.2 needs lam_own < 0, not a VE.
    S0 = Polyhedron(A=[[1.0], [1.0]], b=lambda z: [1.0 - z[1], 0.4], lower=0.0, upper=1.0, dim=1)
    S1 = Polyhedron(A=[[1.0]], b=lambda z: [1.0 - z[0]], lower=0.0, upper=1.0, dim=1)
    X = Polyhedron(A=[[1.0, 1.0], [1.0, 0.0]], b=[1.0, 0.4], lower=[0, 0], upper=[1, 1])
    g = Game([_quad("p0", 0, 1.0, 1.0, S0), _quad("p1", 1, t1, 1.0, S1)], shared_constraint=X)
    r = _verify(g, [0.4, 0.6])
    assert r.verdict == "equilibrium"
    assert (r.variational, r.prices.equal) == (variational, variational)
    assert not r.prices.coupled[1]  # the own row is reported, not compared
    assert r.prices.players[1].prices[0] == pytest.approx(2 * (t1 - 0.6), abs=1e-9)


@pytest.mark.parametrize("c1", [1.0, 1e4, 1e6, 1e8, 1e10, 1e12])
def test_one_players_cost_scale_at_its_ve(c1):
    # x1 + x2 <= 1 on [-1, 2]^2, f1 = c1 (x1 - 1)^2, f2 = (x2 - 3)^2. By hand, the VE: x1 = 1 -
    # u, x2 = u with 2 c1 u = 2 (3 - u), u = 3 / (c1 + 1), common price 6 c1 / (c1 + 1), both
    # players interior (no bound active, unique prices; u <= 2 needs c1 >= 1/2).
    u = 3.0 / (c1 + 1.0)
    g = shared_game([[1, 1]], [1], [1.0, 3.0], c=[c1, 1.0], lower=-1.0, upper=2.0)
    r = _verify(g, [1.0 - u, u])
    assert r.verdict == "equilibrium" and r.variational == "yes" and r.prices.equal == "yes"
    lam = 6.0 * c1 / (c1 + 1.0)
    # player 2's price is well conditioned; player 1's carries c1 times the round-off of 1 - u
    assert float(prices(r)[1][0]) == pytest.approx(lam, rel=1e-9)
    assert float(prices(r)[0][0]) == pytest.approx(lam, rel=1e-9 + 1e-15 * c1)
    # (0, 1) is a GNE too (player 1's slice [-1, 0], player 2's [-1, 1]) with prices
    # 2 c1 (1 - 0) and 2 (3 - 1): unequal for every c1 here (equal only at c1 = 2)
    r = _verify(g, [0.0, 1.0])
    assert r.verdict == "equilibrium" and r.variational == "no" and r.prices.equal == "no"
    assert [float(p[0]) for p in prices(r)] == pytest.approx([2 * c1, 4.0], rel=1e-9)


@pytest.mark.parametrize("s", [1e-10, 1e-6, 1e6, 1e10])
def test_prices_unchanged_when_every_variable_is_rescaled(s):
    # y_i = s x_i, the row (x1 + x2 <= 1) written as y1 / s + y2 / s <= 1: the same game, the
    # same prices (cost units per unit of the row): 1 and 1 at the VE.
    players = [Player(f"p{i}", 1, lambda z, i=i: (z[i] / s - 1.0) ** 2,
                      Polyhedron(A=[[1.0 / s]], b=lambda z, i=i: [1.0 - z[1 - i] / s], lower=0.0,
                                 upper=s, dim=1),
                      grad=lambda z, i=i: np.array([2.0 * (z[i] / s - 1.0) / s]), convex=True)
               for i in range(2)]
    X = Polyhedron(A=[[1.0 / s, 1.0 / s]], b=[1.0], lower=[0, 0], upper=[s, s])
    r = _verify(Game(players, shared_constraint=X), [0.5 * s, 0.5 * s])
    assert (r.verdict, r.variational, r.prices.equal) == ("equilibrium", "yes", "yes")
    assert [float(p[0]) for p in prices(r)] == pytest.approx([1.0, 1.0], rel=1e-9)


def test_nonconvex_polynomial_player_on_a_parametric_interval():
    # f1 = -(x1 - 1/2)^2 + x1 x2 (concave in x1), f2 = (x2 - 1)^2, x1 + x2 <= 1 on [0, 1]^2.
    # By hand: at (1/2, 1/2) player 1's slice is [0, 1/2], f1(0) = -1/4 < f1(1/2) = 1/4: gain
    # 1/2. At (1, 0): f1 = -(x1 - 1/2)^2 on [0, 1] has its minimum -1/4 at both ends, x1 = 1 is
    # one; player 2 is pinned at 0: a GNE; -F = (1, 2) is not in the normal cone of X at
    # (1, 0) (needs lam - mu_lo = 2 with lam <= 1): not variational.
    import sympy as sp

    from gnep import game_from_sympy

    x = sp.symbols("x1:3")
    g = game_from_sympy([("f1", [x[0]], -(x[0] - 0.5) ** 2 + x[0] * x[1], [x[0] >= 0, x[0] <= 1]),
                         ("f2", [x[1]], (x[1] - 1) ** 2, [x[1] >= 0, x[1] <= 1])],
                        shared_constraints=[x[0] + x[1] <= 1])
    r = _verify(g, [0.5, 0.5])
    assert r.verdict == "not an equilibrium"
    assert r.players[0].deviation_gain == pytest.approx(0.5, abs=1e-9)
    r = _verify(g, [1.0, 0.0])
    assert r.players[0].certificate == "global (exact)"
    assert (r.verdict, r.variational, r.prices.equal) == ("equilibrium", "no", "no")


@pytest.mark.parametrize("convex", [None, False])
@pytest.mark.parametrize("z", [[0.5, 0.5], [0.3, 0.7]])
def test_a_local_only_player_never_gets_variational_yes(convex, z):
    # p0 without gradient or cvxpy cost and convexity not asserted: its best response is
    # local only, so no point is certified and "variational" is at most "inconclusive" (by
    # hand both points are GNEs of the budget and (1/2, 1/2) is the VE).
    S = [Polyhedron(A=[[1.0]], b=lambda z, o=1 - i: [1.0 - z[o]], lower=0.0, upper=1.0, dim=1)
         for i in range(2)]
    pl = [Player("p0", 1, lambda z: (z[0] - 1) ** 2, S[0], convex=convex),
          _quad("p1", 1, 1.0, 1.0, S[1])]
    X = Polyhedron(A=[[1.0, 1.0]], b=[1.0], lower=[0, 0], upper=[1, 1])
    r = _verify(Game(pl, shared_constraint=X), z)
    assert r.verdict == "inconclusive"
    assert r.variational == ("inconclusive" if z == [0.5, 0.5] else "no")


# Invariance of the verdicts on random jointly convex games --------------------------------
def _lq_game(seed, cs=None, offs=None, ss=None):
    rng = np.random.default_rng(seed)
    sizes = [int(rng.integers(1, 3)) for _ in range(int(rng.integers(2, 4)))]
    N, n = len(sizes), sum(sizes)
    M = rng.standard_normal((n, n))
    Q = M @ M.T / n + 0.5 * np.eye(n) + 0.3 * rng.standard_normal((n, n))
    starts = np.cumsum([0, *sizes])
    sl = [slice(starts[i], starts[i + 1]) for i in range(N)]
    for s_ in sl:
        Q[s_, s_] = 0.5 * (Q[s_, s_] + Q[s_, s_].T) + np.eye(s_.stop - s_.start)
    q = 2.0 * rng.standard_normal(n) - 2.0
    A = np.abs(rng.standard_normal((int(rng.integers(1, 3)), n))) + 0.1
    b = 0.5 * A.sum(axis=1)
    cs = np.ones(N) if cs is None else np.asarray(cs, float)
    offs = np.zeros(N) if offs is None else np.asarray(offs, float)
    D = np.repeat(np.ones(N) if ss is None else np.asarray(ss, float), sizes)  # y = D x
    Ay = A / D
    players = []
    for i, s_ in enumerate(sl):
        def cost(y, i=i, s_=s_):
            x = y / D
            xi = x[s_]
            own = 0.5 * xi @ Q[s_, s_] @ xi + xi @ (Q[s_] @ x - Q[s_, s_] @ xi) + q[s_] @ xi
            return float(cs[i] * own + offs[i])

        def grad(y, i=i, s_=s_):
            return cs[i] * (Q[s_] @ (y / D) + q[s_]) / D[s_]

        S = Polyhedron(Ay[:, s_], lambda y, s_=s_: b - Ay @ y + Ay[:, s_] @ y[s_],
                       lower=0.0 * D[s_], upper=2.0 * D[s_], dim=sizes[i])
        players.append(Player(f"p{i}", sizes[i], cost, S, grad, convex=True))
    return Game(players, shared_constraint=Polyhedron(Ay, b, lower=0 * D, upper=2 * D)), D, N


@pytest.mark.parametrize("seed", [0, 3, 5])
def test_verdicts_invariant_on_random_jointly_convex_games(seed):
    from gnep import solve

    game, _, N = _lq_game(seed)
    z0 = solve(game, np.zeros(game.n), "gauss-seidel", maxiter=500, tol=1e-12).z
    rng = np.random.default_rng(seed)
    for delta in (0.0, 1e-6, 1e-3):
        z = z0 + delta * rng.standard_normal(game.n)
        r = _verify(game, z)
        base = (r.verdict, r.variational, r.prices.equal)
        for kw in (dict(cs=np.full(N, 1e6)), dict(cs=np.full(N, 1e-6)),
                   dict(offs=np.full(N, 1e3)), dict(ss=np.r_[1.0, 1e-4, np.ones(N - 2)])):
            g2, D, _ = _lq_game(seed, **kw)
            r2 = _verify(g2, z * D)
            assert (r2.verdict, r2.variational, r2.prices.equal) == base, (delta, kw)


# The slot game at points moved from Algorithm 1's output ----------------------------------
def _true_gain(game, k, z):
    """Player k's gain at z from its problem re-solved by cvxpy (its own cost and set data)."""
    import cvxpy as cp

    p = game.players[k]
    var = cp.Variable(p.size)
    problem = cp.Problem(cp.Minimize(p.cvxpy_cost(var, z)), p.feasible_set.constraints(var, z))
    problem.solve(solver=cp.CLARABEL)
    assert problem.status == cp.OPTIMAL
    v = np.asarray(var.value, float)
    return game.cost(k, z) - game.cost(k, game.with_block(z, k, v))


@pytest.mark.parametrize("seed", [0, 1, 4])
def test_slot_game_perturbed_points_no_false_certificate(seed):
    from ridecharge.slot import random_slot_instance, slot_game, slot_vector, solve_slot

    inst = random_slot_instance(seed, n_evs=6, n_rides=3, n_charges=3, ride_density=0.5,
                                charge_density=0.5, loss_range=(0.0, 2.0))
    res = solve_slot(inst, maxiter=50)
    z0 = slot_vector(inst, np.concatenate([res.ride_ev, res.charge_ev]),
                     res.y[:, : inst.n_rides], res.y[:, inst.n_rides:])
    game = slot_game(inst)
    assert _verify(game, z0).verdict == "equilibrium"
    rng = np.random.default_rng(seed)
    verdicts = set()
    for k in range(game.n_players):
        fset, sl = game.players[k].feasible_set, game.slices[k]
        for step in (1e-6, 1e-3, 1e-1):
            lo = np.where(np.isfinite(fset.lower), fset.lower, -1.0)
            up = np.where(np.isfinite(fset.upper), fset.upper, 1.0)
            target = fset.project(rng.uniform(lo, up), z0 if fset.parametric else None)
            z = z0.copy()
            z[sl] = (1 - step) * z0[sl] + step * target  # feasible: a convex combination
            r = _verify(game, z)
            verdicts.add(r.verdict)
            if r.verdict == "equilibrium":
                for j in range(game.n_players):
                    # cvxpy's answer is within its own tolerance of optimal: 1e-7 slack
                    assert _true_gain(game, j, z) <= r.players[j].tolerance + 1e-7, (k, step, j)
    assert "not an equilibrium" in verdicts  # the perturbations are not all invisible


def test_r4_no_variational_yes_from_prices_for_a_player_in_no_shared_row():
    # p0, p1 on the budget x0 + x1 <= 1 at their VE (1/2, 1/2); q: (x - 1)^2 on its own set
    # x <= 1/2 (a row X does not have), X bounds it by [0, 1] only. By hand z_q = 1/2 is q's
    # best response in its own set, so z is a GNE, and z is in X; but over X, q's cost still
    # descends (to 1): z does not solve VI(F, X). The prices of the budget say nothing of q.
    pl = [_quad("p0", 0, 1.0, 1.0, Polyhedron(A=[[1.0]], b=lambda z: [1.0 - z[1]], lower=0.0,
                                              upper=1.0, dim=1)),
          _quad("p1", 1, 1.0, 1.0, Polyhedron(A=[[1.0]], b=lambda z: [1.0 - z[0]], lower=0.0,
                                              upper=1.0, dim=1)),
          _quad("q", 2, 1.0, 1.0, Polyhedron(A=[[1.0]], b=[0.5], lower=0.0, upper=1.0, dim=1))]
    X = Polyhedron(A=[[1.0, 1.0, 0.0]], b=[1.0], lower=[0, 0, 0], upper=[1, 1, 1])
    r = _verify(Game(pl, shared_constraint=X), [0.5, 0.5, 0.5])
    assert r.verdict == "equilibrium"
    assert r.variational == "no"


def test_r2_a_slice_inverted_by_round_off_only_is_not_empty():
    # x0 + x1 <= 1 on [0, 1]^2, f_i = (x_i - 1)^2 at (1 + 2.2e-16, 0): by hand (1, 0) is a GNE
    # (p0 at its target, p1 pinned at 0). One ulp above 1, p1's slice [0, 1 - x0] reads
    # [0, -2.2e-16]: inverted by round-off, not an empty set (contrast R2's [0, -0.5]).
    x0 = float(np.nextafter(1.0, 2.0))
    assert 1.0 - x0 < 0.0
    r = _verify(shared_game([[1, 1]], [1], [1, 1]), [x0, 0.0])
    assert r.verdict == "equilibrium"
    assert all(np.isfinite(p.feasibility_violation) for p in r.players)


@pytest.mark.parametrize("offset", [1e-5, -1e-4])
def test_r5_smooth_cost_residual_with_finite_differences_still_refutes(offset):
    # (x - 0.3)^2 on [0, 1] without a gradient: by hand, at 0.3 + offset the cost descends
    # toward 0.3; the gain offset^2 is below eps, so only the first-order residual |offset|
    # (> tol) refutes the point, and the cost itself confirms its descent direction.
    p = Player("a", 1, lambda z: (z[0] - 0.3) ** 2, Box(0.0, 1.0), convex=True)
    r = _verify(Game([p]), [0.3 + offset])
    assert r.verdict == "not an equilibrium" and "first-order residual" in r.reason
