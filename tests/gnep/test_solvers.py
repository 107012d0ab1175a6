"""Tests of gnep.solve: convergence on the catalogue, cycles, options, errors."""

from __future__ import annotations

import numpy as np
import pytest

from gnep import examples, solve
from gnep.exceptions import ConvergenceError, InvalidInputError
from gnep.results import SolveResult
from gnep.solvers import METHODS, OPTIONS

ALL = pytest.mark.parametrize("method", METHODS)


def _is_fixed_point(game, z, tol=1e-7) -> bool:
    """Every player's best response at z is its own block (a (G)NE, independent check)."""
    return all(
        np.max(np.abs(game.best_response(i, z).v - z[s])) <= tol for i, s in enumerate(game.slices)
    )


@ALL
@pytest.mark.parametrize("mode", ["closed-form", "cvxpy", "scipy"])
def test_cournot_duopoly_every_method_and_best_response(method, mode):
    ex = examples.cournot(n_firms=2, best_response=mode)
    res = solve(ex.game, ex.start, method, tol=1e-10, maxiter=200)
    assert res.converged and res.status == "converged"
    np.testing.assert_allclose(res.z, ex.equilibria[0], atol=1e-6)
    assert res.method == method
    # Residual at z_0 (2 calls); per sweep, Jacobi reuses the residual's responses
    # (2 more for the next residual), Gauss–Seidel reuses at least the first player's.
    per_sweep = 2 if method == "jacobi" else 3
    assert res.best_response_calls <= 2 + per_sweep * res.nit
    if mode == "closed-form":  # no block repeats bit for bit before the end
        assert res.best_response_calls == 2 + per_sweep * res.nit
    assert res.residual <= 1e-10 and res.residuals.shape == (res.nit + 1,)


def test_cournot_five_firms_gauss_seidel_converges_jacobi_does_not():
    ex = examples.cournot(n_firms=5)
    gs = solve(ex.game, ex.start, "gauss-seidel", tol=1e-11, maxiter=500)
    assert gs.converged
    np.testing.assert_allclose(gs.z, ex.equilibria[0], atol=1e-8)
    jac = solve(ex.game, ex.start, "jacobi", tol=1e-11, maxiter=500)
    assert not jac.converged  # spectral radius (n-1)/2 = 2: bounds bind, a cycle appears
    assert jac.status in ("cycle", "maxiter")


def test_harker_gauss_seidel_reaches_the_ve_and_the_segment():
    ex = examples.harker()
    to_ve = solve(ex.game, np.array([0.0, 10.0]), "gauss-seidel", tol=1e-12, maxiter=500)
    assert to_ve.converged
    np.testing.assert_allclose(to_ve.z, ex.variational_equilibrium, atol=1e-9)
    to_seg = solve(ex.game, ex.start, "gauss-seidel", tol=1e-12)
    assert to_seg.converged and to_seg.nit == 2
    np.testing.assert_allclose(to_seg.z, [10.0, 5.0], atol=1e-12)
    assert ex.distance_to_known(to_seg.z) <= 1e-12
    reversed_order = solve(ex.game, ex.start, "gauss-seidel", order=["player2", "player1"],
                           tol=1e-12, maxiter=500)
    np.testing.assert_allclose(reversed_order.z, ex.variational_equilibrium, atol=1e-9)
    for res in (to_ve, to_seg, reversed_order):
        assert _is_fixed_point(ex.game, res.z)


def test_harker_generic_best_responses_reach_the_same_points():
    ex = examples.harker(closed_form=False)
    res = solve(ex.game, np.array([0.0, 10.0]), "gauss-seidel", tol=1e-10, maxiter=500)
    assert res.converged
    np.testing.assert_allclose(res.z, [5.0, 9.0], atol=1e-6)


def test_harker_jacobi_from_zero_is_a_reported_two_cycle():
    ex = examples.harker()
    res = solve(ex.game, ex.start, "jacobi", tol=1e-10, maxiter=1000)
    assert res.status == "cycle" and res.cycle_length == 2 and not res.converged
    pair = sorted(map(tuple, np.round(res.history[-2:], 6)))
    assert pair == [(5.0, 5.0), (10.0, 9.0)]
    damped = solve(ex.game, ex.start, "jacobi", damping=0.5, tol=1e-10, maxiter=2000)
    assert damped.converged
    np.testing.assert_allclose(damped.z, [5.0, 9.0], atol=1e-6)


