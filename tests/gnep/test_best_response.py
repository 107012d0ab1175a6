"""Tests of gnep.best_response: generic (cvxpy, scipy) best responses vs closed forms."""

from __future__ import annotations

import cvxpy as cp
import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from gnep import examples
from gnep.best_response import BestResponse
from gnep.exceptions import InfeasibleError, InvalidInputError, SolverError
from gnep.game import Game, Player
from gnep.sets import Box, CvxpySet, Polyhedron

quantities = arrays(np.float64, 3, elements=st.floats(min_value=0.0, max_value=60.0))


@pytest.mark.parametrize("mode", ["cvxpy", "scipy"])
@given(z=quantities, i=st.integers(0, 2))
def test_generic_best_responses_equal_cournot_closed_form(mode, z, i):
    closed = examples.cournot(n_firms=3).game
    generic = examples.cournot(n_firms=3, best_response=mode).game
    ref = closed.best_response(i, z)
    got = generic.best_response(i, z)
    assert ref.method == "closed-form"
    assert got.method.startswith(mode)
    np.testing.assert_allclose(got.v, ref.v, atol=1e-6)
    assert got.cost == pytest.approx(ref.cost, abs=1e-6)
    assert got.cost == pytest.approx(generic.cost(i, generic.with_block(z, i, got.v)))


@pytest.mark.parametrize("mode", ["cvxpy", "scipy"])
@given(z=quantities, i=st.integers(0, 2), mu=st.floats(0.1, 10.0))
def test_proximal_best_response_matches_closed_form(mode, z, i, mu):
    # argmin b v^2 + (c - a + b Q_-i) v + mu/2 (v - z_i)^2 over [0, cap].
    ex = examples.cournot(n_firms=3, best_response=mode)
    a, b, c, cap = 100.0, 1.0, [10.0, 15.0, 20.0][i], 100.0
    others = z.sum() - z[i]
    expected = np.clip((a - c - b * others + mu * z[i]) / (2 * b + mu), 0.0, cap)
    got = ex.game.best_response(i, z, proximal=mu)
    np.testing.assert_allclose(got.v, [expected], atol=1e-6)


@pytest.mark.parametrize("mode", ["cvxpy", "scipy"])
@given(x=st.floats(0.0, 10.0), y=st.floats(0.0, 10.0), i=st.integers(0, 1))
def test_generic_best_responses_on_parametric_polyhedron_equal_closed_form(mode, x, y, i):
    closed = examples.harker().game
    generic_players = [
        Player(p.name, p.size, p.cost, p.feasible_set, p.grad,
               cvxpy_cost=p.cvxpy_cost if mode == "cvxpy" else None)
        for p in closed.players
    ]
    generic = Game(generic_players, shared_constraint=closed.shared_constraint)
    z = np.array([x, y])
    ref = closed.best_response(i, z)
    got = generic.best_response(i, z)
    np.testing.assert_allclose(got.v, ref.v, atol=1e-6)
    assert generic.players[i].feasible_set.violation(got.v, z) <= 1e-7


def test_river_basin_generic_equals_closed_form_with_two_constraints():
    closed = examples.river_basin().game
    generic = examples.river_basin(closed_form=False).game
    rng = np.random.default_rng(0)
    for _ in range(10):
        z = rng.uniform(0.0, 8.0, 3)
        for i in range(3):
            ref, got = closed.best_response(i, z), generic.best_response(i, z)
            assert got.method == "cvxpy-clarabel"
            np.testing.assert_allclose(got.v, ref.v, atol=1e-6)


def test_scipy_path_without_gradient_uses_finite_differences():
    base = examples.cournot(n_firms=2, best_response="scipy").game
    nograd = Game([Player(p.name, p.size, p.cost, p.feasible_set) for p in base.players])
    z = np.array([5.0, 40.0])
    np.testing.assert_allclose(
        nograd.best_response(0, z).v, examples.cournot(n_firms=2).game.best_response(0, z).v,
        atol=1e-5,
    )


