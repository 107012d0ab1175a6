"""Quadratic players and exact LQ solvers against hand-solved games and brute force."""

import itertools

import cvxpy as cp
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import gnep
from gnep.exceptions import InvalidInputError
from gnep.lq import LQGame, quadratic_player, random_lq_game, solve_lq
from gnep.lq_enumerate import enumerate_equilibria


def harker():
    # x1^2 + 8/3 x1 x2 - 34 x1 and x2^2 + 5/4 x1 x2 - 24.25 x2 on [0, 10]^2, x1 + x2 <= 15.
    return LQGame([[[2.0]], [[2.0]]], [[[8 / 3]], [[5 / 4]]], [[-34.0], [-24.25]],
                  [0, 0], [10, 10], A_shared=[[1, 1]], b_shared=[15], names=["p1", "p2"])


def rows_of(lq):
    """All rows G z <= h of an LQ game, built here independently of gnep.lq."""
    G, h = [lq.A_shared], [lq.b_shared]
    for s, A, b in zip(lq.slices, lq.A, lq.b, strict=True):
        full = np.zeros((A.shape[0], lq.n))
        full[:, s] = A
        G.append(full)
        h.append(b)
    eye = np.eye(lq.n)
    fin_lo, fin_up = np.isfinite(lq.lower), np.isfinite(lq.upper)
    G += [-eye[fin_lo], eye[fin_up]]
    h += [-lq.lower[fin_lo], lq.upper[fin_up]]
    return np.vstack(G), np.concatenate(h)


def jacobian_of(lq):
    J = np.zeros((lq.n, lq.n))
    for i, s in enumerate(lq.slices):
        others = [k for k in range(lq.n) if not s.start <= k < s.stop]
        J[s, s] = lq.Q[i]
        J[np.ix_(range(s.start, s.stop), others)] = lq.C[i]
    return J, np.concatenate(lq.c)


def brute_force_ve(lq):
    """All VE by enumerating active row sets of the KKT system with common multipliers."""
    J, r = jacobian_of(lq)
    G, h = rows_of(lq)
    n, m = lq.n, G.shape[0]
    sols = []
    for bits in itertools.product((False, True), repeat=m):
        A = np.array(bits, dtype=bool)  # bool even with no rows (bits = ())
        K = np.block([[J, G[A].T], [G[A], np.zeros((A.sum(), A.sum()))]])
        try:
            x = np.linalg.solve(K, np.concatenate([-r, h[A]]))
        except np.linalg.LinAlgError:
            continue
        z, lam = x[:n], x[n:]
        if np.all(lam >= -1e-9) and np.all(G @ z <= h + 1e-9):
            sols.append(z)
    return sols


def check_player_kkt(lq, z, mult, tol=1e-8):
    """Each player's KKT conditions at z with its own multipliers, computed directly."""
    J, r = jacobian_of(lq)
    F = J @ z + r
    slack = lq.b_shared - lq.A_shared @ z
    assert np.all(slack >= -tol)
    for i, (s, mu) in enumerate(zip(lq.slices, mult, strict=True)):
        stat = F[s] + lq.A_shared[:, s].T @ mu.shared + lq.A[i].T @ mu.own - mu.lower + mu.upper
        np.testing.assert_allclose(stat, 0.0, atol=tol)
        for val in (mu.shared, mu.own, mu.lower, mu.upper):
            assert np.all(val >= 0.0)
        assert np.max(np.abs(mu.shared * slack), initial=0) <= tol
        assert np.max(np.abs(mu.lower * np.where(np.isfinite(lq.lower[s]), z[s] - lq.lower[s], 0)), initial=0) <= tol
        assert np.max(np.abs(mu.upper * np.where(np.isfinite(lq.upper[s]), lq.upper[s] - z[s], 0)), initial=0) <= tol
        assert np.max(np.abs(mu.own * (lq.b[i] - lq.A[i] @ z[s])), initial=0) <= tol


# -- the exact VE ------------------------------------------------------------------
@pytest.mark.parametrize("method", ["auto", "active-set", "lemke"])
def test_harker_ve(method):
    res = solve_lq(harker(), method=method)
    assert res.converged and res.status == "solved"
    np.testing.assert_allclose(res.z, [5.0, 9.0], atol=1e-12)
    assert res.shared_prices.tolist() == [0.0]  # 5 + 9 < 15: the shared row is slack
    check_player_kkt(harker(), res.z, res.multipliers)