def test_river_basin_gauss_seidel_reaches_a_gne():
    ex = examples.river_basin()
    for start in (ex.start, 0.5 * ex.variational_equilibrium):
        res = solve(ex.game, start, "gauss-seidel", tol=1e-12, maxiter=200)
        assert res.converged
        assert ex.game.shared_constraint.violation(res.z) <= 1e-9
        assert _is_fixed_point(ex.game, res.z)
    # The first pollution constraint is active at the GNE reached from 0.
    d = ex.game.shared_constraint.data()
    assert d["A"][0] @ res.z == pytest.approx(100.0)


def test_river_basin_jacobi_fails_cleanly_and_damped_jacobi_converges():
    ex = examples.river_basin()
    res = solve(ex.game, ex.start, "jacobi", tol=1e-10)
    assert res.status == "failed" and "empty" in res.message
    with pytest.raises(ConvergenceError, match="failed"):
        solve(ex.game, ex.start, "jacobi", raise_on_failure=True)
    damped = solve(ex.game, ex.start, "jacobi", damping=0.3, tol=1e-12, maxiter=500)
    assert damped.converged and _is_fixed_point(ex.game, damped.z)


def test_jacobi_oscillation_is_detected_not_looped_forever():
    ex = examples.jacobi_oscillation()
    res = solve(ex.game, ex.start, "jacobi", tol=1e-10, maxiter=10_000)
    assert res.status == "cycle" and res.cycle_length == 2
    assert res.nit == 2 and res.best_response_calls == 9  # residuals at z_0, z_1, z_2
    np.testing.assert_allclose(res.history[1], [1.0, 1.0, 1.0])
    np.testing.assert_allclose(res.history[2], [0.0, 0.0, 0.0])
    # From a generic start the orthogonal component halves each step: still a 2-cycle.
    generic = solve(ex.game, np.array([0.1, 0.3, 0.2]), "jacobi", tol=1e-9, maxiter=10_000)
    assert generic.status == "cycle" and generic.cycle_length == 2 and generic.nit < 100
    with pytest.raises(ConvergenceError, match="cycle of length 2"):
        solve(ex.game, ex.start, "jacobi", raise_on_failure=True)


@pytest.mark.parametrize(
    "kwargs", [{"method": "gauss-seidel"}, {"method": "jacobi", "damping": 0.5}],
    ids=["gauss-seidel", "damped-jacobi"],
)
def test_jacobi_oscillation_converges_with_gauss_seidel_or_damping(kwargs):
    ex = examples.jacobi_oscillation()
    res = solve(ex.game, ex.start, tol=1e-12, maxiter=500, **kwargs)
    assert res.converged
    np.testing.assert_allclose(res.z, ex.equilibria[0], atol=1e-10)


@ALL
def test_proximal_per_player_still_converges(method):
    ex = examples.cournot(n_firms=2)
    res = solve(ex.game, ex.start, method, proximal=[0.5, 2.0], maxiter=1000)
    assert res.converged and res.residual <= 1e-9
    np.testing.assert_allclose(res.z, ex.equilibria[0], rtol=1e-8)


@ALL
def test_maxiter_history_callback(method):
    ex = examples.cournot(n_firms=2)
    res = solve(ex.game, ex.start, method, maxiter=3)
    assert res.status == "maxiter" and res.nit == 3 and len(res.history) == 4
    np.testing.assert_array_equal(res.history[0], ex.start)
    np.testing.assert_array_equal(res.history[-1], res.z)
    with pytest.raises(ConvergenceError, match="maxiter=3"):
        solve(ex.game, ex.start, method, maxiter=3, raise_on_failure=True)
    seen: list[int] = []
    stopped = solve(ex.game, ex.start, method, callback=lambda k, z: seen.append(k) or k == 2)
    assert stopped.status == "stopped" and stopped.nit == 2 and seen == [1, 2]
    assert solve(ex.game, ex.start, method, keep_history=False).history == ()


@ALL
def test_start_outside_the_set_names_z0_and_the_player(method):
    ex = examples.harker()
    with pytest.raises(InvalidInputError, match=r"z0 is outside .*player 'player2'") as err:
        solve(ex.game, np.array([2.0, 11.0]), method)  # x2 > 10
    assert "player1" not in str(err.value)
    with pytest.raises(InvalidInputError, match=r"z0 is outside .*player 'player1'"):
        solve(ex.game, np.array([9.0, 8.0]), method)  # x1 + x2 = 17 > 15
    res = solve(ex.game, np.array([9.0, 8.0]), method, check_start=False, maxiter=500)
    assert res.status in ("converged", "cycle")


