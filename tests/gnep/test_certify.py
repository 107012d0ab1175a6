"""Adversarial property tests of verify's verdicts on random linear-quadratic games.

Ground truth comes from plain numpy, not from gnep: the KKT conditions of the
game (and of each player's own problem) are solved by enumerating every
active set (each coordinate at its lower bound, its upper bound or free; the
shared row active or not) and keeping the solution whose signs check out.
The games are strongly monotone (``M = S + K``, ``S`` symmetric positive
definite, ``K`` skew with zero diagonal blocks), so the Nash equilibrium and
the variational equilibrium are unique.
"""

from __future__ import annotations

import dataclasses
import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gnep.certify import CERTIFICATE_KINDS, convex_gain_bound, linear_minimum, player_scales
from gnep.game import Game, Player
from gnep.sets import Box, Polyhedron
from gnep.verify import verify


@dataclasses.dataclass(frozen=True)
class LQ:
    """``theta_i(z) = 1/2 x_i' M_ii x_i + x_i' (sum_{j != i} M_ij x_j + q_i)`` on boxes."""

    sizes: tuple[int, ...]
    M: np.ndarray
    q: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    a: np.ndarray | None = None  # shared row a' z <= b
    b: float = 0.0

    @property
    def slices(self) -> list[slice]:
        ends = np.cumsum((0, *self.sizes))
        return [slice(int(s), int(e)) for s, e in itertools.pairwise(ends)]


def random_lq(seed: int, n_players: int, shared: bool) -> LQ:
    rng = np.random.default_rng(seed)
    sizes = tuple(int(s) for s in rng.integers(1, 3, size=n_players))
    n = sum(sizes)
    G = rng.normal(size=(n, n))
    S = G @ G.T / n + 0.5 * np.eye(n)
    B = rng.normal(size=(n, n))
    K = B - B.T
    ends = np.cumsum((0, *sizes))
    for s, e in itertools.pairwise(ends):
        K[s:e, s:e] = 0.0
    q = rng.normal(size=n) * 2.0
    lower = -rng.uniform(0.0, 1.0, size=n)
    upper = lower + rng.uniform(0.5, 2.0, size=n)
    a = b = None
    if shared:
        a = rng.uniform(0.2, 1.0, size=n)
        b = float(a @ (lower + 0.4 * (upper - lower)))
    return LQ(sizes, S + K, q, lower, upper, a, 0.0 if b is None else b)


def kkt_solve(Q, r, lo, up, a=None, b=0.0, tol=1e-9):
    """All-active-set KKT solve of ``Q x + r + lam a + nu = 0`` on a box (+ a' x <= b).

    For symmetric PD ``Q`` this is ``min 1/2 x'Qx + r'x``; for a monotone
    ``Q`` it is the VI (common multiplier ``lam``). Returns the first
    solution whose primal and dual signs hold.
    """
    n = r.size
    rows = (False, True) if a is not None else (False,)
    for states in itertools.product((0, 1, 2), repeat=n):  # 0 lower, 1 upper, 2 free
        st_ = np.array(states)
        for active in rows:
            x = np.where(st_ == 0, lo, up).astype(float)
            free = st_ == 2
            m = int(free.sum()) + int(active)
            if m:
                A = np.zeros((m, m))
                rhs = np.zeros(m)
                fi = np.flatnonzero(free)
                A[: fi.size, : fi.size] = Q[np.ix_(fi, fi)]
                rhs[: fi.size] = -(r[fi] + Q[np.ix_(fi, ~free)] @ x[~free])
                if active:
                    A[: fi.size, -1] = a[fi]
                    A[-1, : fi.size] = a[fi]
                    rhs[-1] = b - a[~free] @ x[~free]
                try:
                    sol = np.linalg.solve(A, rhs)
                except np.linalg.LinAlgError:
                    continue
                x[fi] = sol[: fi.size]
                lam = sol[-1] if active else 0.0
            else:
                lam = 0.0
            scale = 1.0 + np.abs(x).max()
            if np.any(x < lo - tol * scale) or np.any(x > up + tol * scale):
                continue
            if a is not None and (a @ x > b + tol * scale or lam < -tol):
                continue
            grad = Q @ x + r + (lam * a if a is not None else 0.0)
            gs = 1.0 + np.abs(grad).max() + np.abs(r).max()
            if np.any(grad[st_ == 0] < -tol * gs) or np.any(grad[st_ == 1] > tol * gs):
                continue
            return x
    raise AssertionError("no KKT point found (the game should have one)")


