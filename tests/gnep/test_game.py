"""Tests of gnep.game: validation, stacking, pseudo-gradient, feasibility, projection."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from gnep import examples
from gnep.exceptions import InvalidInputError
from gnep.game import FD_STEP, Game, Player
from gnep.sets import Box, Polyhedron

coords = st.floats(min_value=-5.0, max_value=15.0, allow_nan=False, allow_infinity=False)


def _quad_player(name: str, i: int, **kw) -> Player:
    def cost(z, i=i):
        return float((z[i] - 1.0) ** 2 + z[i] * z[1 - i])

    return Player(name, 1, cost, Box(-2.0, 2.0), **kw)


def _fd_pseudo_gradient(game: Game, z: np.ndarray, h: float = 1e-6) -> np.ndarray:
    out = np.empty(game.n)
    for k, sl in enumerate(game.slices):
        for idx in range(sl.start, sl.stop):
            zp, zm = z.copy(), z.copy()
            zp[idx] += h
            zm[idx] -= h
            out[idx] = (game.cost(k, zp) - game.cost(k, zm)) / (2 * h)
    return out


@pytest.mark.parametrize("example", ["harker", "river_basin", "cournot"])
@given(data=st.data())
def test_pseudo_gradient_matches_finite_differences(example, data):
    ex = getattr(examples, example)()
    z = data.draw(arrays(np.float64, ex.game.n, elements=coords))
    F = ex.game.pseudo_gradient(z)
    np.testing.assert_allclose(F, _fd_pseudo_gradient(ex.game, z), rtol=1e-6, atol=1e-5)


@given(z=arrays(np.float64, 2, elements=coords))
def test_finite_difference_gradient_when_grad_is_missing(z):
    with_grad = examples.harker().game
    without = Game([Player(p.name, p.size, p.cost, p.feasible_set) for p in with_grad.players])
    np.testing.assert_allclose(
        without.pseudo_gradient(z), with_grad.pseudo_gradient(z), rtol=1e-7, atol=1e-6
    )


def test_fd_step_documented_value():
    assert FD_STEP == pytest.approx(np.finfo(float).eps ** (1 / 3))


def test_stacking_split_join_with_block():
    game = examples.river_basin().game
    z = np.array([1.0, 2.0, 3.0])
    assert game.n == 3 and game.n_players == 3
    assert [b.tolist() for b in game.split(z)] == [[1.0], [2.0], [3.0]]
    np.testing.assert_array_equal(game.join([[1.0], [2.0], [3.0]]), z)
    np.testing.assert_array_equal(game.with_block(z, 1, [9.0]), [1.0, 9.0, 3.0])
    np.testing.assert_array_equal(game.with_block(z, "plant3", [7.0]), [1.0, 2.0, 7.0])
    np.testing.assert_array_equal(z, [1.0, 2.0, 3.0])  # inputs are not mutated
    assert game.index("plant2") == 1
    assert game.is_generalized
    assert not examples.cournot().game.is_generalized


def test_multi_dimensional_blocks():
    p1 = Player("a", 2, lambda z: float(z[0] ** 2 + z[1] ** 2 + z[2]), Box([0, 0], [1, 1]))
    p2 = Player("b", 1, lambda z: float((z[2] - z[0]) ** 2), Box(-1, 1))
    g = Game([p1, p2])
    assert g.slices == (slice(0, 2), slice(2, 3))
    np.testing.assert_allclose(g.pseudo_gradient([0.5, 0.25, 0.0]), [1.0, 0.5, -1.0], atol=1e-8)
    np.testing.assert_allclose(g.costs([0.5, 0.25, 0.0]), [0.3125, 0.25])


def test_feasible_violation_and_product_projection():
    ex = examples.harker()
    g = ex.game
    z = np.array([12.0, 6.0])
    viol = g.feasible_violation(z)
    # player 1: x1 <= 10 violated by 2 and x1 <= 15 - 6 = 9 by 3; player 2: 6 <= 15 - 12 by 3.
    np.testing.assert_allclose(viol, [3.0, 3.0])
    assert not g.is_feasible(z)
    assert g.is_feasible(ex.start)
    p = g.project(np.array([12.0, 12.0]), at=np.array([4.0, 2.0]))
    np.testing.assert_allclose(p, [10.0, 10.0], atol=1e-9)  # S1 = [0, 10] ∩ (-inf, 13]
    p = g.project(np.array([12.0, 12.0]), at=np.array([8.0, 9.0]))
    np.testing.assert_allclose(p, [6.0, 7.0], atol=1e-9)


def test_product_projection_with_coupled_metric_is_optimal():
    g = examples.harker().game
    H = np.array([[2.0, 1.0], [1.0, 2.0]])
    at = np.array([8.0, 9.0])
    v = np.array([12.0, 1.0])
    p = g.project(v, at=at, H=H)
    for k, s in enumerate(g.slices):
        assert g.players[k].feasible_set.violation(p[s], at) <= 1e-8
    # Optimality over the box S1(at) x S2(at) = [0, 6] x [0, 7]: check on a grid.
    grid = np.array([[a, b] for a in np.linspace(0, 6, 13) for b in np.linspace(0, 7, 15)])
    obj = lambda x: (x - v) @ H @ (x - v)  # noqa: E731
    assert obj(p) <= min(obj(x) for x in grid) + 1e-8


def test_player_validation_names_the_field():
    box = Box(0.0, 1.0)
    with pytest.raises(InvalidInputError, match="name"):
        Player("", 1, lambda z: 0.0, box)
    with pytest.raises(InvalidInputError, match="size=0"):
        Player("p", 0, lambda z: 0.0, box)
    with pytest.raises(InvalidInputError, match=r"feasible_set.dim=1 differs from size=2"):
        Player("p", 2, lambda z: 0.0, box)
    with pytest.raises(InvalidInputError, match="cost"):
        Player("p", 1, 3.0, box)
    with pytest.raises(InvalidInputError, match="grad"):
        Player("p", 1, lambda z: 0.0, box, grad=1.0)
    with pytest.raises(InvalidInputError, match="feasible_set must be"):
        Player("p", 1, lambda z: 0.0, [0.0, 1.0])


def test_game_validation():
    a, b = _quad_player("a", 0), _quad_player("b", 1)
    with pytest.raises(InvalidInputError, match="duplicate"):
        Game([a, _quad_player("a", 1)])
    with pytest.raises(InvalidInputError, match="empty"):
        Game([])
    with pytest.raises(InvalidInputError, match=r"shared_constraint.dim=3 differs"):
        Game([a, b], shared_constraint=Box([0, 0, 0], [1, 1, 1]))
    with pytest.raises(InvalidInputError, match="must not depend on z"):
        Game([a, b], shared_constraint=Polyhedron([[1.0, 1.0]], lambda z: [1.0], dim=2))
    with pytest.raises(InvalidInputError, match=r"players\[1\]"):
        Game([a, "b"])


def test_bad_z_names_the_argument_and_the_players():
    g = examples.harker().game
    with pytest.raises(InvalidInputError, match=r"z has shape \(3,\); expected \(2,\)"):
        g.pseudo_gradient(np.zeros(3))
    with pytest.raises(InvalidInputError, match=r"NaN or inf in the block\(s\) of player\(s\) \['player2'\]"):
        g.costs([1.0, np.nan])
    with pytest.raises(InvalidInputError, match="not a player"):
        g.cost("nobody", [0.0, 0.0])
    with pytest.raises(InvalidInputError, match="out of range"):
        g.cost(5, [0.0, 0.0])


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_cost_or_gradient_names_player_and_argument(bad):
    p_cost = Player("broken", 1, lambda z: bad, Box(0, 1))
    p_grad = Player("gradless", 1, lambda z: 0.0, Box(0, 1), grad=lambda z: np.array([bad]))
    g = Game([p_cost, p_grad])
    with pytest.raises(InvalidInputError, match=r"player 'broken': cost returned"):
        g.cost(0, [0.5, 0.5])
    with pytest.raises(InvalidInputError, match=r"player 'gradless': grad returned NaN or inf"):
        g.gradient(1, [0.5, 0.5])
    with pytest.raises(InvalidInputError, match="player 'broken'"):
        g.pseudo_gradient([0.5, 0.5])  # finite differences of a non-finite cost


def test_wrong_shaped_outputs_are_rejected():
    p = Player("p", 1, lambda z: np.array([1.0, 2.0]), Box(0, 1), grad=lambda z: np.zeros(2))
    g = Game([p])
    with pytest.raises(InvalidInputError, match="must return a scalar"):
        g.cost(0, [0.0])
    with pytest.raises(InvalidInputError, match=r"grad returned shape \(2,\)"):
        g.gradient(0, [0.0])


def test_callables_cannot_mutate_z():
    def sneaky(z):
        z[0] = 100.0
        return 0.0

    g = Game([Player("p", 1, sneaky, Box(0, 1))])
    with pytest.raises(ValueError, match="read-only"):
        g.cost(0, [0.5])


def test_player_convex_field_is_validated() -> None:
    from gnep.exceptions import InvalidInputError

    box = Box(0.0, 1.0)
    assert Player("p", 1, lambda z: 0.0, box).convex is None
    assert Player("p", 1, lambda z: 0.0, box, convex=np.bool_(True)).convex is True
    with pytest.raises(InvalidInputError, match="convex"):
        Player("p", 1, lambda z: 0.0, box, convex="yes")  # type: ignore[arg-type]
    with pytest.raises(InvalidInputError, match="convex"):
        Player("p", 1, lambda z: 0.0, box, convex=1)  # type: ignore[arg-type]


def _guarded(f, lo, hi):
    """A cost that refuses points outside [lo, hi] (as sqrt or log would)."""

    def cost(z):
        assert lo <= z[0] <= hi, f"cost evaluated at {z[0]!r}, outside [{lo}, {hi}]"
        return f(z[0])

    return cost


@pytest.mark.parametrize(("x", "expect"), [(0.0, -0.6), (1.0, 1.4), (0.5, 0.4)])
def test_fd_gradient_stays_inside_the_bounds_and_is_exact_for_quadratics(x, expect):
    # d/dx (x - 0.3)^2 = 2 (x - 0.3); the one-sided second-order stencil is exact for it.
    p = Player("a", 1, _guarded(lambda v: (v - 0.3) ** 2, 0.0, 1.0), Box(0.0, 1.0))
    g = Game([p]).gradient(0, [x])
    assert g[0] == pytest.approx(expect, rel=1e-8)


def test_fd_gradient_at_a_bound_where_the_cost_is_undefined_beyond():
    # x^1.5 + x on [0, 1]: derivative 1.5 sqrt(x) + 1, i.e. 1 at 0 and 2.5 at 1.
    p = Player("a", 1, _guarded(lambda v: v ** 1.5 + v, 0.0, 1.0), Box(0.0, 1.0))
    game = Game([p])
    assert game.gradient(0, [0.0])[0] == pytest.approx(1.0, abs=1e-2)
    assert game.gradient(0, [1.0])[0] == pytest.approx(2.5, rel=1e-6)


def test_fd_gradient_longer_step_cannot_exceed_what_the_short_step_showed():
    # f = -log(x) + x at its minimizer x = 1 (f' = 0): the short step's difference is below
    # round-off; the longer one's truncation error (about h^2 / 3) must not pass for a slope.
    p = Player("a", 1, lambda z: -np.log(z[0]) + z[0], Box(0.5, 2.0))
    g = Game([p]).gradient(0, [1.0])[0]
    assert abs(g) <= 1e-8
