"""Tests of gnep.search: the seeded search for better responses over bounded polyhedra.

Ground truth by hand (stated next to each test): minima of linear and concave costs over
small polytopes are at their vertices; the finite-difference traps are F4's costs, whose
minimizer is placed at the difference step.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from gnep import Box, Game, Player, Polyhedron, verify
from gnep.certify import global_search
from gnep.game import FD_STEP
from gnep.search import inside, polyhedron_search


def _verify(game, z, **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return verify(game, z, **kw)


def _stay(z):
    """A 'closed form' that returns the current block (right only at a true minimizer)."""
    return np.array(z[:2], float)


def test_search_witness_lies_inside_the_rows():
    # f = -(x1 + 2 x2) on the triangle x1 + x2 <= 1, x >= 0: by hand the vertices give 0, -1
    # and -2, so (0, 1) is the minimum; the box corner (1, 1) (f = -3) is outside the row.
    # A closed form of a cost declared nonconvex is searched: nothing better inside.
    S = Polyhedron(A=[[1.0, 1.0]], b=[1.0], lower=[0.0, 0.0], upper=[1.0, 1.0])
    p = Player("a", 2, lambda z: -(z[0] + 2.0 * z[1]), S, best_response=_stay, convex=False)
    r = _verify(Game([p]), [0.0, 1.0])
    assert r.verdict == "equilibrium"
    # and from (0, 0) the search finds the vertex (0, 1): a gain of 2, a feasible witness
    r = _verify(Game([p]), [0.0, 0.0])
    assert r.verdict == "not an equilibrium"
    assert r.players[0].deviation_gain == pytest.approx(2.0, abs=1e-6)
    assert S.violation(r.players[0].witness) == 0.0


def test_search_on_an_equality_row():
    # f = -(x1 - 1/2)^2 on the segment x1 + x2 = 1, [0, 1]^2 (concave): by hand the minimum
    # -1/4 is at both ends; the closed form returns the maximum (1/2, 1/2): a gain of 1/4.
    S = Polyhedron(A_eq=[[1.0, 1.0]], b_eq=[1.0], lower=[0.0, 0.0], upper=[1.0, 1.0])
    p = Player("a", 2, lambda z: -(z[0] - 0.5) ** 2, S, best_response=_stay, convex=False)
    r = _verify(Game([p]), [0.5, 0.5])
    assert r.verdict == "not an equilibrium"
    assert r.players[0].deviation_gain == pytest.approx(0.25, abs=1e-6)
    w = r.players[0].witness
    assert abs(w[0] + w[1] - 1.0) <= 1e-15 and np.all((w >= 0.0) & (w <= 1.0))


def test_polyhedron_search_points_are_inside_a_thin_strip():
    # The strip |x1 - x2| <= 1e-6 of [0, 1]^2 and f = -(x1 + x2): by hand the minimum is -2 at
    # (1, 1). The search reaches it (or nearly) and every point it returns is in the strip.
    d = 1e-6
    S = Polyhedron(A=[[1.0, -1.0], [-1.0, 1.0]], b=[d, d], lower=[0, 0], upper=[1, 1])
    p = Player("a", 2, lambda z: -(z[0] + z[1]), S, convex=False)
    g = Game([p])
    v, f = polyhedron_search(g, 0, np.zeros(2), np.random.default_rng(0), 4,
                             np.zeros(2), np.ones(2))
    assert f == pytest.approx(-2.0, abs=1e-6)
    assert inside(v, S.data()["A"], S.data()["b"], np.zeros((0, 2)), np.zeros(0),
                  S.lower, S.upper)[0]


@pytest.mark.parametrize("tol", [1e-6, 1e-8])
def test_fd_trap_on_a_polyhedron_of_rows_only(tol):
    # R9's second form: [-1, 1] written as two rows, no declared bounds, so the difference
    # step is FD_STEP * 1; F4's smooth cost tuned to it. By hand the minimizer is a: the gain
    # at 0 is f(0) - f(a) > eps. No false "equilibrium".
    h, c, dd = FD_STEP, 0.5, 1e-9
    a = h * c

    def f(z):
        return float(np.sqrt((z[0] - a) ** 2 + dd * dd) + c * (z[0] - a))

    S = Polyhedron(A=[[1.0], [-1.0]], b=[1.0, 1.0])
    r = _verify(Game([Player("a", 1, f, S, convex=True)]), [0.0], tol=tol)
    assert f([0.0]) - f([a]) > r.players[0].tolerance or r.verdict != "equilibrium"
    assert r.verdict != "equilibrium"


def test_fd_trap_in_two_dimensions():
    # R9's third form: f(x1) + (x2 - 1/2)^2 on the square as a Polyhedron, at (0, 1/2).
    h, c, dd = 2.0 * FD_STEP, 0.5, 1e-9
    a = h * c

    def f(z):
        return float(np.sqrt((z[0] - a) ** 2 + dd * dd) + c * (z[0] - a) + (z[1] - 0.5) ** 2)

    S = Polyhedron(lower=[-1.0, -1.0], upper=[1.0, 1.0])
    r = _verify(Game([Player("a", 2, f, S, convex=True)]), [0.0, 0.5], tol=1e-8)
    assert f([0.0, 0.5]) - f([a, 0.5]) > r.players[0].tolerance
    assert r.verdict != "equilibrium"


def test_fd_convex_player_too_large_to_search_is_inconclusive():
    # Five coordinates (beyond SEARCH_MAX_SIZE): a convexity bound from finite differences
    # that nothing can challenge proves nothing. The same player with its exact gradient is
    # certified (by hand the minimizer of sum (x_k - 1/2)^2 on [0, 1]^5 is 1/2).
    cost = lambda z: float(np.sum((z - 0.5) ** 2))  # noqa: E731
    fd = Player("a", 5, cost, Box(np.zeros(5), np.ones(5)), convex=True)
    exact = Player("a", 5, cost, Box(np.zeros(5), np.ones(5)), grad=lambda z: 2 * (z - 0.5),
                   convex=True)
    r = _verify(Game([fd]), np.full(5, 0.5))
    assert r.verdict == "inconclusive" and "no seeded global search" in r.reason
    assert not r.players[0].certified
    assert _verify(Game([exact]), np.full(5, 0.5)).verdict == "equilibrium"


def test_unbounded_polyhedron_is_searched_near_z_with_widths():
    # x >= 0 only (unbounded above), f = (x - 3)^2: without widths no search runs; with them
    # the search looks within the width of z and finds a better point (by hand any x in
    # (0, 6) beats x = 0 with f = 9).
    S = Polyhedron(A=[[-1.0]], b=[0.0], dim=1)
    g = Game([Player("a", 1, lambda z: (z[0] - 3.0) ** 2, S, convex=False)])
    rng = np.random.default_rng(0)
    assert global_search(g, 0, np.zeros(1), rng) is None
    v, f = global_search(g, 0, np.zeros(1), rng, width=np.array([3.0]))
    assert f == pytest.approx(0.0, abs=1e-6) and v[0] >= 0.0