def truth(lq: LQ) -> np.ndarray:
    return kkt_solve(lq.M, lq.q, lq.lower, lq.upper, lq.a, lq.b)


def true_best_response(lq: LQ, i: int, z: np.ndarray) -> np.ndarray:
    sl = lq.slices[i]
    Q = lq.M[sl, sl]
    r = lq.M[sl] @ z - Q @ z[sl] + lq.q[sl]
    a = b = None
    if lq.a is not None:
        a = lq.a[sl]
        b = lq.b - (lq.a @ z - a @ z[sl])
    return kkt_solve(Q, r, lq.lower[sl], lq.upper[sl], a, 0.0 if b is None else b)


def build(lq: LQ, scale=None, offset=None, d=None, extra=False, cvxpy=False,
          closed_form=True) -> Game:
    """The game in transformed form: costs ``s_i theta_i + o_i``, variables ``z' = d z``.

    With ``closed_form`` the players' best responses are the independent KKT
    enumeration (fast and exact, so the property tests spend their time in
    verify); otherwise scipy's (or cvxpy's, with ``cvxpy``).
    """
    m = len(lq.sizes)
    scale = np.ones(m) if scale is None else np.asarray(scale, float)
    offset = np.zeros(m) if offset is None else np.asarray(offset, float)
    d = np.ones(lq.q.size) if d is None else np.asarray(d, float)
    lo, up = lq.lower * d, lq.upper * d
    players = []
    for i, sl in enumerate(lq.slices):
        def cost(zp, i=i, sl=sl):
            z = zp[: d.size] / d
            x = z[sl]
            other = lq.M[sl] @ z - lq.M[sl, sl] @ x
            return scale[i] * float(0.5 * x @ lq.M[sl, sl] @ x + x @ (other + lq.q[sl])) + offset[i]

        def grad(zp, i=i, sl=sl):
            z = zp[: d.size] / d
            return scale[i] * (lq.M[sl] @ z + lq.q[sl]) / d[sl]

        if lq.a is None:
            fset = Box(lo[sl], up[sl])
        else:
            ap = lq.a / d

            def rhs(zp, sl=sl, ap=ap):
                return [lq.b - (ap @ zp[: d.size] - ap[sl] @ zp[sl])]

            fset = Polyhedron([ap[sl]], rhs, lower=lo[sl], upper=up[sl])
        cvx = None
        if cvxpy:
            import cvxpy as cp

            def cvx(v, zp, i=i, sl=sl):
                z = zp[: d.size] / d
                x = cp.multiply(v, 1.0 / d[sl])
                other = lq.M[sl] @ z - lq.M[sl, sl] @ z[sl]
                Q = lq.M[sl, sl]
                return scale[i] * (0.5 * cp.quad_form(x, Q) + x @ (other + lq.q[sl]))

        br = None
        if closed_form and not cvxpy:
            def br(zp, i=i, sl=sl):
                return true_best_response(lq, i, zp[: d.size] / d) * d[sl]

        players.append(Player(f"p{i}", len(range(sl.start, sl.stop)), cost, fset, grad=grad,
                              best_response=br, cvxpy_cost=cvx, convex=None if cvxpy else True))
    shared = None
    if extra:
        big = 1e8
        players.append(Player("huge", 1, lambda zp: big * float((zp[-1] - 0.3) ** 2),
                              Box(0.0, 1.0), grad=lambda zp: np.array([2 * big * (zp[-1] - 0.3)]),
                              convex=True))
    if lq.a is not None:
        ap = lq.a / d
        A = np.append(ap, 0.0) if extra else ap
        lo_all = np.append(lo, 0.0) if extra else lo
        up_all = np.append(up, 1.0) if extra else up
        shared = Polyhedron([A], [lq.b], lower=lo_all, upper=up_all)
    return Game(players, shared_constraint=shared, name="lq")


def point(lq: LQ, z: np.ndarray, d=None, extra=False) -> np.ndarray:
    zp = z * (1.0 if d is None else d)
    return np.append(zp, 0.3) if extra else zp


games = st.builds(
    lambda seed, n, shared: (seed, n, shared),
    st.integers(0, 10_000), st.integers(2, 3), st.booleans(),
)


