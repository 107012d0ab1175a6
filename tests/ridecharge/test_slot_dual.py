"""The RSP block's merit bounded by assignment duals (ridecharge.slot.dual) vs the exact QP.

Ground truth: the projection QP of the block solved by Clarabel
(``slot_merit(rsp_dual=False)``) or by cvxpy, and the assignment LP solved
by HiGHS (``scipy.optimize.linprog``).
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import linprog

from ridecharge.city import city_scenario
from ridecharge.slot import random_slot_instance, slot_merit, slot_vector, solve_slot
from ridecharge.slot.certificates import _pseudo_gradient
from ridecharge.slot.dual import assignment_potentials, rsp_merit_bound
from ridecharge.slot.vector import _slot_blocks


def _pairs(inst):
    p = inst.n_rides
    r_ev, r_req = inst.ride_pairs
    c_ev, c_req = inst.charge_pairs
    return np.concatenate([r_ev, c_ev]), np.concatenate([r_req, c_req + p])


def _point(inst, res):
    p = inst.n_rides
    return np.concatenate([res.ride_ev, res.charge_ev]), res.y[:, :p], res.y[:, p:]


def _rsp_block(inst, request_ev, y_ride, y_charge, incentives=True):
    blocks = _slot_blocks(inst, incentives, True)
    z = slot_vector(inst, request_ev, y_ride, y_charge, incentives=incentives)
    F = _pseudo_gradient(inst, z, blocks)
    return z[blocks["x"]], F[blocks["x"]]


def _solved(seed, **kw):
    inst = random_slot_instance(seed, **kw)
    return inst, solve_slot(inst, certificate="ni")


@pytest.mark.parametrize("seed", range(8))
def test_dual_bound_agrees_with_the_exact_projection_at_equilibria(seed) -> None:
    inst, res = _solved(seed, n_evs=40, n_rides=12, n_charges=8)
    point = _point(inst, res)
    fast = slot_merit(inst, *point)
    exact = slot_merit(inst, *point, rsp_dual=False)
    assert fast.bounded == ("rsp",) and exact.bounded == ()
    assert fast.zero == exact.zero
    # the bound is >= the exact merit (up to the QP's accuracy) and within tolerance
    assert fast.values["rsp"] >= exact.values["rsp"] - 1e-9 * max(1.0, exact.tols["rsp"] * 1e8)
    assert 0.0 <= fast.values["rsp"] <= fast.tols["rsp"]
    # the conservative scale never loosens the tolerance
    assert fast.tols["rsp"] <= exact.tols["rsp"] * (1 + 1e-12)
    for block in ("evs", "puc"):
        assert fast.values[block] == exact.values[block]
        assert fast.tols[block] == exact.tols[block]


def test_potentials_are_the_lp_duals() -> None:
    """Complementary slackness holds and sum(lambda) + sum(mu) is HiGHS's LP optimum."""
    inst, res = _solved(3, n_evs=30, n_rides=10, n_charges=6)
    x, F = _rsp_block(inst, *_point(inst, res))
    evs, req = _pairs(inst)
    m, n = inst.n_evs, inst.n_rides + inst.n_charges
    lam, mu, sweeps, settled = assignment_potentials(evs, req, F, x, m, n)
    assert settled and sweeps >= 1
    slack = lam[evs] + mu[req] + F
    scale = np.abs(F).max()
    assert slack.min() >= -1e-12 * scale
    np.testing.assert_allclose(slack[x == 1], 0.0, atol=1e-12 * scale)
    rows = np.bincount(evs, weights=x, minlength=m)
    cols = np.bincount(req, weights=x, minlength=n)
    assert np.all(lam[rows == 0] == 0) and np.all(mu[cols == 0] == 0)
    # LP: min <F, x> s.t. row and column sums <= 1, x >= 0 (HiGHS)
    k = evs.size
    A = np.zeros((m + n, k))
    A[evs, np.arange(k)] = 1.0
    A[m + req, np.arange(k)] = 1.0
    lp = linprog(F, A_ub=A, b_ub=np.ones(m + n), bounds=(0, None), method="highs")
    assert lp.status == 0
    assert lam.sum() + mu.sum() == pytest.approx(-lp.fun, rel=1e-12)
    assert rsp_merit_bound(evs, req, F, x, lam, mu) <= 1e-12 * scale


