"""Adversarial reproducers for gnep.verify (issue 10): each test asserts the correct behaviour.

They come from an adversarial review of the verifier (findings F1-F15: false certificates,
invariance breaks, false negatives, crashes). Ground truths are hand calculations written
next to each test, not computed by gnep. The findings not fixed yet are strict ``xfail``
with the reason, so that a fix shows up as an unexpected pass: they are the verifier's
known limitations (docs/theory.md, "What a verdict means").
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from gnep import Box, Game, Player, Polyhedron, verify
from gnep.game import FD_STEP

pytestmark = pytest.mark.filterwarnings("ignore")


def _quiet_verify(game, z, **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return verify(game, z, **kw)


# F1 -------------------------------------------------------------------------------------
def test_f1_nan_finite_difference_gradient_is_not_certified():
    c, w = 1e9, 1e-3
    p = Player("a", 1, lambda z: (z[0] - c - w / 2) ** 2, Box(c, c + w), convex=True)
    g = Game([p])
    # By hand: minimizer c + w/2, gain at z = c is (w/2)^2 = 2.5e-7 = the whole cost range.
    true_gain = (w / 2) ** 2
    r = _quiet_verify(g, [c])
    assert true_gain > 1e3 * r.players[0].tolerance
    assert r.verdict != "equilibrium"


# F2 -------------------------------------------------------------------------------------
def test_f2_redundant_loose_bound_does_not_inflate_eps():
    P = Polyhedron(A=[[1.0]], b=[1.0], lower=[0.0], upper=[1e8])  # the set is [0, 1]
    p = Player("a", 1, lambda z: (z[0] - 0.5) ** 2, P,
               grad=lambda z: np.array([2 * (z[0] - 0.5)]), convex=True)
    # By hand: on [0, 1] the minimizer is 0.5; at 0 the gain is 0.25 (the full range).
    r = _quiet_verify(Game([p]), [0.0])
    assert r.verdict == "not an equilibrium"


def test_f2_same_player_on_the_equivalent_box_is_rejected():
    # Control: the same game with the set written as a box (passes today).
    p = Player("a", 1, lambda z: (z[0] - 0.5) ** 2, Box(0.0, 1.0),
               grad=lambda z: np.array([2 * (z[0] - 0.5)]), convex=True)
    assert _quiet_verify(Game([p]), [0.0]).verdict == "not an equilibrium"


# F3 -------------------------------------------------------------------------------------
@pytest.mark.parametrize("form", ["rows", "lower+row"])
def test_f3_point_outside_a_row_defined_set_is_infeasible(form):
    c = 1e6
    if form == "rows":
        P = Polyhedron(A=[[1.0], [-1.0]], b=[c + 1, -c])  # c <= x <= c + 1
    else:
        P = Polyhedron(A=[[1.0]], b=[c + 1], lower=[c])
    p = Player("a", 1, lambda z: (z[0] - (c - 0.9)) ** 2, P,
               grad=lambda z: np.array([2 * (z[0] - (c - 0.9))]), convex=True)
    # By hand: z = c - 0.9 violates x >= c by 0.9, i.e. 90 % of the set's width 1.
    r = _quiet_verify(Game([p]), [c - 0.9])
    assert r.verdict == "not an equilibrium"
    assert r.players[0].feasibility_violation > 0.1


# F4 -------------------------------------------------------------------------------------
@pytest.mark.parametrize("tol", [1e-6, 1e-8])
def test_f4_smooth_convex_fd_gradient_no_false_certificate(tol):
    h = FD_STEP * 2.0
    c = 0.5
    a = h * c
    d = 1e-9

    def f(z):
        return float(np.sqrt((z[0] - a) ** 2 + d * d) + c * (z[0] - a))

    p = Player("a", 1, f, Box(-1, 1), convex=True)
    r = _quiet_verify(Game([p]), [0.0], tol=tol)
    # By hand: f(a) = d, f(0) = sqrt(a^2 + d^2) - c a ~ a (1 - c); gain >= f(0) - f(a).
    true_gain = f([0.0]) - f([a])
    assert true_gain > r.players[0].tolerance
    assert r.verdict != "equilibrium"


@pytest.mark.parametrize("tol", [1e-6, 1e-10])
def test_f4_nonsmooth_convex_fd_gradient_no_false_certificate(tol):
    h = FD_STEP * 2.0
    K, Kp = 1.0, np.sqrt(2) - 1
    a = h * (K - Kp) / (K + Kp)  # makes f(h) == f(-h): the central difference at 0 is 0

    def f(z):
        return float(max(K * (z[0] - a), -Kp * (z[0] - a)))

    p = Player("a", 1, f, Box(-1, 1), convex=True)
    r = _quiet_verify(Game([p]), [0.0], tol=tol)
    true_gain = f([0.0]) - f([a])  # = Kp * a (the minimizer is the kink a)
    assert true_gain > r.players[0].tolerance
    assert r.verdict != "equilibrium"


# F5 -------------------------------------------------------------------------------------
def test_f5_unbounded_coordinate_verdict_invariant_under_rescaling():
    # An unbounded coordinate at z = 0 that the best response does not move used to keep
    # the absolute width 1; the Newton step |g| / c (here the distance a s to the
    # minimizer) is its scale now, whatever the units: "not an equilibrium" in all three.
    a = 1e-9
    verdicts = []
    for s in (1e-6, 1.0, 1e6):  # y = s * x: the same game in other units
        p = Player("a", 1, lambda z, s=s: (z[0] / s - a) ** 2, Box(-np.inf, np.inf),
                   grad=lambda z, s=s: np.array([2 * (z[0] / s - a) / s]), convex=True)
        verdicts.append(_quiet_verify(Game([p]), [0.0]).verdict)
    assert verdicts == ["not an equilibrium"] * 3, verdicts


@pytest.mark.parametrize("s", [1e-6, 1.0, 1e6])
def test_f5_unbounded_minimizer_in_any_units_is_equilibrium(s):
    # The Newton-step width must not turn a gradient of round-off size into a scale: the
    # exact minimizer 0.75 s of (x / s - 0.75)^2 over R stays an equilibrium.
    p = Player("a", 1, lambda z: (z[0] / s - 0.75) ** 2, Box(-np.inf, np.inf),
               grad=lambda z: np.array([2 * (z[0] / s - 0.75) / s]), convex=True)
    assert _quiet_verify(Game([p]), [0.75 * s]).verdict == "equilibrium"


def test_f5_full_gain_on_unbounded_set_not_certified():
    p = Player("a", 1, lambda z: (1e7 * z[0] - 1.0) ** 2, Box(-np.inf, np.inf),
               grad=lambda z: np.array([2e7 * (1e7 * z[0] - 1.0)]), convex=True)
    # By hand: min over R is 0 at 1e-7; at 0 the cost is 1 and the gain 1 (100 %).
    assert _quiet_verify(Game([p]), [0.0]).verdict != "equilibrium"


# F6 -------------------------------------------------------------------------------------
def _harker_scaled(s1):
    a1, c1, a2, c2 = 8 / 3, 34.0, 5 / 4, 24.25
    P1 = Player("p1", 1, lambda z: s1 * (z[0] ** 2 + a1 * z[0] * z[1] - c1 * z[0]),
                Polyhedron([[1.0]], lambda z: [15.0 - z[1]], lower=0.0, upper=10.0, dim=1),
                lambda z: np.array([s1 * (2 * z[0] + a1 * z[1] - c1)]), convex=True)
    P2 = Player("p2", 1, lambda z: z[1] ** 2 + a2 * z[0] * z[1] - c2 * z[1],
                Polyhedron([[1.0]], lambda z: [15.0 - z[0]], lower=0.0, upper=10.0, dim=1),
                lambda z: np.array([2 * z[1] + a2 * z[0] - c2]), convex=True)
    X = Polyhedron([[1.0, 1.0]], [15.0], lower=[0, 0], upper=[10, 10])
    return Game([P1, P2], shared_constraint=X)


# The VI projection loses accuracy at a 1e8 ratio of the players' cost scales; the KKT side
# (gnep.prices: common prices fit in each player's own scales) settles it.
@pytest.mark.parametrize("s1", [1e7, 1e8, 1e10])
def test_f6_harker_player1_scaled_10_5_is_variational(s1):
    # By hand (KKT of VI(F, X) at (10, 5)): F = (-2/3 s1, -1.75); -F = mu (1,1) + lam (1,0)
    # with mu = 1.75 >= 0, lam = 2/3 s1 - 1.75 >= 0 for s1 >= 2.625.
    r = _quiet_verify(_harker_scaled(s1), [10.0, 5.0])
    assert r.verdict == "equilibrium"
    assert r.variational == "yes"


# F7 -------------------------------------------------------------------------------------
def _disc_player(center, radius, target):
    import cvxpy as cp

    from gnep import CvxpySet

    ctr = np.asarray(center, dtype=float)
    S = CvxpySet(lambda v, z: [cp.norm(v - ctr, 2) <= radius], 2, bounded=True)
    t = np.asarray(target, dtype=float)
    return Player("a", 2, lambda z: (z[0] - t[0]) ** 2 + (z[1] - t[1]) ** 2, S,
                  grad=lambda z: 2 * (np.asarray(z[:2]) - t),
                  cvxpy_cost=lambda v, z: cp.sum_squares(v - t), convex=True)


def test_f7_point_outside_a_far_cvxpy_disc_is_infeasible():
    c = 1e8
    p = _disc_player([c, 0.0], 1.0, [c + 1.9, 0.0])
    # By hand: |z - centre| = 1.9 > radius 1: infeasible by 0.9 = 90 % of the radius.
    r = _quiet_verify(Game([p]), [c + 1.9, 0.0])
    assert r.verdict == "not an equilibrium"


def test_f7_tiny_cvxpy_disc_verdict_invariant_under_rescaling():
    verdicts = []
    for r0 in (1.0, 1e-7):  # the same game in units 1e7 apart
        p = _disc_player([0.0, 0.0], r0, [r0 / 2, 0.0])
        verdicts.append(_quiet_verify(Game([p]), [0.0, 0.0]).verdict)
    # By hand: at 0 the gain is r0^2/4, 11 % of the cost variation over the disc.
    assert verdicts == ["not an equilibrium", "not an equilibrium"]


# F8 -------------------------------------------------------------------------------------
@pytest.mark.xfail(strict=True, reason="known limitation: eps includes the cost's floating-point resolution (16 ulps of the largest cost), which grows with an additive constant; with merit=True the residual catches this case")
def test_f8_cost_offset_does_not_change_verdict_without_merit():
    verdicts = []
    for C in (0.0, 1e12):
        p = Player("a", 1, lambda z, C=C: (z[0] - 0.5) ** 2 + C, Box(0, 1),
                   grad=lambda z: np.array([2 * (z[0] - 0.5)]), convex=True)
        verdicts.append(_quiet_verify(Game([p]), [0.51], merit=False).verdict)
    # By hand: gain 1e-4 = 400 * tol * Delta (Delta = 0.25).
    assert verdicts == ["not an equilibrium", "not an equilibrium"]


# F9 -------------------------------------------------------------------------------------
def test_f9_wrong_closed_form_of_declared_nonconvex_player_not_certified():
    def f(z):
        return -(z[0] - 0.2) ** 2 + z[0] * z[1]

    p1 = Player("p1", 1, f, Box(0, 1), best_response=lambda z: np.array([z[0]]), convex=False)
    p2 = Player("p2", 1, lambda z: (z[1] - z[0]) ** 2, Box(0, 1), convex=True)
    # By hand: at x2 = 0.4, p1's cost is 0.12 at x1 = 0.4, 0.0 at x1 = 1 (gain 0.12).
    r = _quiet_verify(Game([p1, p2]), [0.4, 0.4])
    assert r.verdict != "equilibrium"


# F10 ------------------------------------------------------------------------------------
def test_f10_boundary_equilibrium_with_fd_gradient_does_not_crash():
    p = Player("a", 1, lambda z: z[0] ** 1.5 + z[0], Box(0.0, 1.0), convex=True)
    # By hand: derivative 1.5 sqrt(x) + 1 > 0 on [0, 1]: the minimizer is 0. A verifier that
    # cannot take a difference there may say "inconclusive", but must not raise or say "not".
    assert _quiet_verify(Game([p]), [0.0]).verdict in ("equilibrium", "inconclusive")


def test_f10_row_defined_domain_cost_does_not_crash():
    q = Player("a", 1, lambda z: -np.log(z[0]) + z[0], Polyhedron(A=[[-1.0]], b=[-1.0], dim=1),
               grad=lambda z: np.array([-1 / z[0] + 1]), convex=True)
    # By hand: derivative -1/x + 1 = 0 at x = 1, convex: the minimizer over x >= 1 is 1.
    # (The half-line x >= 1 was read as a pinned coordinate: 256 eps * inf >= its width.)
    assert _quiet_verify(Game([q]), [1.0]).verdict == "equilibrium"


def test_f10_cost_undefined_at_sample_corners_outside_a_row():
    # x1 + x2 >= 1 as a row over [0, 2]^2: the box corner (0, 0) is outside, and the cost
    # -log(x1 + x2) is not finite there. By hand, every point with x1 + x2 = 1 minimizes
    # -log(s) + s (convex): (0.5, 0.5) is an equilibrium, finite-difference gradient and all.
    q = Player("a", 2, lambda z: -np.log(z[0] + z[1]) + z[0] + z[1],
               Polyhedron(A=[[-1.0, -1.0]], b=[-1.0], lower=[0, 0], upper=[2, 2]), convex=True)
    assert _quiet_verify(Game([q]), [0.5, 0.5]).verdict == "equilibrium"


# F11 ------------------------------------------------------------------------------------
@pytest.mark.parametrize("s", [1.0, 1e-7])
def test_f11_vertex_of_small_simplex_not_certified(s):
    S = Polyhedron(A_eq=[[1.0, 1.0, 1.0]], b_eq=[s], lower=[0.0, 0.0, 0.0])
    t = s * np.array([0.5, 0.5, 0.0])
    p = Player("a", 3, lambda z: float(np.sum((z[:3] - t) ** 2)), S,
               grad=lambda z: 2 * (z[:3] - t), convex=True)
    # By hand: minimizer t (cost 0); at the vertex s e1 the cost is 0.5 s^2 (gain 100 %).
    r = _quiet_verify(Game([p]), s * np.array([1.0, 0.0, 0.0]))
    assert r.verdict == "not an equilibrium"


# F12 ------------------------------------------------------------------------------------
@pytest.mark.parametrize("c", [0.0731, 0.2808])
def test_f12_verdict_does_not_depend_on_player_order(c):
    wd = 1e-3
    a0 = Player("a", 1, lambda z: -np.exp(-((z[0] - c) / wd) ** 2), Box(0.0, 1.0))
    q1 = Player("q", 1, lambda z: (z[1] - 0.5) ** 2, Box(0.0, 1.0),
                grad=lambda z: np.array([2 * (z[1] - 0.5)]), convex=True)
    q0 = Player("q", 1, lambda z: (z[0] - 0.5) ** 2, Box(0.0, 1.0),
                grad=lambda z: np.array([2 * (z[0] - 0.5)]), convex=True)
    a1 = Player("a", 1, lambda z: -np.exp(-((z[1] - c) / wd) ** 2), Box(0.0, 1.0))
    v1 = _quiet_verify(Game([a0, q1]), [0.0, 0.5]).verdict
    v2 = _quiet_verify(Game([q0, a1]), [0.5, 0.0]).verdict
    assert v1 == v2


# F13 ------------------------------------------------------------------------------------
def test_f13_cost_offset_with_fd_gradient_no_false_certificate():
    p = Player("a", 1, lambda z: (z[0] - 0.5) ** 2 + 1e12, Box(0, 1), convex=True)
    g = Game([p])
    r = _quiet_verify(g, [0.8])
    # By hand: gain 0.09 (minimizer 0.5); float resolves it (ulp(1e12) = 1.2e-4).
    float_gain = g.cost(0, [0.8]) - g.cost(0, [0.5])
    assert float_gain > 10 * r.players[0].tolerance
    assert r.verdict == "not an equilibrium"


# F2 on Harker ---------------------------------------------------------------------------
def _harker_loose(U):
    a1, c1, a2, c2 = 8 / 3, 34.0, 5 / 4, 24.25
    S1 = Polyhedron([[1.0], [1.0]], lambda z: [15.0 - z[1], 10.0], lower=0.0, upper=U, dim=1)
    S2 = Polyhedron([[1.0], [1.0]], lambda z: [15.0 - z[0], 10.0], lower=0.0, upper=U, dim=1)
    P1 = Player("p1", 1, lambda z: z[0] ** 2 + a1 * z[0] * z[1] - c1 * z[0], S1,
                lambda z: np.array([2 * z[0] + a1 * z[1] - c1]), convex=True)
    P2 = Player("p2", 1, lambda z: z[1] ** 2 + a2 * z[0] * z[1] - c2 * z[1], S2,
                lambda z: np.array([2 * z[1] + a2 * z[0] - c2]), convex=True)
    X = Polyhedron([[1.0, 1.0], [1.0, 0.0], [0.0, 1.0]], [15.0, 10.0, 10.0],
                   lower=[0, 0], upper=[U, U])
    return Game([P1, P2], shared_constraint=X)


@pytest.mark.parametrize("U", [10.0, 1e6])
def test_f2_harker_redundant_bound_8_7_not_certified(U):
    # By hand: BR_1(7) = 23/3, gain (8 - 23/3)^2 = 1/9.
    r = _quiet_verify(_harker_loose(U), [8.0, 7.0])
    assert r.verdict == "not an equilibrium"
    assert r.variational == "no"


@pytest.mark.parametrize("U", [10.0, 1e6])
def test_f2_harker_redundant_bound_10_5_not_variational(U):
    r = _quiet_verify(_harker_loose(U), [10.0, 5.0])
    assert r.verdict == "equilibrium"
    assert r.variational == "no"


# F11 on the shared-budget game ---------------------------------------------------
@pytest.mark.parametrize("s", [1.0, 1e-7])
def test_f11_shared_budget_game_in_small_units_zero_not_certified(s):
    import sympy as sp

    from gnep import game_from_sympy

    x = sp.symbols("x1:4")
    a = (4, 6, 8)
    g = game_from_sympy(
        [(f"f{i}", [x[i]], 0.5 * (x[i] / s) ** 2 - a[i] * x[i] / s, [x[i] >= 0]) for i in range(3)],
        shared_constraints=[x[0] + x[1] + x[2] <= 9 * s])
    # By hand: at 0 firm 3 can move to 8 (in x units), cost -32 < 0.
    r = _quiet_verify(g, [0.0, 0.0, 0.0])
    assert r.verdict == "not an equilibrium"
    assert r.variational == "no"


# F14 ------------------------------------------------------------------------------------
# The merit's projection and, when the plain one fails, the cvxpy best response are solved in
# the set's widths and the cost's range (both gave false "not"/"inconclusive" at 1e-3, 1e-6).
@pytest.mark.parametrize("r0", [1.0, 1e-3, 1e-6, pytest.param(1e-9, marks=pytest.mark.xfail(
    strict=True, reason="known limitation: at radius 1e-9 the disc's extent programs and the "
    "best response lose accuracy: 'inconclusive', not a false certificate"))])
def test_f14_small_cvxpy_disc_minimizer_is_equilibrium(r0):
    import cvxpy as cp

    from gnep import CvxpySet

    t = np.array([2 * r0, 0.0])
    S = CvxpySet(lambda v, z: [cp.norm(v, 2) <= r0], 2, bounded=True)
    p = Player("a", 2, lambda z: float((z[0] - t[0]) ** 2 + z[1] ** 2), S,
               grad=lambda z: 2 * (np.asarray(z[:2]) - t),
               cvxpy_cost=lambda v, z: cp.sum_squares(v - t), convex=True)
    # By hand: -grad(r, 0) = (2r, 0) is in the disc's normal cone at (r, 0): the minimizer.
    assert _quiet_verify(Game([p]), [r0, 0.0]).verdict == "equilibrium"



# F6b: random jointly convex LQ GNEP, per-player cost scales 5e4 / 7e-7 / 4e-3 --------------
def _f6b_data():
    sizes = [2, 2, 2]
    J = np.array([[ 4.605251272546185   , -0.16284164625800407 ,  0.4231920818512508  ,  0.29348426867630123 ,  0.35723517647411956 ,  0.08426642895392303 ],
           [-0.16284164625800407 ,  4.34624146851399    , -0.029041969564216244,  0.7006816161197257  ,  0.5839011861853644  , -1.3847830033271218  ],
           [-0.20432266050496356 , -0.2095793645985906  ,  3.75209561358347    , -0.14710170560241287 ,  0.24285059038275397 , -0.6582451566892725  ],
           [-0.8465224220014852  ,  0.3627837274718049  , -0.14710170560241287 ,  3.746788190131473   ,  0.6474042582530048  , -0.5279082464281681  ],
           [ 0.03661331432744419 ,  0.26444195420410593 ,  0.16382076119282638 ,  0.5623158236466033  ,  4.229956396355171   ,  0.04602492064087421 ],
           [-0.15045679140157556 , -0.9347094998063868  , -0.352692857498518   , -0.585195543209748   ,  0.04602492064087421 ,  5.029878490167659   ]])
    c = np.array([-0.310677555710763  ,  0.7934754747070248 ,  0.11316469080765462, -3.760391476970735  , -6.5489500505227065 ,  4.622343135166105  ])
    lo = np.array([-0.7227729300861729, -0.4387670398966439, -0.5882306086569833, -1.9094502374248379, -0.9719156882413298, -0.8492890653283891])
    up = np.array([1.5992607047578218, 1.8840770890460026, 1.118373694332814 , 1.6662190631871912, 0.6762353971451088, 0.8307983661778138])
    a = np.array([1.3646579380618742, 0.8545960091994111, 0.9128227265323728, 0.7813163652560944, 0.8934717454781684, 1.7589859017775704])
    b = -0.17910501498664613
    sc = np.array([5.2080197760466224e+04, 6.6525754144098054e-07, 3.8263601054031268e-03])
    return sizes, J, c, lo, up, a, b, sc


def _f6b_ve(J, c, lo, up, a, b):
    """Solutions of VI(J z + c, X), X = box and a @ z <= b, by enumerating active sets (numpy)."""
    import itertools

    n = len(c)
    sols = []
    for act in itertools.product((0, 1, 2), repeat=n):
        act = np.array(act)
        fb = act == 0
        zfix = np.where(act == 1, lo, np.where(act == 2, up, 0.0))
        for row in (0, 1):
            nf = int(fb.sum())
            M = np.zeros((nf + row, nf + row))
            r = np.zeros(nf + row)
            M[:nf, :nf] = J[np.ix_(fb, fb)]
            r[:nf] = -(c[fb] + J[np.ix_(fb, ~fb)] @ zfix[~fb])
            if row:
                M[:nf, nf] = a[fb]
                M[nf, :nf] = a[fb]
                r[nf] = b - a[~fb] @ zfix[~fb]
            try:
                x = np.linalg.solve(M, r)
            except np.linalg.LinAlgError:
                continue
            z = zfix.copy()
            z[fb] = x[:nf]
            mu = x[nf] if row else 0.0
            F = J @ z + c + mu * a
            # sign conditions relative to each row's own scale (J rows may be scaled by 1e-7)
            sc_row = np.abs(J).sum(axis=1) + np.abs(c)
            ok = (mu >= 0 and np.all(z >= lo - 1e-12) and np.all(z <= up + 1e-12)
                  and a @ z <= b + 1e-12 and np.all(F[act == 1] >= -1e-12 * sc_row[act == 1])
                  and np.all(F[act == 2] <= 1e-12 * sc_row[act == 2]))
            if ok:
                sols.append(z)
    return sols


def test_f6b_random_gnep_scaled_players_ve_is_variational():
    sizes, J, c, lo, up, a, b, sc = _f6b_data()
    D = np.repeat(sc, sizes)
    sols = _f6b_ve(D[:, None] * J, D * c, lo, up, a, b)
    assert len(sols) == 1
    z = sols[0]
    starts = np.cumsum([0, *sizes])
    players = []
    for i in range(len(sizes)):
        s_ = slice(starts[i], starts[i + 1])

        def cost(y, s_=s_, i=i):
            xi = y[s_]
            return sc[i] * (0.5 * xi @ J[s_, s_] @ xi + xi @ (J[s_] @ y - J[s_, s_] @ xi + c[s_]))

        def grad(y, s_=s_, i=i):
            return sc[i] * (J[s_] @ y + c[s_])

        def rhs(y, s_=s_):
            return [b - (a @ y - a[s_] @ y[s_])]

        S = Polyhedron([a[s_]], rhs, lower=lo[s_], upper=up[s_], dim=sizes[i])
        players.append(Player(f"p{i}", sizes[i], cost, S, grad, convex=True))
    X = Polyhedron([a], [b], lower=lo, upper=up)
    r = _quiet_verify(Game(players, shared_constraint=X), z)
    assert r.verdict == "equilibrium"
    assert r.variational == "yes"


@pytest.mark.parametrize("U", [10.0, 1e6])
@pytest.mark.parametrize("z", [[10.0, 5.5], [10.5, 4.5]])
def test_f3_harker_redundant_bound_infeasible_point_rejected(U, z):
    # By hand: (10, 5.5) violates x1 + x2 <= 15 by 0.5; (10.5, 4.5) violates x1 <= 10 by 0.5.
    r = _quiet_verify(_harker_loose(U), z)
    assert r.verdict == "not an equilibrium"


# F15 ------------------------------------------------------------------------------------
def test_f15_wrong_user_gradient_with_convex_true_not_certified():
    p = Player("a", 1, lambda z: (z[0] - 0.3) ** 2, Box(0, 1), grad=lambda z: np.array([0.0]),
               convex=True)
    # By hand: minimizer 0.3, gain at 0.9 is 0.36; the zero gradient contradicts
    # f(0) = 0.09 < f(0.9) + 0 * (0 - 0.9) = 0.36, impossible for a convex f with that gradient.
    assert _quiet_verify(Game([p]), [0.9]).verdict != "equilibrium"

    # The convexity inequality itself is what rejects the certificate (not only the
    # sample point recorded as a better response): the report says so.
    r = _quiet_verify(Game([p]), [0.9])
    assert "convexity inequality fails" in r.players[0].certificate_basis


# Rules added after the review, each pinned directly ------------------------------------
def test_finite_difference_step_resolves_a_coordinate_far_from_zero():
    # F1's cost: (x - c - w/2)^2 on [c, c + w] with c = 1e9; by hand the derivative at c is -w.
    c, w = 1e9, 1e-3
    p = Player("a", 1, lambda z: (z[0] - c - w / 2) ** 2, Box(c, c + w))
    g = Game([p]).gradient(0, [c])
    assert np.all(np.isfinite(g)) and g[0] == pytest.approx(-w, rel=1e-3)


def test_finite_difference_step_grows_above_the_round_off_of_a_cost_offset():
    # F13's cost: (x - 0.5)^2 + 1e12; by hand the derivative at 0.8 is 0.6. The default step
    # changes the cost by less than one ulp of 1e12, so the step must grow.
    p = Player("a", 1, lambda z: (z[0] - 0.5) ** 2 + 1e12, Box(0, 1))
    g = Game([p]).gradient(0, [0.8])
    assert g[0] == pytest.approx(0.6, rel=1e-2)


def test_a_closed_form_of_a_cost_not_declared_convex_is_the_users_claim_not_convexity():
    p = Player("a", 1, lambda z: (z[0] - 0.5) ** 2, Box(0, 1),
               best_response=lambda z: np.array([0.5]))
    r = _quiet_verify(Game([p]), [0.5])
    assert r.verdict == "equilibrium"
    assert r.players[0].certificate == "global (exact)"
    assert "user's claim" in r.players[0].certificate_basis
    declared = Player("a", 1, p.cost, Box(0, 1), best_response=p.best_response, convex=True)
    assert _quiet_verify(Game([declared]), [0.5]).players[0].certificate == "global (convex)"


def test_round_off_of_a_parametric_set_is_no_evidence_against_an_exact_equilibrium():
    # FK A.11: by hand the GNEs are x1 in [1/2, 1], x2 = 1 - x1. Gauss–Seidel ends at
    # (1, 3e-16): x2 <= 1 - x1 = 0 is "violated" by round-off only.
    from gnep.testproblems import fk_problem

    game = fk_problem("A.11").game
    assert _quiet_verify(game, [1.0, 3e-16]).verdict == "equilibrium"
    assert _quiet_verify(game, [0.6, 0.4]).verdict == "equilibrium"
    assert _quiet_verify(game, [0.4, 0.6]).verdict == "not an equilibrium"


def test_a_convex_player_on_an_unbounded_set_is_certified_at_its_minimizer():
    # (x - 1)^2 + (y + 2)^2 + x y on R^2: by hand the minimizer solves [[2, 1], [1, 2]] v =
    # (2, -4), v = (8/3, -10/3). The finite-difference gradient there is not exactly 0, so
    # the linearized cost is unbounded below: no finite bound, the convex best response's
    # gain decides (not "inconclusive"); 0.1 away it is refuted.
    p = Player("a", 2, lambda z: (z[0] - 1.0) ** 2 + (z[1] + 2.0) ** 2 + z[0] * z[1],
               Box([-np.inf] * 2, [np.inf] * 2), convex=True)
    v = np.array([8 / 3, -10 / 3])
    assert _quiet_verify(Game([p]), v).verdict == "equilibrium"
    assert _quiet_verify(Game([p]), v + np.array([0.1, 0.0])).verdict == "not an equilibrium"


@pytest.mark.parametrize("C", [0.0, 1.0, 1e6])
def test_f5_unbounded_coordinate_verdict_invariant_under_cost_offset(C):
    # (x - 1e-9)^2 + C over R at 0, exact gradient: the minimizer is 1e-9 away, the only
    # scale there is; an offset of the cost must not change "not an equilibrium".
    p = Player("a", 1, lambda z: (z[0] - 1e-9) ** 2 + C, Box(-np.inf, np.inf),
               grad=lambda z: np.array([2 * (z[0] - 1e-9)]), convex=True)
    assert _quiet_verify(Game([p]), [0.0]).verdict == "not an equilibrium"


@pytest.mark.parametrize(("z0", "m"), [(0.75, 0.75), (0.1 + 0.2, 0.3)])
def test_f5_unbounded_minimizer_with_fd_or_round_off_gradient_is_equilibrium(z0, m):
    # (x - m)^2 + 3 over R at its minimizer (0.1 + 0.2 differs from 0.3 by round-off), with
    # and without a gradient: no scale may come from a gradient of noise size.
    for grad in (None, lambda z: np.array([2 * (z[0] - m)])):
        p = Player("a", 1, lambda z: (z[0] - m) ** 2 + 3.0, Box(-np.inf, np.inf),
                   grad=grad, convex=True)
        assert _quiet_verify(Game([p]), [z0]).verdict == "equilibrium", grad


@pytest.mark.parametrize("r0", [1.0, 1e-6])
def test_f14_small_cvxpy_disc_non_minimizer_is_not_an_equilibrium(r0):
    import cvxpy as cp

    from gnep import CvxpySet

    t = np.array([2 * r0, 0.0])
    S = CvxpySet(lambda v, z: [cp.norm(v, 2) <= r0], 2, bounded=True)
    p = Player("a", 2, lambda z: float((z[0] - t[0]) ** 2 + z[1] ** 2), S,
               grad=lambda z: 2 * (np.asarray(z[:2]) - t),
               cvxpy_cost=lambda v, z: cp.sum_squares(v - t), convex=True)
    # By hand: at (0, r0) the cost is 5 r0^2, at the minimizer (r0, 0) it is r0^2.
    r = _quiet_verify(Game([p]), [0.0, r0])
    assert r.verdict == "not an equilibrium"
    # The gain found is achieved by a feasible witness: above eps, at most the true 4 r0^2
    # (the plain best response, in the player's units, may stop short of the minimizer).
    gain = r.players[0].deviation_gain
    assert r.players[0].tolerance < gain <= 4 * r0 ** 2 * (1 + 1e-6)
