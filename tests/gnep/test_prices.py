"""Tests of gnep.prices: the players' prices of the shared rows, as verify reports them.

Ground truth: hand calculations (stated next to each test) and, on the catalogue games, the
multipliers of two other solvers (the semismooth Newton method on the KKT system and the exact
LQ solver), not the least-squares estimate under test.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gnep import examples, solve_kkt, solve_lq
from gnep.game import Game, Player
from gnep.lq import LQGame, random_lq_game
from gnep.prices import EQUAL_PRICES, PRICE_STATUSES, PlayerPrices, SharedPrices
from gnep.sets import Box, CvxpySet, Polyhedron
from gnep.verify import verify


def budget(c1: float = 1.0, c2: float = 1.0, s: float = 1.0, u1: float = 1.0) -> Game:
    """The classic two-player shared budget ``x1 + x2 <= 1``, ``cost_i = c_i (x_i - 1)^2``.

    Player 1's variable is ``y1 = s x1`` (other units, same game). By hand at a point
    ``(a, 1 - a)`` of the budget line (a GNE for every a in [0, 1]): player 1's stationarity
    ``2 c1 (a - 1) + lam1 = 0`` gives ``lam1 = 2 c1 (1 - a)``, player 2's ``lam2 = 2 c2 a``
    [cost per unit of budget]; the VE (common price) is ``c1 (1 - a) = c2 a``.
    """
    p1 = Player("p1", 1, lambda z: c1 * (z[0] / s - 1.0) ** 2,
                Polyhedron([[1.0 / s]], lambda z: [1.0 - z[1]], lower=0.0, upper=s * u1, dim=1),
                grad=lambda z: np.array([2.0 * c1 * (z[0] / s - 1.0) / s]), convex=True)
    p2 = Player("p2", 1, lambda z: c2 * (z[1] - 1.0) ** 2,
                Polyhedron([[1.0]], lambda z: [1.0 - z[0] / s], lower=0.0, upper=1.0, dim=1),
                grad=lambda z: np.array([2.0 * c2 * (z[1] - 1.0)]), convex=True)
    shared = Polyhedron([[1.0 / s, 1.0]], [1.0], lower=[0.0, 0.0], upper=[s * u1, 1.0])
    return Game([p1, p2], shared_constraint=shared, name="budget")


def prices_of(report) -> list[float]:
    return [float(p.prices[0]) for p in report.prices.players]


def test_variational_equilibrium_has_equal_prices():
    r = verify(budget(), [0.5, 0.5])
    assert r.verdict == "equilibrium" and r.variational == "yes"
    assert r.prices.status == "estimated"
    assert prices_of(r) == pytest.approx([1.0, 1.0], abs=1e-12)  # 2 (1 - 0.5), 2 * 0.5
    assert all(p.unique for p in r.prices.players)
    assert r.prices.equal == "yes"
    assert r.prices.spread[0] == pytest.approx(0.0, abs=1e-12)


def test_non_variational_gne_has_unequal_prices():
    r = verify(budget(), [0.3, 0.7])
    assert r.verdict == "equilibrium" and r.variational == "no"
    assert prices_of(r) == pytest.approx([1.4, 0.6], abs=1e-12)  # 2 (1 - 0.3), 2 * 0.3
    assert r.prices.equal == "no"
    assert r.prices.spread[0] == pytest.approx(0.8, abs=1e-12)
    assert "p1" in r.prices.equal_reason and "p2" in r.prices.equal_reason


def test_prices_scale_with_the_cost_and_relative_prices_do_not():
    base = verify(budget(), [0.3, 0.7]).prices
    scaled = verify(budget(c1=1e3), [0.3, 0.7]).prices
    # By hand: lam1 = 2 c1 (1 - a) = 1400 with c1 = 1000; player 2's is unchanged.
    assert scaled.players[0].prices[0] == pytest.approx(1400.0, rel=1e-12)
    assert scaled.players[1].prices[0] == pytest.approx(0.6, rel=1e-12)
    for b, s in zip(base.players, scaled.players, strict=True):
        assert s.relative[0] == pytest.approx(b.relative[0], rel=1e-9)
    assert scaled.equal == "no"


def test_a_common_cost_scale_keeps_equal_prices_equal():
    r = verify(budget(c1=1e4, c2=1e4), [0.5, 0.5])
    assert prices_of(r) == pytest.approx([1e4, 1e4], rel=1e-12)
    assert r.prices.equal == "yes" and r.variational == "yes"


def test_one_players_cost_scale_breaks_the_ve_in_prices_and_in_variational_alike():
    # At (0.5, 0.5) with c1 = 10: lam1 = 10, lam2 = 1; the VE moved to c1 (1 - a) = a.
    r = verify(budget(c1=10.0), [0.5, 0.5])
    assert prices_of(r) == pytest.approx([10.0, 1.0], rel=1e-12)
    assert r.prices.equal == "no" and r.variational == "no"
    a = 10.0 / 11.0
    r = verify(budget(c1=10.0), [a, 1.0 - a])
    assert prices_of(r) == pytest.approx([20.0 / 11.0] * 2, rel=1e-12)
    assert r.prices.equal == "yes" and r.variational == "yes"


@pytest.mark.parametrize("s", [1e-6, 1e3])
def test_prices_do_not_change_when_a_variable_is_rescaled_with_its_set(s):
    # y1 = s x1: the row reads y1 / s + x2 <= 1, its units (budget) unchanged: same prices.
    r = verify(budget(s=s), [0.3 * s, 0.7])
    assert prices_of(r) == pytest.approx([1.4, 0.6], rel=1e-9)
    ref = verify(budget(), [0.3, 0.7]).prices
    for p, q in zip(r.prices.players, ref.players, strict=True):
        assert p.relative[0] == pytest.approx(q.relative[0], rel=1e-9)


def test_harker_gne_with_a_bound_gives_a_price_range_and_unequal_prices():
    # At (10, 5): player 1 has x1 = 10 (upper bound) and the row active, g1 = 20 + 8/3 * 5
    # - 34 = -2/3, so lam1 + mu1 = 2/3: lam1 in [0, 2/3]. Player 2: g2 = 10 + 12.5 - 24.25
    # = -1.75, lam2 = 1.75 > 2/3: no common price; (10, 5) is not the VE (which is (5, 9)).
    r = verify(examples.harker().game, [10.0, 5.0])
    p1, p2 = r.prices.players
    assert not p1.unique and p2.unique
    assert (p1.lower[0], p1.upper[0]) == pytest.approx((0.0, 2.0 / 3.0), abs=1e-7)
    assert p2.prices[0] == pytest.approx(1.75, abs=1e-12)
    assert r.prices.equal == "no" and r.variational == "no"
    assert r.prices.spread[0] == pytest.approx(1.75 - 2.0 / 3.0, abs=1e-7)


def test_non_unique_multipliers_with_common_prices_are_equal():
    # Player 1's upper bound is 0.5: at (0.5, 0.5) lam1 + mu1 = 1, lam1 in [0, 1]; lam2 = 1.
    # lam = 1 is common (mu1 = 0): a VE, found by the joint program, not by the ranges.
    r = verify(budget(u1=0.5), [0.5, 0.5])
    p1 = r.prices.players[0]
    assert not p1.unique
    assert (p1.lower[0], p1.upper[0]) == pytest.approx((0.0, 1.0), abs=1e-8)
    assert r.variational == "yes" and r.prices.equal == "yes"
    assert "not unique" in r.prices.equal_reason


def test_inactive_shared_row_has_zero_prices():
    # Harker's VE (5, 9): 5 + 9 < 15, the row is slack, every price is 0 (complementarity).
    r = verify(examples.harker().game, [5.0, 9.0])
    assert prices_of(r) == [0.0, 0.0]
    assert not any(p.active[0] for p in r.prices.players)
    assert r.prices.equal == "yes" and r.variational == "yes"


def test_river_basin_ve_prices_match_the_newton_solvers_multipliers():
    ex = examples.river_basin()
    ve = ex.variational_equilibrium
    r = verify(ex.game, ve)
    kkt = solve_kkt(ex.game, ex.start, variational=True, tol=1e-12)
    assert kkt.converged
    for mine, theirs in zip(r.prices.players, kkt.multipliers, strict=True):
        assert mine.status == "estimated"
        assert np.allclose(mine.prices, theirs.shared, atol=1e-6 * max(1.0, np.max(theirs.shared)))
    assert r.prices.equal == "yes" and r.variational == "yes"


def test_normalized_equilibrium_prices_are_common_price_over_weight():
    # The LQ solver's normalized equilibrium with weights w: player i pays lam / w_i.
    lq = LQGame([[[2.0]], [[2.0]]], [[[0.0]], [[0.0]]], [[-2.0], [-2.0]], [0, 0], [1, 1],
                A_shared=[[1, 1]], b_shared=[1])  # the budget game: cost x^2 - 2x
    res = solve_lq(lq, weights=[1.0, 3.0])
    assert res.converged
    r = verify(lq.game(), res.z)
    expect = [m.shared[0] for m in res.multipliers]
    assert prices_of(r) == pytest.approx(expect, rel=1e-9)
    assert expect[0] == pytest.approx(3.0 * expect[1], rel=1e-9)
    assert r.prices.equal == "no" and r.variational == "no"


def test_non_kkt_point_is_not_estimated_and_says_why():
    # Costs x_i^2 pull both players to 0, but the point (0.5, 0.5) has the row active: a
    # price would have to be negative (-1), so no nonnegative price balances the gradient.
    p = [Player(f"p{i}", 1, lambda z, i=i: z[i] ** 2, Box(0.0, 1.0),
                grad=lambda z, i=i: np.array([2.0 * z[i]]), convex=True) for i in range(2)]
    g = Game(p, shared_constraint=Polyhedron([[1.0, 1.0]], [1.0], lower=[0, 0], upper=[1, 1]))
    r = verify(g, [0.5, 0.5])
    assert r.verdict == "not an equilibrium"
    assert r.prices.status == "not estimated"
    for q in r.prices.players:
        assert q.status == "not estimated" and np.all(np.isnan(q.prices))
        assert q.residual == pytest.approx(1.0, rel=1e-12)  # g_hat = 1, best price 0
        assert "residual" in q.reason
    assert r.prices.equal == "inconclusive"


def test_infeasible_point_is_not_estimated():
    r = verify(budget(), [0.8, 0.8])
    assert r.verdict == "not an equilibrium"
    assert r.prices.status == "not estimated" and "infeasible" in r.prices.reason
    assert all(np.all(np.isnan(p.prices)) for p in r.prices.players)


def test_nonlinear_shared_set_is_not_estimated():
    import cvxpy as cp

    disc = CvxpySet(lambda v, z: [cp.sum_squares(v) <= 1.0], 2)
    p = [Player(f"p{i}", 1, lambda z, i=i: (z[i] - 1.0) ** 2, Box(-1.0, 1.0), convex=True)
         for i in range(2)]
    r = verify(Game(p, shared_constraint=disc), [0.5, 0.5], merit=False)
    assert r.prices.status == "not estimated" and "CvxpySet" in r.prices.reason
    assert r.prices.players == ()


def test_box_shared_set_has_no_prices():
    p = [Player(f"p{i}", 1, lambda z, i=i: (z[i] - 0.5) ** 2, Box(0.0, 1.0), convex=True)
         for i in range(2)]
    r = verify(Game(p, shared_constraint=Box([0, 0], [1, 1])), [0.5, 0.5])
    assert r.prices.status == "not applicable"


def test_no_shared_constraint_gives_none():
    p = Player("a", 1, lambda z: (z[0] - 0.5) ** 2, Box(0, 1), convex=True)
    r = verify(Game([p]), [0.5])
    assert r.prices is None and r.to_dict()["prices"] is None


def test_report_exports_the_prices():
    r = verify(budget(), [0.3, 0.7])
    d = json.loads(r.to_json())
    assert d["prices"]["equal"] == "no"
    assert d["prices"]["players"][0]["prices"] == pytest.approx([1.4])
    text = str(r)
    assert "shared prices" in text and "equal prices        no" in text and "1.4" in text
    html = r._repr_html_()
    assert "shared prices" in html and "1.4" in html


def test_statuses_are_validated():
    with pytest.raises(Exception, match="status"):
        SharedPrices("guess", "")
    with pytest.raises(Exception, match="equal"):
        SharedPrices("estimated", "", equal="maybe")
    with pytest.raises(Exception, match="status"):
        PlayerPrices("a", "fine", "", [0.0], [0.0], [0.0], [0.0])
    assert "estimated" in PRICE_STATUSES and "yes" in EQUAL_PRICES


@settings(max_examples=40, deadline=None)
@given(a=st.floats(0.05, 0.95), c1=st.floats(1e-6, 1e6), c2=st.floats(1e-6, 1e6))
def test_budget_line_prices_by_hand_and_consistent_with_variational(a, c1, c2):
    r = verify(budget(c1=c1, c2=c2), [a, 1.0 - a])
    lam1, lam2 = 2.0 * c1 * (1.0 - a), 2.0 * c2 * a
    assert prices_of(r) == pytest.approx([lam1, lam2], rel=1e-9)
    assert r.verdict == "equilibrium"
    assert r.prices.equal == ("yes" if r.variational == "yes" else "no")
    # Player i tolerates a price change of tol times its price unit: clearly apart beyond.
    units = [p.unit[0] for p in r.prices.players]
    if abs(lam1 - lam2) > 10 * 1e-6 * sum(units):
        assert r.prices.equal == "no" and r.variational == "no"
    # The VE of these costs: c1 (1 - a) = c2 a; on it both must say yes.
    a_ve = c1 / (c1 + c2)
    r = verify(budget(c1=c1, c2=c2), [a_ve, 1.0 - a_ve])
    assert r.prices.equal == "yes" and r.variational == "yes"


def _catalogue_points():
    from gnep.testproblems import FK_PROBLEMS, fk_problem

    for name in FK_PROBLEMS:
        pb = fk_problem(name)
        if pb.game.shared_constraint is not None:
            for k, z in enumerate(pb.exact):
                yield pytest.param(pb.game, z, id=f"{name}-exact{k}")
    for ex in (examples.harker(), examples.river_basin()):
        for k, z in enumerate((*ex.equilibria, ex.variational_equilibrium)):
            yield pytest.param(ex.game, z, id=f"{ex.name}-{k}")


@pytest.mark.parametrize(("game", "z"), list(_catalogue_points()))
def test_equal_prices_agree_with_variational_on_the_catalogue(game, z):
    r = verify(game, z)
    assert r.verdict == "equilibrium"
    assert r.prices.status == "estimated"
    assert r.prices.equal in ("yes", "no")
    assert r.prices.equal == r.variational, (r.prices.equal_reason, r.variational_reason)


def test_fk_a11_ve_prices_by_hand():
    # A.11: cost1 = (x1 - 1)^2, cost2 = (x2 - 1/2)^2, x1 + x2 <= 1, no bounds. At the VE
    # (3/4, 1/4): lam1 = 2 (1 - 3/4) = 1/2, lam2 = 2 (1/2 - 1/4) = 1/2.
    from gnep.testproblems import fk_problem

    r = verify(fk_problem("A.11").game, [0.75, 0.25])
    assert prices_of(r) == pytest.approx([0.5, 0.5], abs=1e-12)
    assert r.prices.equal == "yes" and r.variational == "yes"


def test_a_slack_row_gets_no_price():
    # (0.3, 0.6): the budget row has slack 0.1, both players still want more (g = -1.4,
    # -0.8): no price may balance that; the row must not be taken as active.
    r = verify(budget(), [0.3, 0.6])
    assert r.verdict == "not an equilibrium"
    assert all(p.status == "not estimated" and not p.active[0] for p in r.prices.players)


@pytest.mark.parametrize("c1", [1e8, 1e10])
def test_scale_ratios_far_apart_ve_and_non_ve(c1):
    # The budget game with player 1's cost 1e8+ times player 2's. Non-VE GNE (0.3, 0.7):
    # lam1 = 1.4 c1, lam2 = 0.6: no common price. VE: c1 (1 - a) = a, a = c1 / (1 + c1),
    # common price 2 c1 / (1 + c1).
    r = verify(budget(c1=c1), [0.3, 0.7])
    assert prices_of(r) == pytest.approx([1.4 * c1, 0.6], rel=1e-9)
    assert r.prices.equal == "no" and r.variational == "no"
    a = c1 / (1.0 + c1)
    r = verify(budget(c1=c1), [a, 1.0 - a])
    assert r.verdict == "equilibrium"
    assert r.prices.equal == "yes" and r.variational == "yes"
    lam = 2.0 * c1 / (1.0 + c1)
    assert prices_of(r)[1] == pytest.approx(lam, rel=1e-6)


def test_a_near_ve_point_is_told_apart_by_the_prices():
    # a = 0.5 + 1e-5 on the budget line: lam1 = 2 (1 - a) = 0.99998, lam2 = 2 a = 1.00002,
    # 4e-5 apart, beyond tol = 1e-6 of either player's price unit (both of order 1).
    a = 0.5 + 1e-5
    r = verify(budget(), [a, 1.0 - a])
    assert prices_of(r) == pytest.approx([2 * (1 - a), 2 * a], abs=1e-12)
    assert r.prices.equal == "no" and r.variational == "no"
    assert "p1" in r.prices.equal_reason and "p2" in r.prices.equal_reason


def two_row_game(c: float) -> Game:
    """Player 1 owns x (cost c (x - 1)^2), player 2 owns (y1, y2) (cost sum (y_k - 1)^2),
    rows x + y1 <= 1 and x + y2 <= 1, all variables in [0, 1].

    By hand at (0.5, 0.5, 0.5), a GNE (each player is held at 0.5 by the rows): player 2's
    prices are unique, lam_A = lam_B = 2 (1 - 0.5) = 1; player 1 has one equation
    lam_A + lam_B = 2 c (1 - 0.5) = c, so each of its prices ranges over [0, c]. Common
    prices exist iff c = 2: the ranges meet row by row for every c >= 1, only the joint
    program tells.
    """
    A = np.array([[1.0, 1.0, 0.0], [1.0, 0.0, 1.0]])
    p1 = Player("p1", 1, lambda z: c * (z[0] - 1.0) ** 2,
                Polyhedron(A[:, :1], lambda z: 1.0 - A[:, 1:] @ z[1:], lower=0, upper=1, dim=1),
                grad=lambda z: np.array([2 * c * (z[0] - 1.0)]), convex=True)
    p2 = Player("p2", 2, lambda z: float(np.sum((z[1:] - 1.0) ** 2)),
                Polyhedron(A[:, 1:], lambda z: 1.0 - A[:, :1] @ z[:1], lower=0, upper=1, dim=2),
                grad=lambda z: 2 * (z[1:] - 1.0), convex=True)
    return Game([p1, p2], shared_constraint=Polyhedron(A, [1.0, 1.0], lower=0, upper=1, dim=3))


@pytest.mark.parametrize(("c", "equal"), [(2.0, "yes"), (1.0, "no"), (2.0 + 1e-4, "no"),
                                          (4.0, "no")])
def test_two_rows_need_the_joint_program(c, equal):
    r = verify(two_row_game(c), [0.5, 0.5, 0.5])
    assert r.verdict == "equilibrium"
    p1, p2 = r.prices.players
    assert not p1.unique and p2.unique
    np.testing.assert_allclose(p2.prices, [1.0, 1.0], atol=1e-12)
    np.testing.assert_allclose(p1.lower, [0.0, 0.0], atol=1e-7)
    np.testing.assert_allclose(p1.upper, [c, c], rtol=1e-7)
    assert r.prices.equal == equal
    assert r.variational == equal


def _pp(name, price, residual=0.0, active=True):
    one = np.array([price])
    return PlayerPrices(name, "estimated", "", one, one, one, one, residual, True,
                        np.array([active]), 0.0, np.array([1.0]))


def test_common_unique_prices_shortcut_by_hand():
    from gnep.prices import _common_unique_prices

    inv, coupled = np.ones((2, 1), bool), np.ones(1, bool)
    # Price units 1, tol 1e-6: each player tolerates 1e-6 minus its residual.
    assert _common_unique_prices((_pp("a", 1.0), _pp("b", 1.0 + 1.5e-6)), inv, coupled,
                                 1e-6)[0] == "yes"
    assert _common_unique_prices((_pp("a", 1.0), _pp("b", 1.0 + 2.5e-6)), inv, coupled,
                                 1e-6) is None
    assert _common_unique_prices((_pp("a", 1.0, 5e-7), _pp("b", 1.0 + 1.5e-6)), inv, coupled,
                                 1e-6) is None
    # A row slack for b: the common price is 0, a's must be within 1e-6 of it.
    assert _common_unique_prices((_pp("a", 5e-7), _pp("b", 0.0, active=False)), inv, coupled,
                                 1e-6)[0] == "yes"
    assert _common_unique_prices((_pp("a", 2e-6), _pp("b", 0.0, active=False)), inv, coupled,
                                 1e-6) is None


def test_equality_row_prices_may_be_negative():
    # x1 + x2 = 1 (an equality), cost_i = x_i^2 on [0, 1]: at (0.5, 0.5) g_i = 1, so
    # 1 + nu_i = 0: nu_i = -1 for both (the players would pay to be allowed less).
    # At (0.3, 0.7): nu1 = -0.6, nu2 = -1.4.
    p1 = Player("p1", 1, lambda z: z[0] ** 2,
                Polyhedron(A_eq=[[1.0]], b_eq=lambda z: [1.0 - z[1]], lower=0, upper=1, dim=1),
                grad=lambda z: np.array([2 * z[0]]), convex=True)
    p2 = Player("p2", 1, lambda z: z[1] ** 2,
                Polyhedron(A_eq=[[1.0]], b_eq=lambda z: [1.0 - z[0]], lower=0, upper=1, dim=1),
                grad=lambda z: np.array([2 * z[1]]), convex=True)
    g = Game([p1, p2], shared_constraint=Polyhedron(A_eq=[[1.0, 1.0]], b_eq=[1.0], lower=0,
                                                     upper=1, dim=2))
    r = verify(g, [0.5, 0.5])
    assert prices_of(r) == pytest.approx([-1.0, -1.0], abs=1e-12)
    assert r.prices.equal == "yes" and r.variational == "yes"
    r = verify(g, [0.3, 0.7])
    assert prices_of(r) == pytest.approx([-0.6, -1.4], abs=1e-12)
    assert r.prices.equal == "no" and r.variational == "no"


def test_prices_can_be_skipped():
    r = verify(budget(), [0.3, 0.7], prices=False)
    assert r.prices is None and r.variational == "no"
    assert "shared prices" not in str(r)


@pytest.mark.parametrize("seed", [0, 1, 3, 7, 9, 10])  # seeds whose VE has a positive price
def test_random_lq_ve_prices_match_the_exact_solver(seed):
    # The exact LQ solver's multipliers (active set / Lemke) against the estimate from each
    # player's stationarity alone, at the VE of a seeded strongly monotone game.
    lq = random_lq_game(3, 2, rng=seed, shared_rows=2)
    res = solve_lq(lq)
    assert res.converged and np.any(res.shared_prices > 1e-6)
    r = verify(lq.game(), res.z)
    assert r.verdict == "equilibrium" and r.variational == "yes"
    assert r.prices.equal == "yes"
    for mine, exact in zip(r.prices.players, res.multipliers, strict=True):
        assert mine.status == "estimated"
        scale = max(1.0, float(np.max(np.abs(exact.shared))))
        if mine.unique:
            np.testing.assert_allclose(mine.prices[:2], exact.shared, atol=1e-7 * scale)
        else:  # the exact multipliers are one choice among those that fit
            assert np.all(mine.lower[:2] <= exact.shared + 1e-7 * scale)
            assert np.all(exact.shared <= mine.upper[:2] + 1e-7 * scale)


def _enumerated_points():
    from gnep import enumerate_equilibria

    harker = LQGame([[[2.0]], [[2.0]]], [[[8 / 3]], [[5 / 4]]], [[-34.0], [-24.25]], [0, 0],
                    [10, 10], A_shared=[[1, 1]], b_shared=[15])
    games = [("harker", harker)] + [(f"random-1x{s}", random_lq_game(2, 1, rng=s, shared_rows=1))
                                    for s in range(4)]
    games += [(f"random-2x{s}", random_lq_game(2, 2, rng=s, shared_rows=2)) for s in range(2)]
    for name, g in games:
        for k, p in enumerate(enumerate_equilibria(g)):
            yield pytest.param(p, id=f"{name}-{k}")


@pytest.mark.parametrize("point", list(_enumerated_points()))
def test_equal_prices_agree_with_the_enumerations_own_lp(point):
    # enumerate_equilibria decides "variational" by its own LP over the active set it found
    # (common shared prices exist or not): ground truth independent of gnep.prices.
    r = point.report
    expect = "yes" if point.variational else "no"
    assert r.verdict == "equilibrium"
    assert r.prices.equal == expect, r.prices.equal_reason
    assert r.variational == expect


def test_excluded_coordinates_are_not_priced():
    # exclude=[1] holds player 2's variable fixed: its stationarity is not asked for.
    r = verify(budget(), [0.3, 0.7], exclude=[1])
    p1, p2 = r.prices.players
    assert p1.status == "estimated" and p1.prices[0] == pytest.approx(1.4, abs=1e-12)
    assert p2.status == "not estimated" and "excluded" in p2.reason
    assert r.prices.equal == "inconclusive"


def test_capacity_taken_by_one_operator_prices_by_hand():
    # Two operators, two stations of capacity 1, one assignment per operator and station,
    # linear costs c0 = (-1.5, -1.2), c1 = (-1.8, -1.1) on [0, 1]. At z = (1, 1, 0, 0)
    # operator 0 holds both chargers (a GNE: nobody can move). By hand: operator 0 at its
    # upper bounds, c0_s + lam_s + mu_s = 0, so lam_s in [0, -c0_s] = [0, 1.5], [0, 1.2];
    # operator 1 at its lower bounds, c1_s + lam_s - mu_s = 0, so lam_s >= -c1_s = 1.8, 1.1.
    # Station 0's ranges are apart: no common price, not the VE.
    A = np.array([[1.0, 0.0, 1.0, 0.0], [0.0, 1.0, 0.0, 1.0]])
    cs = [np.array([-1.5, -1.2]), np.array([-1.8, -1.1])]
    players = []
    for k in range(2):
        sl = slice(2 * k, 2 * k + 2)
        other = slice(2 - 2 * k, 4 - 2 * k)
        players.append(Player(
            f"op{k}", 2, lambda z, sl=sl, c=cs[k]: float(c @ z[sl]),
            Polyhedron(np.eye(2), lambda z, other=other: 1.0 - z[other], lower=0, upper=1, dim=2),
            grad=lambda z, c=cs[k]: c.copy(), convex=True))
    g = Game(players, shared_constraint=Polyhedron(A, [1.0, 1.0], lower=0, upper=1, dim=4))
    r = verify(g, [1.0, 1.0, 0.0, 0.0])
    assert r.verdict == "equilibrium"
    p0, p1 = r.prices.players
    np.testing.assert_allclose(p0.lower, [0.0, 0.0], atol=1e-7)
    np.testing.assert_allclose(p0.upper, [1.5, 1.2], rtol=1e-7)
    np.testing.assert_allclose(p1.lower, [1.8, 1.1], rtol=1e-7)
    assert np.all(p1.upper == np.inf)
    assert r.prices.equal == "no" and "row 0" in r.prices.equal_reason
    assert r.variational == "no"
    assert r.prices.spread[0] == pytest.approx(0.3, abs=1e-6)


def test_a_pinned_coordinate_absorbs_any_price():
    # Player 1's variable is pinned at 0.3 (lower = upper): its bound multiplier has either
    # sign, so any price of the row fits it: lam1 in [0, inf). Player 2: lam2 = 2 * 0.3.
    # Common price 0.6 fits both: a VE of the game where player 1 has no choice.
    p1 = Player("p1", 1, lambda z: (z[0] - 1.0) ** 2,
                Polyhedron([[1.0]], lambda z: [1.0 - z[1]], lower=0.3, upper=0.3, dim=1),
                grad=lambda z: np.array([2.0 * (z[0] - 1.0)]), convex=True)
    p2 = Player("p2", 1, lambda z: (z[1] - 1.0) ** 2,
                Polyhedron([[1.0]], lambda z: [1.0 - z[0]], lower=0.0, upper=1.0, dim=1),
                grad=lambda z: np.array([2.0 * (z[1] - 1.0)]), convex=True)
    g = Game([p1, p2], shared_constraint=Polyhedron([[1.0, 1.0]], [1.0], lower=[0.3, 0.0],
                                                     upper=[0.3, 1.0]))
    r = verify(g, [0.3, 0.7])
    q1, q2 = r.prices.players
    assert not q1.unique and q1.lower[0] == pytest.approx(0.0, abs=1e-7) and q1.upper[0] == np.inf
    assert q2.prices[0] == pytest.approx(0.6, abs=1e-12)
    assert r.prices.equal == "yes" and r.variational == "yes"


@pytest.mark.parametrize("s", [1e-300, 1e-16, 1.0, 1e9, 1e12, 1e300])
@pytest.mark.parametrize("rows", ["duplicate", "equality as two rows"])
def test_common_price_program_under_a_common_cost_scale(rows, s):
    # R1 through the linear program itself (non-unique multipliers, so the shortcut for
    # unique prices does not apply): x1 + x2 <= 1 written twice, or x1 + x2 = 1 written as
    # two opposite rows; f_i = s (x_i - 1)^2. By hand at (1/2, 1/2) each player needs a
    # total price s on the budget: common prices exist (the VE). At (0.3, 0.7) the totals
    # are 1.4 s and 0.6 s: none. A common cost scale changes neither answer.
    A = [[1.0], [1.0]] if rows == "duplicate" else [[1.0], [-1.0]]
    b0 = [1.0, 1.0] if rows == "duplicate" else [1.0, -1.0]
    sign = np.array([1.0, 1.0 if rows == "duplicate" else -1.0])
    players = [Player(f"p{i}", 1, lambda z, i=i: s * (z[i] - 1.0) ** 2,
                      Polyhedron(A, lambda z, i=i: np.array(b0) - sign * z[1 - i], lower=0.0,
                                 upper=1.0, dim=1),
                      grad=lambda z, i=i: np.array([2.0 * s * (z[i] - 1.0)]), convex=True)
               for i in range(2)]
    X = Polyhedron(np.array(A) * [[1.0, 1.0]], b0, lower=[0.0, 0.0], upper=[1.0, 1.0])
    g = Game(players, shared_constraint=X)
    r = verify(g, [0.5, 0.5])
    assert not any(p.unique for p in r.prices.players)
    assert (r.verdict, r.variational, r.prices.equal) == ("equilibrium", "yes", "yes")
    r = verify(g, [0.3, 0.7])
    assert (r.verdict, r.variational, r.prices.equal) == ("equilibrium", "no", "no")