def test_a_non_optimal_assignment_falls_back_to_the_exact_projection() -> None:
    """Unserving a ride that a free EV could take is not an equilibrium: never bounded."""
    inst, res = _solved(5, n_evs=40, n_rides=12, n_charges=8)
    request_ev, y_ride, y_charge = _point(inst, res)
    served = np.flatnonzero(request_ev[: inst.n_rides] >= 0)
    worse = request_ev.copy()
    worse[served[0]] = -1
    x, F = _rsp_block(inst, worse, y_ride, y_charge)
    evs, req = _pairs(inst)
    lam, mu, _, _ = assignment_potentials(evs, req, F, x, inst.n_evs,
                                          inst.n_rides + inst.n_charges)
    fast = slot_merit(inst, worse, y_ride, y_charge)
    exact = slot_merit(inst, worse, y_ride, y_charge, rsp_dual=False)
    assert fast.bounded == ()
    assert fast.values == exact.values and fast.tols == exact.tols
    assert not fast.zero and exact.values["rsp"] > exact.tols["rsp"]
    # whatever the potentials, the bound stays above the exact merit
    assert rsp_merit_bound(evs, req, F, x, lam, mu) >= exact.values["rsp"] * (1 - 1e-6)


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 10_000), spread=st.floats(0.0, 50.0), share=st.floats(0.0, 1.0))
def test_the_bound_holds_for_any_multipliers_and_points(seed, spread, share) -> None:
    """Weak duality: U(lambda, mu) >= the exact block merit for any lambda, mu >= 0 and x in X."""
    inst, res = _solved(seed % 97, n_evs=12, n_rides=5, n_charges=3)
    request_ev, y_ride, y_charge = _point(inst, res)
    rng = np.random.default_rng(seed)
    x, F = _rsp_block(inst, request_ev, y_ride, y_charge)
    evs, req = _pairs(inst)
    m, n = inst.n_evs, inst.n_rides + inst.n_charges
    # a fractional point of X: a mix of x and a scaled random point
    frac = rng.random(x.size)
    rows = np.bincount(evs, weights=frac, minlength=m)
    cols = np.bincount(req, weights=frac, minlength=n)
    frac /= np.maximum(1.0, np.maximum(rows[evs], cols[req]))
    xs = (1 - share) * x + share * frac
    z = slot_vector(inst, request_ev, y_ride, y_charge)
    blocks = _slot_blocks(inst, True, True)
    z[blocks["x"]] = xs
    exact = slot_merit(inst, z=z, rsp_dual=False, solver="cvxpy")
    base = -F.mean()
    lam = np.maximum(base / 2 + spread * rng.standard_normal(m), 0.0)
    mu = np.maximum(base / 2 + spread * rng.standard_normal(n), 0.0)
    Fz = _pseudo_gradient(inst, z, blocks)[blocks["x"]]
    bound = rsp_merit_bound(evs, req, Fz, xs, lam, mu)
    assert bound >= exact.values["rsp"] - 1e-7 * max(1.0, abs(exact.values["rsp"]))


def test_negative_multipliers_are_refused() -> None:
    with pytest.raises(ValueError, match=">= 0"):
        rsp_merit_bound(np.zeros(1, int), np.zeros(1, int), np.ones(1), np.zeros(1),
                        np.array([-1.0]), np.zeros(1))


def test_fractional_points_are_not_given_potentials() -> None:
    assert assignment_potentials(np.array([0, 1]), np.array([0, 0]), np.array([-3.0, -2.0]),
                                 np.array([0.5, 0.5]), 2, 1) is None
    # two assigned pairs on one request
    assert assignment_potentials(np.array([0, 1]), np.array([0, 0]), np.array([-3.0, -2.0]),
                                 np.array([1.0, 1.0]), 2, 1) is None


def test_city_slots_bounded_and_exact_agree() -> None:
    """Real slots of the reference city (1 000 EVs, case 1, 20 minutes at 17:00)."""
    problem = city_scenario(n_evs=1000, case="case1", start_minute=1020, end_minute=1040)
    seen = []
    sim = problem.simulation()
    sim.on_slot = lambda minute, instance, result: seen.append((instance, result))
    sim.run()
    assert len(seen) == 20
    bounded = 0
    for inst, res in seen:
        point = _point(inst, res)
        fast = slot_merit(inst, *point)
        exact = slot_merit(inst, *point, rsp_dual=False)
        assert fast.zero == exact.zero
        assert fast.tols["rsp"] <= exact.tols["rsp"] * (1 + 1e-12)
        bounded += fast.bounded == ("rsp",)
        x, F = _rsp_block(inst, *point)
        evs, req = _pairs(inst)
        lam, mu, _, _ = assignment_potentials(evs, req, F, x, inst.n_evs,
                                              inst.n_rides + inst.n_charges)
        bound = rsp_merit_bound(evs, req, F, x, lam, mu)
        assert fast.values["rsp"] == bound
    assert bounded == 20