def test_cvxpy_set_best_response_via_cvxpy_cost():
    # min ||v - (2, 2)||^2 over the unit disk -> (1, 1)/sqrt(2).
    disk = CvxpySet(lambda v, z: [cp.norm(v, 2) <= 1.0], 2, bounded=True)
    p = Player("p", 2, lambda z: float(np.sum((z - 2.0) ** 2)), disk,
               cvxpy_cost=lambda v, z: cp.sum_squares(v - 2.0))
    br = Game([p]).best_response(0, np.zeros(2))
    np.testing.assert_allclose(br.v, np.full(2, 1 / np.sqrt(2)), atol=1e-6)
    assert br.status in ("optimal", "optimal_inaccurate")


def test_cvxpy_set_without_cvxpy_cost_is_a_clear_error():
    disk = CvxpySet(lambda v, z: [cp.norm(v, 2) <= 1.0], 2)
    g = Game([Player("p", 2, lambda z: float(np.sum(z**2)), disk)])
    with pytest.raises(InvalidInputError, match="cvxpy_cost"):
        g.best_response(0, np.zeros(2))


def test_non_dcp_cvxpy_cost_is_rejected():
    p = Player("p", 1, lambda z: float(-z[0] ** 2), Box(0, 1),
               cvxpy_cost=lambda v, z: -cp.sum_squares(v))
    with pytest.raises(InvalidInputError, match="not DCP"):
        Game([p]).best_response(0, np.zeros(1))


def test_status_is_not_trusted_wrong_cvxpy_cost_detected():
    # The cvxpy cost minimizes (v - 1)^2 but the real cost is (v + 1)^2: the "optimal" answer
    # v = 1 is worse than the current block v = 0, and cannot be accepted.
    p = Player("liar", 1, lambda z: float((z[0] + 1.0) ** 2), Box(-2.0, 2.0),
               cvxpy_cost=lambda v, z: cp.sum_squares(v - 1.0))
    with pytest.raises(SolverError, match="worse than the current block"):
        Game([p]).best_response(0, np.zeros(1))


def test_infeasible_player_set_raises_infeasible_error():
    empty = Polyhedron([[1.0], [-1.0]], lambda z: [z[1] - 1.0, -z[1]], dim=1)  # z1 <= v <= z1 - 1
    p = Player("p", 1, lambda z: float(z[0] ** 2), empty,
               cvxpy_cost=lambda v, z: cp.sum_squares(v))
    q = Player("q", 1, lambda z: float(z[1] ** 2), Box(0, 1))
    with pytest.raises(InfeasibleError):
        Game([p, q]).best_response(0, np.array([0.0, 0.5]))


@pytest.mark.parametrize(
    ("closed_form", "exc", "match"),
    [
        (lambda z: np.array([np.nan]), InvalidInputError, "best_response returned NaN"),
        (lambda z: np.array([0.1, 0.2]), InvalidInputError, r"shape \(2,\)"),
        (lambda z: np.array([5.0]), SolverError, "outside S_i"),
    ],
)
def test_bad_closed_forms_are_rejected(closed_form, exc, match):
    p = Player("p", 1, lambda z: float(z[0] ** 2), Box(0, 1), best_response=closed_form)
    with pytest.raises(exc, match=match):
        Game([p]).best_response(0, np.zeros(1))


def test_negative_proximal_rejected_and_result_frozen():
    g = examples.cournot().game
    with pytest.raises(InvalidInputError, match="proximal"):
        g.best_response(0, np.zeros(2), proximal=-1.0)
    br = g.best_response(0, np.zeros(2))
    assert isinstance(br, BestResponse)
    with pytest.raises(AttributeError):
        br.cost = 0.0  # type: ignore[misc]
    with pytest.raises(ValueError, match="read-only"):
        br.v[0] = 1.0


def _quadratic_player(name: str, size: int, sl: slice, n: int, seed: int) -> Player:
    """cost 1/2 |v|^2 + (B z + c)^T v, coupling through the full z (B zero on the own block)."""
    rng = np.random.default_rng(seed)
    B = rng.standard_normal((size, n))
    B[:, sl] = 0.0
    c = rng.standard_normal(size)

    def cost(z):
        v = z[sl]
        return float(0.5 * v @ v + (B @ z + c) @ v)

    return Player(
        name, size, cost, Box(-np.ones(size), np.ones(size)),
        grad=lambda z: z[sl] + B @ z + c,
        cvxpy_cost=lambda var, z: 0.5 * cp.sum_squares(var) + (B @ z + c) @ var,
    )