@ALL
def test_bad_z0_is_a_clear_error(method):
    game = examples.cournot().game
    with pytest.raises(InvalidInputError, match=r"z0 has shape \(3,\)"):
        solve(game, np.zeros(3), method)
    with pytest.raises(InvalidInputError, match="z0 contains NaN"):
        solve(game, [0.0, np.nan], method)
    with pytest.raises(InvalidInputError, match="z0 contains NaN or inf"):
        solve(game, [np.inf, 0.0], method)


def test_unknown_method_or_option_lists_valid_ones():
    game = examples.cournot().game
    with pytest.raises(ValueError, match=r"unknown method='newton'; valid methods: gauss-seidel, jacobi"):
        solve(game, np.zeros(2), "newton")
    with pytest.raises(ValueError, match=r"unknown option\(s\) \['tolerance'\].*valid options: tol"):
        solve(game, np.zeros(2), tolerance=1e-3)
    assert "damping" in OPTIONS and "callback" in OPTIONS


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"tol": 0.0}, "tol"),
        ({"maxiter": 0}, "maxiter"),
        ({"damping": 1.5}, "damping"),
        ({"damping": [1.0, 0.0]}, "damping"),
        ({"proximal": -1.0}, "proximal"),
        ({"proximal": [1.0, 1.0, 1.0]}, "one per player"),
        ({"order": [0, 0]}, "permutation"),
        ({"order": [1, 0], "method": "jacobi"}, "order is only meaningful"),
        ({"callback": 3}, "callback"),
    ],
)
def test_bad_option_values_name_the_option(kwargs, match):
    with pytest.raises(InvalidInputError, match=match):
        solve(examples.cournot().game, np.zeros(2), **kwargs)


def test_nan_cost_during_iteration_is_an_input_error():
    from gnep.game import Game, Player
    from gnep.sets import Box

    # The cost is NaN below 0.5 (think of a log barrier evaluated outside its domain).
    p = Player("p", 1, lambda z: float("nan") if z[0] < 0.5 else float(z[0]), Box(0.0, 1.0),
               grad=lambda z: np.array([1.0]))
    with pytest.raises(InvalidInputError, match="player 'p'"):
        solve(Game([p]), np.array([0.25]))


def test_solve_result_validation():
    with pytest.raises(ValueError, match="status='weird'"):
        SolveResult(np.zeros(1), False, "weird", "", 0)
    with pytest.raises(ValueError, match="contradicts"):
        SolveResult(np.zeros(1), True, "maxiter", "", 1)
    with pytest.raises(ValueError, match="cycle_length"):
        SolveResult(np.zeros(1), False, "cycle", "", 1)
    res = SolveResult(np.zeros(1), True, "converged", "ok", 1)
    assert res.success and not res.z.flags.writeable
    assert res.multipliers is None  # the best-response schemes compute none
    with pytest.raises(ValueError, match="PlayerMultipliers"):
        SolveResult(np.zeros(1), True, "converged", "ok", 1, multipliers=(1.0,))


def test_best_response_schemes_report_no_multipliers():
    ex = examples.harker()
    assert solve(ex.game, ex.start).multipliers is None


# -- honest statuses (issue 10) -----------------------------------------------


def _shared_budget_game():
    """Three firms, cost 0.5 x_i^2 - a_i x_i, a = (4, 6, 8), x >= 0, x1 + x2 + x3 <= 9."""
    import sympy as sp

    from gnep import game_from_sympy

    xs = sp.symbols("x1 x2 x3")
    a = (4.0, 6.0, 8.0)
    players = [
        (f"firm{i + 1}", [xs[i]], 0.5 * xs[i] ** 2 - a[i] * xs[i], [xs[i] >= 0]) for i in range(3)
    ]
    return game_from_sympy(players, shared_constraints=[xs[0] + xs[1] + xs[2] <= 9]), np.array(a)


def _in_budget_gne_set(z, a, tol=1e-9):
    """By hand: BR_i = min(a_i, 9 - sum_{j != i} x_j) (>= 0). Since sum(a) = 18 > 9, a GNE
    has the budget binding (else x = a), and then x_i = 9 - sum_{j != i} x_j is a best
    response iff x_i <= a_i. So the GNE set is {x >= 0, sum x = 9, x <= a}."""
    return bool(abs(z.sum() - 9.0) <= tol * 9 and np.all(z >= -tol) and np.all(z <= a + tol))