def test_cournot_closed_form():
    # Inverse demand P = a - b sum q, unit costs c_i: cost_i = b q_i^2 + b q_i sum_{-i} q - (a - c_i) q_i.
    a, b = 100.0, 2.0
    c = np.array([10.0, 12.0, 14.0, 16.0, 18.0])
    N = len(c)
    lq = LQGame([[[2 * b]]] * N, [[[b] * (N - 1)]] * N, [[-(a - ci)] for ci in c], np.zeros(N), np.full(N, 1e3))
    q = (a - (N + 1) * c + c.sum()) / (b * (N + 1))  # textbook closed form (interior)
    for method in ("active-set", "lemke"):
        np.testing.assert_allclose(solve_lq(lq, method=method).z, q, rtol=1e-12)


def test_normalized_equilibrium_with_weights_hand_solved():
    # min 0.5 x_i^2 - 10 x_i on [-10, 10], x1 + x2 <= 2. VE: x = (1, 1), price 9.
    # Weights (1, 2): x1 = 10 - lam, x2 = 10 - lam / 2, x1 + x2 = 2 -> lam = 12, x = (-2, 4).
    lq = LQGame([[[1.0]], [[1.0]]], [[[0.0]], [[0.0]]], [[-10.0], [-10.0]], [-10, -10], [10, 10],
                A_shared=[[1, 1]], b_shared=[2])
    ve = solve_lq(lq)
    np.testing.assert_allclose(ve.z, [1.0, 1.0], atol=1e-12)
    np.testing.assert_allclose([m.shared[0] for m in ve.multipliers], [9.0, 9.0], atol=1e-12)
    for method in ("active-set", "lemke"):
        ne = solve_lq(lq, weights=[1.0, 2.0], method=method)
        np.testing.assert_allclose(ne.z, [-2.0, 4.0], atol=1e-12)
        np.testing.assert_allclose(ne.shared_prices, [12.0], atol=1e-12)
        np.testing.assert_allclose([m.shared[0] for m in ne.multipliers], [12.0, 6.0], atol=1e-12)
        check_player_kkt(lq, ne.z, ne.multipliers)


def test_to_solve_result_and_verify_prices_agree_with_the_hand_solution():
    # The weighted game above: x = (-2, 4), player prices 12 and 6 (by hand).
    lq = LQGame([[[1.0]], [[1.0]]], [[[0.0]], [[0.0]]], [[-10.0], [-10.0]], [-10, -10], [10, 10],
                A_shared=[[1, 1]], b_shared=[2])
    sr = solve_lq(lq, weights=[1.0, 2.0]).to_solve_result()
    assert isinstance(sr, gnep.SolveResult) and sr.converged and sr.method == "lq-active-set"
    np.testing.assert_allclose([m.shared[0] for m in sr.multipliers], [12.0, 6.0], atol=1e-12)
    report = gnep.verify(lq.game(), sr.z)
    np.testing.assert_allclose([p.prices[0] for p in report.prices.players], [12.0, 6.0],
                               rtol=1e-9)
    assert report.prices.equal == "no" and report.variational == "no"
    ve = gnep.verify(lq.game(), solve_lq(lq).z)
    np.testing.assert_allclose([p.prices[0] for p in ve.prices.players], [9.0, 9.0], rtol=1e-9)
    assert ve.prices.equal == "yes" and ve.variational == "yes"


def test_to_solve_result_of_a_failure_has_no_multipliers():
    # x1 + x2 <= -1 with x >= 0: no feasible point; Lemke's ray on a monotone game proves it.
    lq = LQGame([[[1.0]], [[1.0]]], [[[0.0]], [[0.0]]], [[-1.0], [-1.0]], [0, 0], [10, 10],
                A_shared=[[1, 1]], b_shared=[-1])
    res = solve_lq(lq, method="lemke")
    assert res.status == "infeasible"
    sr = res.to_solve_result()
    assert sr.status == "failed" and not sr.converged and sr.multipliers is None
    assert sr.message.startswith("infeasible")