@settings(max_examples=25)
@given(spec=games, data=st.data())
def test_verdicts_agree_with_independent_truth_and_are_invariant(spec, data) -> None:
    seed, n, shared = spec
    lq = random_lq(seed, n, shared)
    z_star = truth(lq)
    m = len(lq.sizes)
    base = verify(build(lq), z_star)
    assert base.verdict == "equilibrium", base.reason  # no false "not" at the truth
    expected_vi = "yes" if shared else "not applicable"
    assert base.variational == expected_vi
    assert all(p.certificate == "global (convex)" and p.certified for p in base.players)

    # the same point under transformations: same verdict and variational answer
    per_player = data.draw(st.lists(st.sampled_from([1e-8, 1e-3, 1.0, 1e4, 1e8]),
                                    min_size=m, max_size=m))
    common = data.draw(st.sampled_from([1e-8, 1e8]))
    offsets = data.draw(st.lists(st.floats(-100, 100), min_size=m, max_size=m))
    d = np.array(data.draw(st.lists(st.sampled_from([1e-6, 1e-3, 1.0, 1e3, 1e6]),
                                    min_size=lq.q.size, max_size=lq.q.size)))
    variants = [
        ("per-player scaling", build(lq, scale=per_player), point(lq, z_star), False),
        ("common scaling + offsets", build(lq, scale=[common] * m, offset=offsets),
         point(lq, z_star), True),
        ("variable rescaling", build(lq, d=d), point(lq, z_star, d), True),
        ("unrelated huge player", build(lq, extra=True), point(lq, z_star, extra=True), True),
    ]
    for label, game, zp, same_vi in variants:
        rep = verify(game, zp)
        assert rep.verdict == "equilibrium", (label, rep.reason)
        if same_vi:
            assert rep.variational == expected_vi, (label, rep.variational_reason)

    # perturbed points: never a false "equilibrium", and the same verdict everywhere
    i = data.draw(st.integers(0, m - 1))
    sl = lq.slices[i]
    j = sl.start + data.draw(st.integers(0, sl.stop - sl.start - 1))
    delta = data.draw(st.sampled_from([1e-4, 1e-3, 0.05, 0.4]))
    width = lq.upper[j] - lq.lower[j]
    z = z_star.copy()
    room_up = lq.upper[j] - z[j]
    z[j] += delta * width if room_up >= delta * width else -delta * width
    if lq.a is not None and lq.a @ z > lq.b:
        return  # infeasible: trivially rejected, nothing adversarial to learn
    gaps = [np.max(np.abs(true_best_response(lq, k, z) - z[lq.slices[k]])
                   / (lq.upper - lq.lower)[lq.slices[k]]) for k in range(m)]
    if max(gaps) < 1e-4:
        return  # another GNE of the shared-constraint game (they form a set)
    verdicts = {
        "base": verify(build(lq), z).verdict,
        "per-player scaling": verify(build(lq, scale=per_player), z).verdict,
        "offsets": verify(build(lq, offset=offsets), z).verdict,
        "rescaled": verify(build(lq, d=d), point(lq, z, d)).verdict,
        "huge player": verify(build(lq, extra=True), point(lq, z, extra=True)).verdict,
    }
    assert set(verdicts.values()) == {"not an equilibrium"}, (verdicts, delta, gaps)


@pytest.mark.parametrize("seed", [0, 5, 10])
def test_scipy_best_responses_give_the_same_verdicts(seed: int) -> None:
    lq = random_lq(seed, 3, seed % 2 == 0)
    z_star = truth(lq)
    assert verify(build(lq, closed_form=False), z_star).verdict == "equilibrium"
    z = z_star.copy()
    z[0] += 0.05 * (lq.upper[0] - lq.lower[0]) * (1 if z[0] < lq.upper[0] - 0.1 else -1)
    if lq.a is None or lq.a @ z <= lq.b:
        assert verify(build(lq, closed_form=False), z).verdict == verify(build(lq), z).verdict