def test_shared_budget_sympy_game_converges_at_the_default_tolerance_to_a_verified_gne():
    from gnep import verify

    game, a = _shared_budget_game()
    res = solve(game, np.zeros(3), "gauss-seidel")
    assert res.status == "converged" and res.residual <= 1e-9
    # By hand from 0: x1 = min(4, 9) = 4, x2 = min(6, 9 - 4) = 5, x3 = min(8, 0) = 0.
    np.testing.assert_allclose(res.z, [4.0, 5.0, 0.0], atol=1e-9)
    assert _in_budget_gne_set(res.z, a)
    assert verify(game, res.z).verdict == "equilibrium"
    damped = solve(game, np.zeros(3), "jacobi", damping=0.5)
    assert damped.converged and _in_budget_gne_set(damped.z, a)
    assert verify(game, damped.z).verdict == "equilibrium"


def test_jacobi_empty_set_names_the_player_and_suggests_damping():
    game, _ = _shared_budget_game()
    res = solve(game, np.zeros(3), "jacobi")  # z_1 = a = (4, 6, 8): firm1 has 0 <= x1 <= -5
    assert res.status == "failed" and res.nit == 1
    assert "player 'firm1'" in res.message and "empty" in res.message
    assert "damping" in res.message
    assert np.isinf(res.residual)  # firm1's set is empty at the returned z


@pytest.mark.parametrize("kwargs", [{"proximal": 1e10}, {"damping": 1e-10}], ids=["prox", "damp"])
@pytest.mark.parametrize("which", ["cournot", "unit-box"])
@ALL
def test_huge_proximal_or_tiny_damping_is_stalled_not_converged(method, kwargs, which):
    if which == "cournot":
        game, start = examples.cournot(n_firms=2).game, examples.cournot(n_firms=2).start
    else:  # variables of size 1: the old step rule called the start "converged"
        game, start = _damped_oscillation_game(0.5), np.array([1.0, 1.0])
    res = solve(game, start, method, **kwargs)
    assert res.status == "stalled" and not res.converged and res.nit == 1
    assert res.residual > 0.1  # the start is far from a best response to itself
    np.testing.assert_allclose(res.z, start, atol=1e-6)
    with pytest.raises(ConvergenceError, match="stalled"):
        solve(game, start, method, raise_on_failure=True, **kwargs)


def _doubling_game():
    """BR_1 = 2 x2, BR_2 = 2 x1 on the real line: the iterates double every sweep."""
    from gnep.game import Game, Player
    from gnep.sets import Box

    def player(name, own, other):
        return Player(
            name, 1, lambda z: 0.5 * z[own] ** 2 - 2.0 * z[own] * z[other],
            Box(-np.inf, np.inf), best_response=lambda z: np.array([2.0 * z[other]]),
        )

    return Game([player("a", 0, 1), player("b", 1, 0)])


@ALL
def test_divergent_run_is_diverged(method):
    res = solve(_doubling_game(), np.array([1.0, 1.0]), method, maxiter=200)
    assert res.status == "diverged" and "diverged" in res.message
    # Stopped at the growth limit (1e12 times the start's scale 2), long before maxiter.
    assert 1e12 < np.max(np.abs(res.z)) < 1e14 and res.nit < 60


def _damped_oscillation_game(rho):
    """BR_1 = -rho x2, BR_2 = -rho x1: Jacobi from (1, 1) gives z_k = (-rho)^k (1, 1)."""
    from gnep.game import Game, Player
    from gnep.sets import Box

    def player(name, own, other):
        return Player(
            name, 1, lambda z: 0.5 * z[own] ** 2 + rho * z[own] * z[other], Box(-2.0, 2.0),
            best_response=lambda z: np.array([-rho * z[other]]),
        )

    return Game([player("a", 0, 1), player("b", 1, 0)])


def test_convergent_jacobi_oscillation_is_not_a_cycle():
    res = solve(_damped_oscillation_game(0.9), np.array([1.0, 1.0]), "jacobi", maxiter=1000)
    assert res.status == "converged", res.message
    np.testing.assert_allclose(res.z, [0.0, 0.0], atol=1e-8)
    # the residual (1 + rho)|z_k| / s falls by rho each sweep, through the oscillation
    assert np.all(np.diff(res.residuals) < 0)