def test_dpp_cvxpy_cost_is_cached_per_player_and_proximal():
    a = _quadratic_player("a", 3, slice(0, 3), 6, 1)
    b = _quadratic_player("b", 3, slice(3, 6), 6, 2)
    g = Game([a, b])
    rng = np.random.default_rng(0)
    z1, z2 = rng.uniform(-1, 1, 6), rng.uniform(-1, 1, 6)
    first = g.best_response(0, z1)  # first use: a numeric problem
    assert not hasattr(g._br_cache[(0, 0.0)], "problem")
    second = g.best_response(0, z2)  # second use: the parametrized problem is built
    problem = g._br_cache[(0, 0.0)].problem
    assert g.best_response(0, z1).v.tolist() == pytest.approx(first.v.tolist(), abs=1e-9)
    assert g._br_cache[(0, 0.0)].problem is problem  # updated, not rebuilt
    # Closed form of the box QP: clip(-(B z + c)) since the own Hessian is I.
    for z, br in ((z1, first), (z2, second)):
        np.testing.assert_allclose(
            br.v, np.clip(z[:3] - g.gradient(0, z), -1.0, 1.0), atol=1e-8
        )
    g.best_response(0, z1, proximal=2.0)
    prox = g.best_response(0, z2, proximal=2.0)
    assert hasattr(g._br_cache[(0, 2.0)], "problem")
    # argmin 1/2|v|^2 + r^T v + |v - z_0|^2 = clip((2 z_0 - r) / 3).
    r = g.gradient(0, z2) - z2[:3]
    np.testing.assert_allclose(prox.v, np.clip((2 * z2[:3] - r) / 3, -1, 1), atol=1e-8)


def test_parametric_set_best_response_is_cached_and_follows_z():
    # v <= 1 - z_1 (a Polyhedron with a callable b): the set's Parameter is updated too.
    p = Player("p", 1, lambda z: float((z[0] - 2.0) ** 2),
               Polyhedron([[1.0]], lambda z: [1.0 - z[1]], dim=1),
               cvxpy_cost=lambda v, z: cp.sum_squares(v - 2.0))
    q = Player("q", 1, lambda z: float(z[1] ** 2), Box(0, 1))
    g = Game([p, q])
    for other in (0.0, 0.25, 0.75):
        np.testing.assert_allclose(g.best_response(0, np.array([0.0, other])).v, [1.0 - other],
                                   atol=1e-8)
    assert hasattr(g._br_cache[(0, 0.0)], "problem")


def test_non_dpp_cvxpy_cost_falls_back_to_rebuilding():
    # float(z[1]) needs numeric z: no cached problem, the answers stay right.
    p = Player("p", 1, lambda z: float((z[0] - z[1]) ** 2), Box(-5, 5),
               cvxpy_cost=lambda v, z: cp.sum_squares(v - float(z[1])))
    q = Player("q", 1, lambda z: float(z[1] ** 2), Box(-5, 5))
    g = Game([p, q])
    for other in (1.0, -2.0):
        np.testing.assert_allclose(g.best_response(0, np.array([0.0, other])).v, [other],
                                   atol=1e-8)
    assert g._br_cache[(0, 0.0)] is None


def test_builder_that_reads_a_parameter_differently_is_not_cached():
    # Treats a non-numpy z as "no coupling": parametrizing would silently change the cost.
    def builder(v, z):
        shift = z[1] if isinstance(z, np.ndarray) else 0.0
        return cp.sum_squares(v - shift)

    p = Player("p", 1, lambda z: float((z[0] - z[1]) ** 2), Box(-5, 5), cvxpy_cost=builder)
    q = Player("q", 1, lambda z: float(z[1] ** 2), Box(-5, 5))
    g = Game([p, q])
    for other in (3.0, -1.0):
        np.testing.assert_allclose(g.best_response(0, np.array([0.0, other])).v, [other],
                                   atol=1e-8)
    assert g._br_cache[(0, 0.0)] is None


