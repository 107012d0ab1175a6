"""Semismooth Newton on the KKT system: hand-solved games, the exact LQ solver, direct KKT residuals."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import gnep
from gnep import Box, Game, Player, Polyhedron
from gnep.examples import harker
from gnep.exceptions import InvalidInputError
from gnep.kkt import solve_kkt
from gnep.lq import LQGame, random_lq_game, solve_lq


def exp_game():
    """cost_i = exp(x_i) - 3 x_i on [-5, 5], shared x1 + x2 <= 1 (players' sets are its slices)."""
    players = []
    for i in range(2):
        j = 1 - i
        players.append(Player(
            f"p{i}", 1,
            lambda z, i=i: float(np.exp(z[i]) - 3 * z[i]),
            Polyhedron([[1.0]], lambda z, j=j: [1.0 - z[j]], lower=-5.0, upper=5.0, dim=1),
            grad=lambda z, i=i: np.array([np.exp(z[i]) - 3.0]),
            convex=True,  # exp(x) - 3x is convex: verify may certify (else "inconclusive")
        ))
    shared = Polyhedron([[1.0, 1.0]], [1.0], lower=[-5, -5], upper=[5, 5])
    return Game(players, shared_constraint=shared)


def test_harker_ve_and_gne():
    g = harker().game
    ve = solve_kkt(g, [0.0, 0.0], variational=True)
    assert ve.converged
    np.testing.assert_allclose(ve.z, [5.0, 9.0], atol=1e-10)
    np.testing.assert_allclose(ve.shared_prices, [0.0], atol=1e-10)
    # A GNE from another start: on the published equilibrium set {(5, 9)} ∪ {(t, 15 - t): 9 <= t <= 10}.
    for start in ([10.0, 10.0], [10.0, 4.0], [9.5, 5.5]):
        res = solve_kkt(g, start)
        assert res.converged
        x1, x2 = res.z
        on_segment = 9 - 1e-8 <= x1 <= 10 + 1e-8 and abs(x1 + x2 - 15) <= 1e-8
        assert np.allclose(res.z, [5, 9], atol=1e-8) or on_segment
        assert gnep.verify(g, res.z).verdict == "equilibrium"


def test_nonlinear_ve_hand_solved():
    # Unconstrained x_i = ln 3 would break x1 + x2 <= 1: the VE is symmetric, x = (1/2, 1/2),
    # with the common price lam = 3 - e^(1/2).
    g = exp_game()
    res = solve_kkt(g, [0.0, 0.0], variational=True)
    assert res.converged
    np.testing.assert_allclose(res.z, [0.5, 0.5], atol=1e-10)
    lam = 3 - np.exp(0.5)
    np.testing.assert_allclose(res.shared_prices, [lam], atol=1e-10)
    np.testing.assert_allclose([m.shared[0] for m in res.multipliers], [lam, lam], atol=1e-10)
    # Normalized with weights (1, 2): e^x1 - 3 + lam = 0, e^x2 - 3 + lam / 2 = 0, x1 + x2 = 1.
    res = solve_kkt(g, [0.0, 0.0], variational=True, weights=[1.0, 2.0])
    assert res.converged
    x1, x2 = res.z
    lam = res.shared_prices[0]
    np.testing.assert_allclose([np.exp(x1) - 3 + lam, np.exp(x2) - 3 + lam / 2, x1 + x2 - 1], 0, atol=1e-9)
    assert lam > 0
    np.testing.assert_allclose([m.shared[0] for m in res.multipliers], [lam, lam / 2], atol=1e-12)


def test_nonlinear_gne_has_player_specific_prices():
    # GNE: any x1 + x2 = 1 with 3 - e^{x_i} >= 0; each player's own price is 3 - e^{x_i}.
    g = exp_game()
    res = solve_kkt(g, [0.9, -0.4])
    assert res.converged
    x = res.z
    assert abs(x.sum() - 1) <= 1e-9 and np.all(x <= np.log(3) + 1e-9)
    np.testing.assert_allclose([m.own[0] for m in res.multipliers], 3 - np.exp(x), atol=1e-9)
    assert gnep.verify(g, x).verdict == "equilibrium"


def test_nonlinear_parametric_row():
    # p1: min (x1 - 2)^2 s.t. x1 <= 1 - x2^2 / 2; p2: min (x2 - 1)^2 on [0, 2].
    # By hand: x2 = 1, x1 = 1/2, p1's multiplier 2 (2 - 1/2) = 3.
    p1 = Player("p1", 1, lambda z: float((z[0] - 2) ** 2),
                Polyhedron([[1.0]], lambda z: [1.0 - 0.5 * z[1] ** 2], dim=1),
                grad=lambda z: np.array([2 * (z[0] - 2)]))
    p2 = Player("p2", 1, lambda z: float((z[1] - 1) ** 2), Box(0.0, 2.0),
                grad=lambda z: np.array([2 * (z[1] - 1)]))
    res = solve_kkt(Game([p1, p2]), [0.0, 0.0])
    assert res.converged
    np.testing.assert_allclose(res.z, [0.5, 1.0], atol=1e-9)
    np.testing.assert_allclose(res.multipliers[0].own, [3.0], atol=1e-7)
    np.testing.assert_allclose(res.multipliers[1].lower, [0.0], atol=1e-12)


@settings(max_examples=10)
@given(st.integers(0, 2**31 - 1))
def test_matches_the_exact_lq_solver(seed):
    lq = random_lq_game(4, size=2, rng=seed, shared_rows=2)
    exact = solve_lq(lq)  # a different method (active set / LCP) on the same game
    res = solve_kkt(lq.game(), np.zeros(lq.n), variational=True, jacobian=lambda z: lq.pseudo_jacobian())
    assert exact.converged and res.converged
    np.testing.assert_allclose(res.z, exact.z, atol=1e-8)
    np.testing.assert_allclose(res.shared_prices, exact.shared_prices, atol=1e-8)
    # KKT residual of each player computed directly from the data.
    F = lq.pseudo_jacobian() @ res.z + lq.offset()
    for s, mu in zip(lq.slices, res.multipliers, strict=True):
        stat = F[s] + lq.A_shared[:, s].T @ mu.shared - mu.lower + mu.upper
        np.testing.assert_allclose(stat, 0.0, atol=1e-8)
        assert np.all(mu.lower * (res.z[s] - lq.lower[s]) <= 1e-8)
        assert np.all(mu.upper * (lq.upper[s] - res.z[s]) <= 1e-8)
    assert np.all(res.shared_prices * (lq.b_shared - lq.A_shared @ res.z) <= 1e-8)


def test_to_solve_result_carries_the_multipliers():
    # The weighted exp game above: lam and lam / 2 by hand-checked stationarity.
    g = exp_game()
    res = solve_kkt(g, [0.0, 0.0], variational=True, weights=[1.0, 2.0])
    sr = res.to_solve_result()
    assert isinstance(sr, gnep.SolveResult) and sr.status == res.status and sr.converged
    np.testing.assert_array_equal(sr.z, res.z)
    assert sr.method == "kkt-newton" and sr.nit == res.nit
    assert sr.multipliers == res.multipliers
    failed = solve_kkt(harker().game, [0.0, 0.0], variational=True, maxiter=1).to_solve_result()
    assert failed.status == "maxiter" and failed.multipliers is None


def test_statuses_and_errors():
    g = harker().game
    res = solve_kkt(g, [0.0, 0.0], variational=True, maxiter=1)
    assert res.status == "maxiter" and not res.converged
    assert len(res.merit_history) == 2 and res.merit_history[1] < res.merit_history[0]
    with pytest.raises(InvalidInputError, match="shared_constraint"):
        solve_kkt(Game([Player("a", 1, lambda z: z[0] ** 2, Box(0, 1))]), [0.5], variational=True)
    with pytest.raises(InvalidInputError, match="weights"):
        solve_kkt(g, [0.0, 0.0], weights=[1.0, 0.0])
    with pytest.raises(InvalidInputError, match="tol"):
        solve_kkt(g, [0.0, 0.0], tol=-1.0)


def test_stalls_honestly_on_a_nonconvex_merit_minimum():
    # F(x) = x^2 + 1 on R has no zero: Psi = 0.5 (x^2 + 1)^2 has a minimum at 0 that is no solution.
    p = Player("a", 1, lambda z: float(z[0] ** 3 / 3 + z[0]), Box(-np.inf, np.inf),
               grad=lambda z: np.array([z[0] ** 2 + 1.0]))
    res = solve_kkt(Game([p]), [1.0], maxiter=200)
    assert not res.converged and res.status in ("stalled", "maxiter")


def test_lq_game_with_own_rows_matches_solve_lq():
    lq = LQGame([np.eye(2) * 2, np.eye(2)], [np.full((2, 2), 0.2), np.full((2, 2), -0.1)],
                [[-3.0, -1.0], [-2.0, 2.0]], np.full(4, -3.0), np.full(4, 3.0),
                A=[[[1.0, 1.0]], None], b=[[1.0], None])
    exact = solve_lq(lq)
    res = solve_kkt(lq.game(), np.zeros(4))
    assert res.converged
    np.testing.assert_allclose(res.z, exact.z, atol=1e-9)
    np.testing.assert_allclose(res.multipliers[0].own, exact.multipliers[0].own, atol=1e-8)


def test_line_search_rescues_newton_from_a_far_start():
    # F(x) = arctan(x): pure Newton from |x0| > 1.39 diverges (x <- x - arctan(x)(1 + x^2));
    # the Armijo search on 0.5 F^2 shortens the steps and reaches the zero x = 0.
    p = Player("a", 1, lambda z: float(z[0] * np.arctan(z[0]) - 0.5 * np.log1p(z[0] ** 2)),
               Box(-np.inf, np.inf), grad=lambda z: np.array([np.arctan(z[0])]))
    res = solve_kkt(Game([p]), [3.0], maxiter=50)
    assert res.converged
    assert abs(res.z[0]) <= 1e-10
    assert all(b <= a for a, b in zip(res.merit_history, res.merit_history[1:], strict=False))