def test_residual_history_and_final_residual_are_the_undamped_fixed_point_residual():
    ex = examples.cournot(n_firms=2)
    res = solve(ex.game, ex.start, "jacobi", damping=0.5, maxiter=5)
    assert res.status == "maxiter" and res.residuals.shape == (6,)
    # Independent recomputation: plain best responses at the last iterate, scaled per block.
    raw = [np.max(np.abs(ex.game.best_response(i, res.z).v - res.z[s]))
           for i, s in enumerate(ex.game.slices)]
    np.testing.assert_allclose(res.player_residuals, np.array(raw) / res.scale, rtol=1e-12)
    assert res.residual == pytest.approx(max(raw[0] / res.scale[0], raw[1] / res.scale[1]))
    assert res.residuals[-1] == pytest.approx(res.residual)


def test_tolerance_is_per_block_scale_invariant():
    """Rescaling every variable (and its set) by c leaves status and nit unchanged."""
    from gnep.game import Game, Player
    from gnep.sets import Box

    def game(c):
        # p1: min (x1 - x2/2 - c)^2 on [0, 4c]; p2: min (x2 - x1/2)^2 on [0, 4c]
        p1 = Player("p1", 1, lambda z: (z[0] - 0.5 * z[1] - c) ** 2, Box(0.0, 4 * c),
                    best_response=lambda z: np.array([0.5 * z[1] + c]))
        p2 = Player("p2", 1, lambda z: (z[1] - 0.5 * z[0]) ** 2, Box(0.0, 4 * c),
                    best_response=lambda z: np.array([0.5 * z[0]]))
        return Game([p1, p2])

    base = solve(game(1.0), np.zeros(2), "gauss-seidel", tol=1e-9)
    assert base.converged
    for c in (1e-6, 1e6):
        res = solve(game(c), np.zeros(2), "gauss-seidel", tol=1e-9)
        assert (res.status, res.nit) == (base.status, base.nit)
        np.testing.assert_allclose(res.z / c, base.z, rtol=1e-12)


def test_unbounded_best_response_fails_fast_naming_the_player():
    import warnings

    from gnep.exceptions import UnboundedError
    from gnep.game import Game, Player
    from gnep.sets import Box

    scipy_player = Player("grow", 1, lambda z: -z[0], Box(0.0, np.inf),
                          grad=lambda z: np.array([-1.0]))
    cvxpy_player = Player("grow", 1, lambda z: -z[0], Box(0.0, np.inf),
                          cvxpy_cost=lambda v, z: -v[0])
    for p in (scipy_player, cvxpy_player):
        with warnings.catch_warnings():
            warnings.simplefilter("error")  # no raw scipy/cvxpy warning may escape
            res = solve(Game([p]), np.array([0.0]))
        assert res.status == "failed"
        assert "player 'grow'" in res.message and "unbounded" in res.message
        with pytest.raises(ConvergenceError) as err:
            solve(Game([p]), np.array([0.0]), raise_on_failure=True)
        assert isinstance(err.value.__cause__, UnboundedError)


def test_statuses_are_documented_in_one_table_and_in_the_docs():
    from pathlib import Path

    import gnep.results as results

    table = results.__doc__
    schemes = (Path(__file__).parents[2] / "docs" / "schemes.md").read_text()
    section = schemes[schemes.index("## Solver statuses"):]
    for status in results.STATUSES:
        assert f"\n``{status}``" in table
        assert f"`{status}`" in section


def test_solve_result_html_repr():
    ex = examples.cournot(n_firms=2)
    res = solve(ex.game, ex.start, tol=1e-10)
    page = res._repr_html_()
    assert page.startswith("<table>") and "converged" in page and "fixed-point residual" in page
    cyc = solve(examples.harker().game, examples.harker().start, "jacobi", tol=1e-10, maxiter=1000)
    assert "cycle length" in cyc._repr_html_()


def _contraction_game(c=1.0):
    from gnep.game import Game, Player
    from gnep.sets import Box

    p1 = Player("p1", 1, lambda z: (z[0] - 0.5 * z[1] - c) ** 2, Box(0.0, 4 * c),
                best_response=lambda z: np.array([0.5 * z[1] + c]))
    p2 = Player("p2", 1, lambda z: (z[1] - 0.5 * z[0]) ** 2, Box(0.0, 4 * c),
                best_response=lambda z: np.array([0.5 * z[0]]))
    return Game([p1, p2])