def test_active_set_handles_active_bounds_with_their_multipliers():
    # min 0.5 x1^2 + 3 x1 and 0.5 x2^2 - 7 x2 on [0, 5]: x = (0, 5), lower price 3, upper price 2.
    lq = LQGame([[[1.0]], [[1.0]]], [[[0.0]], [[0.0]]], [[3.0], [-7.0]], [0, 0], [5, 5])
    res = solve_lq(lq, method="active-set")
    assert res.converged and res.method == "active-set"
    assert res.z.tolist() == [0.0, 5.0]
    assert res.multipliers[0].lower.tolist() == [3.0] and res.multipliers[1].upper.tolist() == [2.0]
    assert res.multipliers[0].upper.tolist() == [0.0] and res.multipliers[1].lower.tolist() == [0.0]


@st.composite
def small_lq(draw):
    seed = draw(st.integers(0, 2**31 - 1))
    rng = np.random.default_rng(seed)
    N = draw(st.integers(1, 3))
    sizes = [draw(st.integers(1, 2)) for _ in range(N)]
    n = sum(sizes)
    Qs, Cs, cs, As, bs = [], [], [], [], []
    for k in sizes:
        B = rng.normal(size=(k, k))
        Qs.append(B @ B.T + 0.5 * np.eye(k))
        Cs.append(rng.normal(scale=0.3, size=(k, n - k)))
        cs.append(rng.normal(scale=3.0, size=k))
        if draw(st.booleans()):
            As.append(rng.normal(size=(1, k)))
            bs.append(np.array([1.0]))
        else:
            As.append(None)
            bs.append(None)
    lower = np.where(rng.random(n) < 0.7, -2.0, -np.inf)
    upper = np.where(rng.random(n) < 0.5, 2.0, np.inf)
    shared = draw(st.integers(0, 1))
    A_sh = rng.uniform(0.2, 1.0, size=(shared, n)) if shared else None
    b_sh = np.ones(shared) if shared else None
    return LQGame(Qs, Cs, cs, lower, upper, As, bs, A_sh, b_sh)


@settings(max_examples=25)
@given(small_lq())
def test_ve_matches_brute_force_and_kkt(lq):
    truth = brute_force_ve(lq)
    J, _ = jacobian_of(lq)
    monotone = np.linalg.eigvalsh(J + J.T)[0] > 1e-9
    for method in ("auto", "lemke"):
        res = solve_lq(lq, method=method)
        if truth and monotone:
            assert res.converged, res.message
        if not res.converged:
            assert not truth
            continue
        check_player_kkt(lq, res.z, res.multipliers, tol=1e-7)
        assert any(np.allclose(res.z, t, atol=1e-7) for t in truth)
        # VE: the shared prices are common to the players that the rows involve.
        for j in range(lq.A_shared.shape[0]):
            prices = {round(m.shared[j], 9) for m, s in zip(res.multipliers, lq.slices, strict=True)
                      if np.any(lq.A_shared[j, s] != 0)}
            assert len(prices) == 1


def test_infeasible_monotone_game_reported():
    lq = LQGame([[[1.0]]], [np.zeros((1, 0))], [[0.0]], [0.0], [1.0], A_shared=[[1.0]], b_shared=[-1.0])
    res = solve_lq(lq)
    assert not res.converged and res.status == "infeasible"


# -- quadratic players ----------------------------------------------------------------
def test_quadratic_player_best_response_matches_cvxpy():
    rng = np.random.default_rng(3)
    k, n = 3, 5
    B = rng.normal(size=(k, k))
    Q = B @ B.T + np.eye(k)
    C = rng.normal(size=(k, n - k))
    c = rng.normal(size=k) * 4
    A, b = rng.normal(size=(2, k)), np.array([1.0, 0.5])
    A_sh, b_sh = rng.uniform(0.1, 1, size=(1, n)), np.array([2.0])
    p = quadratic_player("p", Q, C, c, A, b, -1.0, 1.0, start=1, n=n, A_shared=A_sh, b_shared=b_sh)
    assert p.convex is True and p.feasible_set.parametric
    for _ in range(4):
        z = rng.uniform(-0.5, 0.5, size=n)
        others = np.concatenate([z[:1], z[4:]])
        v = cp.Variable(k)
        cons = [A @ v <= b, v >= -1, v <= 1, A_sh[:, 1:4] @ v <= b_sh - A_sh[:, [0, 4]] @ others]
        cp.Problem(cp.Minimize(0.5 * cp.quad_form(v, Q) + v @ (C @ others + c)), cons).solve("CLARABEL")
        np.testing.assert_allclose(p.best_response(z), v.value, atol=1e-6)
        zz = z.copy()
        zz[1:4] = 0.3
        np.testing.assert_allclose(p.grad(zz), Q @ zz[1:4] + C @ others + c, rtol=1e-13)