def test_a_barely_non_optimal_assignment_is_not_certified() -> None:
    """A free EV made better than the assigned one by a small incentive: merit just above tol."""
    for seed in range(40):
        inst, res = _solved(seed, n_evs=40, n_rides=12, n_charges=0)
        request_ev, y_ride, y_charge = _point(inst, res)
        busy = set(request_ev[request_ev >= 0].tolist())
        found = None
        for j in np.flatnonzero(request_ev[: inst.n_rides] >= 0):
            i = request_ev[j]
            free = [k for k in np.flatnonzero(inst.ride_feasible[:, j]) if k not in busy]
            if free:
                found = (j, i, free[0])
                break
        if found is not None:
            break
    assert found is not None
    j, i, k = found
    exact_zero = slot_merit(inst, request_ev, y_ride, y_charge)
    assert exact_zero.zero
    tol = exact_zero.tols["rsp"]
    hit = None
    for delta in np.geomspace(1e-6, 1.0, 61):
        y = y_ride.copy()
        # EV k's effective cost c - y drops below EV i's by delta
        y[k, j] = y[i, j] + inst.ride_cost[k, j] - inst.ride_cost[i, j] + delta
        exact = slot_merit(inst, request_ev, y, y_charge, rsp_dual=False)
        if 5 * exact.tols["rsp"] < exact.values["rsp"] < 500 * exact.tols["rsp"]:
            hit = (y, exact)
            break
    assert hit is not None, tol
    y, exact = hit
    fast = slot_merit(inst, request_ev, y, y_charge)
    assert fast.bounded == ()
    assert not fast.zero and not exact.zero
    assert fast.values["rsp"] == exact.values["rsp"]
    # a smaller advantage delta: merit delta^2 / 4 (mass delta / 2 moves to EV k), within
    # tolerance; the potentials give the bound delta^2 / 2, reported as the block's value
    delta = 1e-3
    y = y_ride.copy()
    y[k, j] = y[i, j] + inst.ride_cost[k, j] - inst.ride_cost[i, j] + delta
    exact = slot_merit(inst, request_ev, y, y_charge, rsp_dual=False)
    fast = slot_merit(inst, request_ev, y, y_charge)
    assert fast.bounded == ("rsp",)
    assert exact.values["rsp"] == pytest.approx(delta**2 / 4, rel=1e-2)  # QP accuracy ~1e-9
    assert fast.values["rsp"] == pytest.approx(delta**2 / 2, rel=1e-6)
    assert fast.values["rsp"] <= fast.tols["rsp"]


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 10_000), spread=st.floats(0.0, 5.0))
def test_the_bound_is_the_lagrangian_maximized_over_w(seed, spread) -> None:
    """U equals max_{w >= 0} of the Lagrangian, written out without the rewriting."""
    inst, res = _solved(seed % 97, n_evs=12, n_rides=5, n_charges=3)
    x, F = _rsp_block(inst, *_point(inst, res))
    evs, req = _pairs(inst)
    m, n = inst.n_evs, inst.n_rides + inst.n_charges
    rng = np.random.default_rng(seed)
    base = -F.mean() / 2
    lam = np.maximum(base + spread * rng.standard_normal(m), 0.0)
    mu = np.maximum(base + spread * rng.standard_normal(n), 0.0)
    a = lam[evs] + mu[req]
    w = np.maximum(x - F - a, 0.0)  # the maximizer of each pair's concave term
    lagrangian = (F * (x - w) - 0.5 * (x - w) ** 2 - a * w).sum() + lam.sum() + mu.sum()
    bound = rsp_merit_bound(evs, req, F, x, lam, mu)
    assert bound == pytest.approx(lagrangian, rel=1e-9, abs=1e-9 * np.abs(F).max())


def test_slot_merit_reports_the_bound_of_the_potentials() -> None:
    inst, res = _solved(2, n_evs=30, n_rides=10, n_charges=6)
    point = _point(inst, res)
    x, F = _rsp_block(inst, *point)
    evs, req = _pairs(inst)
    lam, mu, _, _ = assignment_potentials(evs, req, F, x, inst.n_evs,
                                          inst.n_rides + inst.n_charges)
    # a point whose bound is not exactly 0: shift the multipliers up a little
    fast = slot_merit(inst, *point)
    assert fast.values["rsp"] == rsp_merit_bound(evs, req, F, x, lam, mu)
    assert rsp_merit_bound(evs, req, F, x, lam + 1e-3, mu) > fast.values["rsp"]


@pytest.mark.parametrize("seed", range(5))
def test_slot_vector_from_the_request_vector_equals_the_dense_matrix(seed) -> None:
    """The merit's stacked point (built from request_ev) equals the (m, p + q) 0/1 matrix's."""
    from gnep.exceptions import InvalidInputError
    from ridecharge.assignment import assignment_matrix

    inst, res = _solved(seed, n_evs=25, n_rides=8, n_charges=5)
    request_ev, y_ride, y_charge = _point(inst, res)
    z = slot_vector(inst, request_ev, y_ride, y_charge)
    x = assignment_matrix(request_ev, inst.n_evs)
    rr, rj = inst.ride_pairs
    cr, cj = inst.charge_pairs
    p = inst.n_rides
    expected = np.concatenate([x[rr, rj], x[cr, cj + p], y_ride[rr, rj], y_charge[cr, cj]])
    np.testing.assert_array_equal(z, expected)
    # an infeasible pair is refused on both paths
    j = int(np.flatnonzero(~inst.ride_feasible.all(axis=0))[0])
    bad = request_ev.copy()
    bad[j] = int(np.flatnonzero(~inst.ride_feasible[:, j])[0])
    with pytest.raises(InvalidInputError, match="infeasible"):
        slot_vector(inst, bad, y_ride, y_charge)