@ALL
@pytest.mark.parametrize("damping", [1.0, 0.5, 0.2])
def test_stop_rule_matches_an_independent_recomputation(method, damping):
    """The first iteration with step <= tol and residual <= tol, both per block over the
    block scale s = 4 (the bound width [0, 4] exceeds every magnitude), recomputed by hand
    from the history with the closed forms BR_1 = x2/2 + 1, BR_2 = x1/2."""
    tol = 1e-9
    res = solve(_contraction_game(), np.zeros(2), method, damping=damping, tol=tol, maxiter=500)
    assert res.converged
    hist = np.array(res.history)
    br = np.stack([0.5 * hist[:, 1] + 1.0, 0.5 * hist[:, 0]], axis=1)
    resid = np.max(np.abs(br - hist), axis=1) / 4.0
    step = np.r_[np.inf, np.max(np.abs(np.diff(hist, axis=0)), axis=1) / 4.0]
    np.testing.assert_allclose(res.residuals, resid, rtol=1e-9, atol=1e-18)
    first = int(np.flatnonzero((step <= tol) & (resid <= tol))[0])
    assert res.nit == first
    # with damping the residual, not the step, is what holds the run back
    if damping < 1.0:
        assert step[first - 1] <= tol < resid[first - 1]


def test_cycle_is_reported_at_the_first_repeat_within_tol():
    """Theocharis' triopoly from a generic start: the component orthogonal to 1 halves each
    sweep, so z_k approaches a 2-cycle; the cycle is reported at the first k with
    max|z_k - z_(k-2)| / 2 <= tol (block scale 2 = the width of [0, 2])."""
    ex = examples.jacobi_oscillation()
    tol = 1e-9
    res = solve(ex.game, np.array([0.1, 0.3, 0.2]), "jacobi", tol=tol, maxiter=10_000)
    assert res.status == "cycle" and res.cycle_length == 2
    hist = np.array(res.history)
    gaps = np.max(np.abs(hist[2:] - hist[:-2]), axis=1) / 2.0
    assert res.nit == int(np.flatnonzero(gaps <= tol)[0]) + 2


def test_residual_is_the_max_norm_of_a_multi_variable_block():
    from gnep.game import Game, Player
    from gnep.sets import Box

    def br1(z):
        return np.array([0.5 * z[2] + 1.0, 0.25 * z[2]])

    def br2(z):
        return np.array([0.25 * (z[0] + z[1])])

    p1 = Player("two", 2, lambda z: float(np.sum((z[:2] - br1(z)) ** 2)), Box([0.0, 0.0], [4.0, 4.0]),
                best_response=br1)
    p2 = Player("one", 1, lambda z: float((z[2] - br2(z)[0]) ** 2), Box(0.0, 4.0),
                best_response=br2)
    res = solve(Game([p1, p2]), np.array([3.0, 0.0, 2.0]), "jacobi", maxiter=2)
    z = res.z
    by_hand = np.array([np.max(np.abs(br1(z) - z[:2])), abs(br2(z)[0] - z[2])]) / 4.0
    np.testing.assert_allclose(res.player_residuals, by_hand, rtol=1e-12)


@ALL
@pytest.mark.parametrize("damping", [1.0, 0.3])
def test_block_scale_without_bounds_is_the_largest_magnitude_seen(method, damping):
    """No finite bounds: s_i is the running maximum of |z_i| and |BR_i(z)| over the run,
    recomputed here from the history with the closed forms (BR_1 = x2/2 + 1, BR_2 = x1/2)."""
    from gnep.game import Game, Player
    from gnep.sets import Box

    p1 = Player("p1", 1, lambda z: (z[0] - 0.5 * z[1] - 1.0) ** 2, Box(0.0, np.inf),
                best_response=lambda z: np.array([0.5 * z[1] + 1.0]))
    p2 = Player("p2", 1, lambda z: (z[1] - 0.5 * z[0]) ** 2, Box(0.0, np.inf),
                best_response=lambda z: np.array([0.5 * z[0]]))
    tol = 1e-9
    res = solve(Game([p1, p2]), np.zeros(2), method, damping=damping, tol=tol, maxiter=500)
    assert res.converged
    hist = np.array(res.history)
    br = np.stack([0.5 * hist[:, 1] + 1.0, 0.5 * hist[:, 0]], axis=1)
    scale = np.maximum.accumulate(np.maximum(np.abs(hist), np.abs(br)), axis=0)
    diff = np.abs(br - hist)
    with np.errstate(invalid="ignore"):
        resid = np.max(np.where(diff == 0.0, 0.0, diff / scale), axis=1)  # 0/0 counts as 0
    np.testing.assert_allclose(res.residuals, resid, rtol=1e-9, atol=1e-18)
    np.testing.assert_allclose(res.scale, scale[-1], rtol=1e-12)