def test_quadratic_player_names_itself_when_its_set_is_empty():
    A_sh, b_sh = np.array([[1.0, 1.0, 1.0]]), np.array([1.0])
    p = quadratic_player("p", np.eye(2), np.zeros((2, 1)), [0.0, 0.0], lower=0.0, upper=1.0,
                         start=0, n=3, A_shared=A_sh, b_shared=b_sh)
    with pytest.raises(gnep.exceptions.InfeasibleError, match=r"player 'p'.*empty"):
        p.best_response(np.array([0.0, 0.0, 2.0]))  # needs v1 + v2 <= -1 with v >= 0


def test_quadratic_player_convexity_flag_and_paths():
    psd = quadratic_player("a", [[1.0, 0.0], [0.0, 0.0]], np.zeros((2, 1)), [0.0, 1.0], lower=0, upper=1, start=0, n=3)
    assert psd.convex is True and psd.best_response is None and psd.cvxpy_cost is not None
    bad = quadratic_player("b", [[-1.0]], [[0.0]], [0.0], lower=0, upper=1, start=0, n=2)
    assert bad.convex is False and bad.best_response is None and bad.cvxpy_cost is None
    # A diagonal Q over a box takes the clip path; it must equal the QP's answer.
    clip = quadratic_player("c", np.diag([1.0, 4.0]), np.zeros((2, 0)), [-3.0, 8.0], lower=-1, upper=1, start=0, n=2)
    np.testing.assert_allclose(clip.best_response(np.zeros(2)), [1.0, -1.0])
    with pytest.raises(InvalidInputError, match="does not fit"):
        quadratic_player("d", [[1.0]], [[0.0]], [0.0], start=2, n=2)


def test_solve_and_verify_use_the_quadratic_path():
    g = harker().game()
    assert gnep.verify(g, [5.0, 9.0]).verdict == "equilibrium"
    assert gnep.verify(g, [5.0, 8.0]).verdict == "not an equilibrium"
    res = gnep.solve(g, [0.0, 10.0], tol=1e-10, maxiter=500)
    assert res.converged
    assert gnep.verify(g, res.z).verdict == "equilibrium"


def test_random_game_gauss_seidel_reaches_the_exact_ve():
    lq = random_lq_game(20, rng=1)
    exact = solve_lq(lq)
    res = gnep.solve(lq.game(), np.zeros(lq.n), tol=1e-10, maxiter=200)
    assert res.converged
    np.testing.assert_allclose(res.z, exact.z, atol=1e-7)  # no coupling row: the NE is unique


# -- enumeration ------------------------------------------------------------------------
def test_harker_enumeration_finds_the_published_equilibria():
    pts = enumerate_equilibria(harker())
    zs = [p.z.tolist() for p in pts]
    # Harker (1991): the VE (5, 9) and the segment (t, 15 - t), t in [9, 10], of non-variational GNEs.
    assert zs == [[5.0, 9.0], [9.0, 6.0], [10.0, 5.0]]
    assert [p.variational for p in pts] == [True, False, False]
    assert all(p.report.verdict == "equilibrium" for p in pts)
    for p in pts:
        check_player_kkt(harker(), p.z, p.multipliers)


def test_enumeration_refuses_large_or_nonconvex_games():
    with pytest.raises(InvalidInputError, match="max_rows"):
        enumerate_equilibria(random_lq_game(10, rng=0))
    bad = LQGame([[[-1.0]]], [np.zeros((1, 0))], [[0.0]], [0.0], [1.0])
    with pytest.raises(InvalidInputError, match="semidefinite"):
        enumerate_equilibria(bad)