def test_degenerate_qp_best_response_is_polished_to_the_exact_minimizer():
    """min 0.5 x^2 - 4x on 0 <= x <= 4 + 2e-10: the bound is (almost) active with a zero
    multiplier, where an interior-point answer is off by ~sqrt(tol). By hand: x = 4."""
    import cvxpy as cp

    from gnep.game import Game, Player
    from gnep.sets import Polyhedron

    p1 = Player("firm1", 1, lambda z: 0.5 * z[0] ** 2 - 4.0 * z[0],
                Polyhedron([[1.0]], lambda z: [9.0 - z[1]], lower=0.0),
                cvxpy_cost=lambda v, z: 0.5 * cp.sum_squares(v) - 4.0 * v[0])
    p2 = Player("other", 1, lambda z: (z[1] - 5.0) ** 2, Box(0.0, 10.0))
    game = Game([p1, p2])
    br = game.best_response(0, np.array([0.0, 5.0 - 2e-10]))
    assert br.method == "cvxpy-clarabel"
    assert br.v[0] == pytest.approx(4.0, abs=1e-12)
    # an active bound with a positive multiplier lands exactly on the bound
    at_bound = game.best_response(0, np.array([0.0, 6.0]))
    assert at_bound.v[0] == pytest.approx(3.0, abs=1e-12)


def test_empty_parametric_set_names_the_player_scipy_and_cvxpy():
    import cvxpy as cp

    from gnep.exceptions import InfeasibleError
    from gnep.game import Game, Player
    from gnep.sets import Polyhedron

    for extra in ({}, {"cvxpy_cost": lambda v, z: cp.sum_squares(v)}):
        p1 = Player("budget", 1, lambda z: z[0] ** 2,
                    Polyhedron([[1.0]], lambda z: [1.0 - z[1]], lower=0.0),
                    grad=lambda z: np.array([2.0 * z[0]]), **extra)
        p2 = Player("other", 1, lambda z: (z[1] - 5.0) ** 2, Box(0.0, 10.0))
        with pytest.raises(InfeasibleError, match=r"player 'budget'.*empty at the current point"):
            Game([p1, p2]).best_response(0, np.array([0.0, 5.0]))  # 0 <= x <= -4


@pytest.mark.parametrize("offset", [2e-7, -3e-8])
def test_scipy_best_response_is_not_stuck_at_a_nearby_start(offset):
    """SLSQP stops on objective changes and returns a start within ~sqrt(eps) of the
    minimizer unchanged; the Newton polish on the gradient must still find it."""
    closed = examples.cournot(n_firms=2).game
    generic = examples.cournot(n_firms=2, best_response="scipy").game
    z = np.array([10.0, 20.0])
    exact = closed.best_response(0, z).v[0]  # the closed form, an independent answer
    start = z.copy()
    start[0] = exact + offset
    br = generic.best_response(0, start)
    assert br.method == "scipy-slsqp"
    assert br.v[0] == pytest.approx(exact, rel=1e-13)


def test_best_response_module_does_not_import_game():
    """gnep.game imports gnep.best_response; the reverse import would close a circle."""
    import ast
    from pathlib import Path

    import gnep.best_response as module

    tree = ast.parse(Path(module.__file__).read_text())
    imported = {
        node.module for node in ast.walk(tree) if isinstance(node, ast.ImportFrom) and node.module
    }
    assert not any(name.endswith("game") for name in imported)


def test_scaled_cvxpy_best_response_of_a_tiny_disc():
    import cvxpy as cp

    from gnep.best_response import scaled_cvxpy_best_response
    from gnep.sets import CvxpySet

    r0 = 1e-6
    t = np.array([2 * r0, 0.0])
    S = CvxpySet(lambda v, z: [cp.norm(v, 2) <= r0], 2, bounded=True)
    p = Player("a", 2, lambda z: float((z[0] - t[0]) ** 2 + z[1] ** 2), S,
               cvxpy_cost=lambda v, z: cp.sum_squares(v - t), convex=True)
    g = Game([p])
    # By hand: the point of the disc nearest to (2 r0, 0) is (r0, 0).
    br = scaled_cvxpy_best_response(g, 0, np.array([0.0, r0]), np.full(2, 2 * r0), 4 * r0 ** 2)
    assert br is not None and br.method == "cvxpy-clarabel-scaled"
    np.testing.assert_allclose(br.v, [r0, 0.0], atol=1e-6 * r0)
    bare = Player("b", 2, p.cost, S)
    assert scaled_cvxpy_best_response(Game([bare]), 0, np.zeros(2), np.ones(2), 1.0) is None