def test_kkt_enumeration_matches_a_hand_solved_game() -> None:
    # min 1/2 x^2 - 2x on [0, 1]: x = 1 (upper bound active); VI of 2x + y - 1, x + 2y - 4
    # on [0, 3]^2: interior point x = -2/3 < 0, so x = 0 and y = 2.
    assert kkt_solve(np.eye(1), np.array([-2.0]), np.zeros(1), np.ones(1)) == pytest.approx([1.0])
    M = np.array([[2.0, 1.0], [1.0, 2.0]])
    x = kkt_solve(M, np.array([-1.0, -4.0]), np.zeros(2), np.full(2, 3.0))
    assert x == pytest.approx([0.0, 2.0])


def test_cvxpy_players_are_dcp_certified_and_agree_with_the_truth() -> None:
    lq = random_lq(7, 3, True)
    z_star = truth(lq)
    rep = verify(build(lq, cvxpy=True), z_star)
    assert rep.verdict == "equilibrium", rep.reason
    assert {p.certificate_basis for p in rep.players} == {"DCP-convex cvxpy cost"}
    d = np.geomspace(1e-6, 1e6, lq.q.size)
    big = verify(build(lq, scale=[1e8, 1e-8, 1.0], d=d, cvxpy=True), point(lq, z_star, d))
    assert big.verdict == "equilibrium", big.reason


def test_gain_bound_is_an_upper_bound_on_the_true_gain() -> None:
    lq = random_lq(3, 3, True)
    game = build(lq)
    rng = np.random.default_rng(0)
    for _ in range(20):
        z = truth(lq) + rng.normal(scale=0.1, size=lq.q.size)
        z = np.clip(z, lq.lower, lq.upper)
        if lq.a @ z > lq.b:
            continue
        for k, sl in enumerate(lq.slices):
            br = true_best_response(lq, k, z)
            gain = game.cost(k, z) - game.cost(k, game.with_block(z, k, br))
            for v in (z[sl], br):
                g = game.gradient(k, game.with_block(z, k, v))
                bound = convex_gain_bound(game, k, z, game.cost(k, z), v, g)
                assert bound >= gain - 1e-12 * (1 + abs(gain))
            # tight at the true best response: the linearization there is exact
            g = game.gradient(k, game.with_block(z, k, br))
            assert convex_gain_bound(game, k, z, game.cost(k, z), br, g) == pytest.approx(
                gain, abs=1e-9)


def test_linear_minimum_over_a_polyhedron_is_the_lp_value() -> None:
    # min -x - y over x + y <= 1, 0 <= x, y <= 1: -1
    game = Game([Player("p", 2, lambda z: 0.0, Polyhedron([[1.0, 1.0]], [1.0], lower=0.0,
                                                         upper=1.0), convex=True)])
    assert linear_minimum(game, 0, np.array([-1.0, -1.0]), np.zeros(2)) == pytest.approx(-1.0)
    # an unbounded direction gives no finite bound
    open_game = Game([Player("p", 1, lambda z: 0.0, Box(0.0, np.inf), convex=True)])
    assert linear_minimum(open_game, 0, np.array([-1.0]), np.zeros(1)) == -np.inf
    assert linear_minimum(open_game, 0, np.array([1.0]), np.zeros(1)) == 0.0


def test_cost_range_does_not_use_the_gain() -> None:
    # Flat over the box except at the best response? No such cost here: the range is
    # the spread over the box's faces, the same at any z_1 for this separable cost.
    game = Game([Player("p", 1, lambda z: float((z[0] - 0.25) ** 2), Box(0.0, 1.0))])
    a = player_scales(game, 0, np.array([0.25]), np.array([0.0]))
    b = player_scales(game, 0, np.array([0.9]), np.array([1.3]))
    assert a.cost_range == pytest.approx(0.75 ** 2)
    assert b.cost_range == pytest.approx(1.3)  # first-order variation |g| w dominates there
    assert "local only" in CERTIFICATE_KINDS


def test_relative_violation_treats_round_off_of_a_parametric_row_as_zero():
    """x2 <= 1 - x1 at x1 = 1: x2 = 3e-16 is round-off (FK A.11's Gauss–Seidel point), 1e-9 is not."""
    from gnep import Game, Player, Polyhedron
    from gnep.certify import relative_violation

    a = Player("a", 1, lambda z: (z[0] - 1.0) ** 2, Polyhedron([[1.0]], [2.0], dim=1), convex=True)
    b = Player("b", 1, lambda z: (z[1] - 0.5) ** 2,
               Polyhedron([[1.0]], lambda z: [1.0 - z[0]], dim=1), convex=True)
    game = Game([a, b])
    z = np.array([1.0, 3e-16])
    assert relative_violation(game, 1, z[1:], z, np.ones(1)) == 0.0
    z = np.array([1.0, 1e-9])
    assert relative_violation(game, 1, z[1:], z, np.ones(1)) >= 0.9e-9