def test_lqgame_validation():
    with pytest.raises(InvalidInputError, match="one entry per player"):
        LQGame([[[1.0]]], [], [[0.0]])
    with pytest.raises(InvalidInputError, match="weights"):
        solve_lq(harker(), weights=[1.0, -1.0])


def milp_extreme(lq, k, sign, big_m=1e3):
    """min sign * z_k over the whole GNE set by a big-M MILP on the players' KKT conditions (HiGHS)."""
    from scipy.optimize import Bounds, LinearConstraint, milp

    J, r = jacobian_of(lq)
    G, h = rows_of(lq)
    n, m, N = lq.n, G.shape[0], lq.n_players
    owner = np.repeat(np.arange(N), lq.sizes)
    pairs = [(j, i) for j in range(m) for i in range(N) if np.any(G[j, owner == i] != 0)]
    nv = n + len(pairs) + m  # z, multipliers (row, player), binaries
    stat = np.zeros((n, nv))
    stat[:, :n] = J
    for c, (j, i) in enumerate(pairs):
        stat[owner == i, n + c] = G[j, owner == i]
    cons = [LinearConstraint(stat, -r, -r)]
    feas = np.zeros((m, nv))
    feas[:, :n] = G
    cons.append(LinearConstraint(feas, -np.inf, h))
    # Active row j (delta_j = 1) when a multiplier is positive: h - G z <= M (1 - delta).
    slack = np.zeros((m, nv))
    slack[:, :n] = -G
    slack[:, n + len(pairs):] = big_m * np.eye(m)
    cons.append(LinearConstraint(slack, -np.inf, big_m - h))
    link = np.zeros((len(pairs), nv))
    for c, (j, _) in enumerate(pairs):
        link[c, n + c] = 1.0
        link[c, n + len(pairs) + j] = -big_m
    cons.append(LinearConstraint(link, -np.inf, 0.0))
    cost = np.zeros(nv)
    cost[k] = sign
    lb = np.concatenate([np.full(n, -np.inf), np.zeros(len(pairs) + m)])
    ub = np.concatenate([np.full(n, np.inf), np.full(len(pairs), big_m), np.ones(m)])
    integrality = np.concatenate([np.zeros(n + len(pairs)), np.ones(m)])
    res = milp(cost, constraints=cons, integrality=integrality, bounds=Bounds(lb, ub))
    assert res.status == 0, res.message
    # No needed multiplier comes near big_m here: |F| <= 2 * 2 + 0.8 * 2 + 6 and row
    # coefficients >= 0.3 bound them by about 40 (larger values only appear where several
    # active rows make the multipliers non-unique, and smaller ones then exist too).
    return sign * res.fun


@settings(max_examples=12)
@given(st.integers(0, 2**31 - 1))
def test_enumeration_extremes_match_a_milp_over_the_gne_set(seed):
    # The GNE set is the union of the enumerated pieces, and each piece contributes its
    # extreme points in every coordinate direction: so min/max of each z_k over the listed
    # points must equal the MILP's min/max over the whole GNE set.
    rng = np.random.default_rng(seed)
    lq = LQGame([[[rng.uniform(0.5, 2)]], [[rng.uniform(0.5, 2)]]],
                [[[rng.normal(scale=0.8)]], [[rng.normal(scale=0.8)]]],
                [[rng.normal(scale=2)], [rng.normal(scale=2)]], [-2, -2], [2, 2],
                A_shared=[rng.uniform(0.3, 1.0, size=2)], b_shared=[rng.uniform(-0.5, 1.0)])
    pts = enumerate_equilibria(lq, verify=False)
    assert pts
    Z = np.array([p.z for p in pts])
    for k in range(lq.n):
        # HiGHS's feasibility tolerance times big_m allows about 1e-6 on the MILP's side.
        assert milp_extreme(lq, k, 1.0) == pytest.approx(Z[:, k].min(), abs=1e-5)
        assert milp_extreme(lq, k, -1.0) == pytest.approx(Z[:, k].max(), abs=1e-5)