def test_a_coordinate_pinned_by_a_binding_row_up_to_round_off_keeps_its_declared_size():
    # Found by the dev profile: at this game's VE a shared row pins player 0's first
    # coordinate, and bound propagation leaves it an interval 1e-14 wide (round-off). Taken
    # as the set's size it made the projection's metric 1e28 times uneven (Clarabel then
    # called the QP unbounded and the verdict was "inconclusive" at the truth).
    lq = random_lq(246, 3, True)
    report = verify(build(lq), truth(lq))
    assert report.verdict == "equilibrium", report.reason
    assert report.variational == "yes"


def test_implied_bounds_of_a_half_line_row():
    # -x <= -1 is x >= 1: a half-line, not a coordinate pinned by its rows.
    from gnep.certify import implied_bounds

    lo, up = implied_bounds(Polyhedron(A=[[-1.0]], b=[-1.0], dim=1), np.array([1.0]), 1)
    assert lo[0] == pytest.approx(1.0, abs=1e-12) and up[0] == np.inf


def test_gain_bound_on_a_row_cut_set_matches_an_independent_lp():
    # f = (x1 - 1)^2 + (x2 - 1)^2 on the triangle x1 + x2 <= 1, x >= 0, at (0.2, 0.1), with a
    # "closed form" that stays put (so the bound is formed at the current block only). The
    # convexity bound there is g^T z - min_{w in S} g^T w, g = (-1.6, -1.8): the minimum is
    # at the vertex (0, 1), -1.8, so the bound is -0.5 + 1.8 = 1.3 (and scipy's LP agrees).
    import warnings

    import scipy.optimize

    S = Polyhedron(A=[[1.0, 1.0]], b=[1.0], lower=[0.0, 0.0], upper=[1.0, 1.0])
    p = Player("a", 2, lambda z: (z[0] - 1.0) ** 2 + (z[1] - 1.0) ** 2, S,
               grad=lambda z: 2.0 * (np.asarray(z[:2]) - 1.0), best_response=lambda z: np.array(z[:2], float),
               convex=True)
    z = np.array([0.2, 0.1])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        r = verify(Game([p]), z)
    g = 2.0 * (z - 1.0)
    lp = scipy.optimize.linprog(g, A_ub=[[1.0, 1.0]], b_ub=[1.0], bounds=[(0, 1), (0, 1)],
                                method="highs")
    assert lp.status == 0 and lp.fun == pytest.approx(-1.8, abs=1e-12)
    assert r.players[0].gain_bound == pytest.approx(float(g @ z) - lp.fun, rel=1e-9)
    assert r.verdict == "not an equilibrium"


@pytest.mark.parametrize("x1", [0.3, float(np.nextafter(0.3, 1.0)), 0.3 + 1e-9])
def test_cost_range_on_an_equality_segment_is_the_segments_own(x1):
    # f = (x1 - 0.3)^2 on the segment x1 + x2 = 1 of [0, 1]^2. By hand its variation over the
    # segment is max(0.3^2, 0.7^2) = 0.49 at most; no coordinate move stays on the segment,
    # so the sample points are pulled into it along the segment: (0.65, 0.35) gives 0.1225.
    # At the minimizer (its gradient 0, or 1e-16 one ulp away, or 2e-9 a solver's 1e-9 away,
    # well within tol 1e-6 of the segment's length) the cost range is
    # of that order, not the gradient's round-off, and the point is certified.
    import warnings

    S = Polyhedron(A_eq=[[1.0, 1.0]], b_eq=[1.0], lower=[0.0, 0.0], upper=[1.0, 1.0])
    p = Player("a", 2, lambda z: (z[0] - 0.3) ** 2, S,
               grad=lambda z: np.array([2.0 * (z[0] - 0.3), 0.0]), convex=True)
    g = Game([p])
    z = np.array([x1, 1.0 - x1])
    sc = player_scales(g, 0, z, g.gradient(0, z))
    assert 0.1 <= sc.cost_range <= 0.49
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        assert verify(g, z).verdict == "equilibrium"
