"""Best responses and the iteration of the competing-operators slot.

Ground truth: :func:`ridecharge.slot.solve_slot` (K = 1), a two-stage MILP
with HiGHS (serve the most requests, then the least cost: no big-M), and
hand-made instances.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import Bounds, LinearConstraint, milp

from gnep.exceptions import InfeasibleError, InvalidInputError
from ridecharge.compete import (
    CompeteInstance,
    joint_violation,
    operator_best_response,
    random_compete_instance,
)
from ridecharge.compete.algorithm import _iterate
from ridecharge.slot import SlotInstance, random_slot_instance, solve_slot


def _random(seed: int, *, k_max: int = 3, loss_range: tuple[float, float] = (-3.0, 1.0),
            free: object = "random") -> CompeteInstance:
    rng = np.random.default_rng(seed)
    return random_compete_instance(
        rng, n_operators=int(rng.integers(1, k_max + 1)), n_evs=int(rng.integers(1, 9)),
        n_rides=int(rng.integers(0, 4)), n_charges=int(rng.integers(0, 6)),
        n_stations=int(rng.integers(1, 3)), ride_density=0.5, charge_density=0.6,
        free_chargers=free, loss_range=loss_range)


def _charges(inst: CompeteInstance, request_evs: list[np.ndarray]) -> list[np.ndarray]:
    return [x[op.n_rides:] for x, op in zip(request_evs, inst.operators, strict=True)]


# -- K = 1 reproduces the single-operator game ------------------------------------------
@settings(max_examples=60)
@given(st.integers(0, 10**6), st.sampled_from(["gauss-seidel", "jacobi"]))
def test_one_operator_unlimited_is_the_slot_game(seed: int, method: str) -> None:
    rng = np.random.default_rng(seed)
    inst = random_slot_instance(rng, n_evs=int(rng.integers(1, 40)),
                                n_rides=int(rng.integers(0, 8)),
                                n_charges=int(rng.integers(0, 8)), loss_range=(-2.0, 2.0))
    ref = solve_slot(inst, method=method, certificate="none")
    run = _iterate(CompeteInstance((inst,)), method, 50, 1e-9, True, None)
    assert np.array_equal(run.request_evs[0], np.concatenate([ref.ride_ev, ref.charge_ev]))
    assert np.array_equal(np.hstack([run.y_rides[0], run.y_charges[0]]), ref.y)
    assert (run.status, run.nit, run.cycle_length) == (ref.status, ref.nit, ref.cycle_length)


# -- the operator's best response against a two-stage MILP ------------------------------
def _milp_best(inst: CompeteInstance, k: int, y_ride: np.ndarray, y_charge: np.ndarray,
               charge_evs: list[np.ndarray]) -> tuple[int, float]:
    """Most requests served, then least ``sum (c - y) x``, by HiGHS MILP (no big-M)."""
    op = inst.operators[k]
    p = op.n_rides
    taken = np.zeros(op.n_charges, dtype=bool)
    used = np.zeros(inst.n_stations)
    for ell, ce in enumerate(charge_evs):
        if ell != k:
            taken |= ce >= 0
            used += np.bincount(inst.charge_station[ce >= 0], minlength=inst.n_stations)
    feas = op.feasible.copy()
    feas[:, p:] &= ~taken[None, :]
    ev, req = np.nonzero(feas)
    n = ev.size
    if n == 0:
        return 0, 0.0
    cost = op.cost[ev, req] - np.hstack([y_ride, y_charge])[ev, req]
    rows = [sp.csr_array((np.ones(n), (ev, np.arange(n))), shape=(op.n_evs, n)),
            sp.csr_array((np.ones(n), (req, np.arange(n))), shape=(feas.shape[1], n))]
    ub = [np.ones(op.n_evs), np.ones(feas.shape[1])]
    charge = req >= p
    finite = np.flatnonzero(np.isfinite(inst.free_chargers))
    st_of = np.full(n, -1)
    st_of[charge] = inst.charge_station[req[charge] - p]
    for s in finite:
        rows.append(sp.csr_array((st_of == s).astype(float)[None, :]))
        ub.append(np.array([inst.free_chargers[s] - used[s]]))
    A = sp.vstack(rows)
    cons = LinearConstraint(A, -np.inf, np.concatenate(ub))
    first = milp(-np.ones(n), constraints=[cons], integrality=np.ones(n), bounds=Bounds(0, 1))
    assert first.status == 0
    served = round(-first.fun)
    count = LinearConstraint(np.ones((1, n)), served, served)
    second = milp(cost, constraints=[cons, count], integrality=np.ones(n), bounds=Bounds(0, 1))
    assert second.status == 0
    return served, float(second.fun)


@settings(max_examples=60)
@given(st.integers(0, 10**6))
def test_best_response_is_the_lexicographic_optimum_within_capacity(seed: int) -> None:
    inst = _random(seed)
    run = _iterate(inst, "gauss-seidel", 1, 1e-9, True, None)
    charge_evs = _charges(inst, run.request_evs)
    for k, op in enumerate(inst.operators):
        x = operator_best_response(inst, k, run.y_rides[k], run.y_charges[k], charge_evs)
        served = np.flatnonzero(x >= 0)
        assert op.feasible[x[served], served].all()
        assert np.unique(x[served]).size == served.size  # an EV at most once
        others = [ce for ell, ce in enumerate(charge_evs) if ell != k]
        violation = joint_violation(inst, [*others, x[op.n_rides:]])
        assert violation == (0, 0)
        y = np.hstack([run.y_rides[k], run.y_charges[k]])
        own_cost = float((op.cost - y)[x[served], served].sum())
        n_best, cost_best = _milp_best(inst, k, run.y_rides[k], run.y_charges[k], charge_evs)
        assert served.size == n_best
        assert own_cost == pytest.approx(cost_best, abs=1e-9)


def _hand(free: float | None, ride_cost: float = 5.0) -> CompeteInstance:
    """Two operators, one EV each, two charge requests at station 0 (cost 0 and 1)."""
    def op(cost_row: list[float]) -> SlotInstance:
        return SlotInstance(
            ride_cost=np.array([[ride_cost]]), charge_cost=np.array([cost_row]),
            ride_feasible=np.array([[True]]), charge_feasible=np.array([[True, True]]),
            ride_fixed_incentive=np.zeros((1, 1)), charge_station=np.array([0, 0]),
            loss_target=np.array([0.0]), rho_min=np.array([-1.0]), rho_max=np.array([1.0]))
    return CompeteInstance((op([0.0, 1.0]), op([0.0, 1.0])),
                           None if free is None else np.array([free]))


def test_capacity_rule_at_the_boundary() -> None:
    # the second operator is left exactly free - used chargers: 1 charger, 0 left, 2 left
    for free, expect in ((1.0, -1), (2.0, 0), (0.0, -1)):
        inst = _hand(free, ride_cost=9.0)
        x0 = operator_best_response(inst, 0, None, None, [None, None])
        if free == 0.0:
            assert (x0[1:] == -1).all()
            continue
        assert x0[1] == 0  # the cheaper request
        x1 = operator_best_response(inst, 1, None, None, [x0[1:], None])
        assert x1[2] == expect  # the request left, if a charger is left
        assert x1[1] == -1  # never the request the other serves


def test_blockers_leave_the_cheapest_requests() -> None:
    # one operator, 3 EVs, 3 requests at one station with 2 free chargers
    op = SlotInstance(
        ride_cost=np.zeros((3, 0)), charge_cost=np.array([[2.0, 0.0, 1.0]] * 3),
        ride_feasible=np.zeros((3, 0), bool), charge_feasible=np.ones((3, 3), bool),
        ride_fixed_incentive=np.zeros((3, 0)), charge_station=np.zeros(3, dtype=int),
        loss_target=np.zeros(1), rho_min=-np.ones(1), rho_max=np.ones(1))
    x = operator_best_response(CompeteInstance((op,), np.array([2.0])), 0, None, None, [None])
    assert sorted(np.flatnonzero(x >= 0).tolist()) == [1, 2]


def test_order_decides_who_gets_the_last_charger() -> None:
    inst = _hand(1.0, ride_cost=9.0)
    first = _iterate(inst, "gauss-seidel", 50, 1e-9, False, None)
    second = _iterate(inst, "gauss-seidel", 50, 1e-9, False, [1, 0])
    assert (first.request_evs[0][1:] >= 0).sum() == 1 and (first.request_evs[1][1:] >= 0).sum() == 0
    assert (second.request_evs[1][1:] >= 0).sum() == 1 and (second.request_evs[0][1:] >= 0).sum() == 0


def test_deterministic() -> None:
    inst = _random(7, k_max=3)
    a = _iterate(inst, "gauss-seidel", 50, 1e-9, True, None)
    b = _iterate(inst, "gauss-seidel", 50, 1e-9, True, None)
    assert all(np.array_equal(u, v) for u, v in zip(a.request_evs, b.request_evs, strict=True))


def test_infeasible_others_raise() -> None:
    inst = _hand(1.0)
    with pytest.raises(InfeasibleError, match="free chargers"):
        operator_best_response(inst, 1, None, None, [np.array([0, 0]), None])


def test_bad_order() -> None:
    with pytest.raises(InvalidInputError, match="order"):
        _iterate(_hand(1.0), "gauss-seidel", 5, 1e-9, True, [0, 0])


@settings(max_examples=60)
@given(st.integers(0, 10**6), st.sampled_from(["gauss-seidel", "jacobi"]))
def test_gauss_seidel_never_violates_capacity(seed: int, method: str) -> None:
    inst = _random(seed)
    run = _iterate(inst, method, 30, 1e-9, True, None)
    if method == "gauss-seidel":
        assert joint_violation(inst, _charges(inst, run.request_evs)) == (0, 0)
    else:  # Jacobi's last point is feasible unless it reports the conflict
        assert (joint_violation(inst, _charges(inst, run.request_evs)) != (0, 0)) == (
            run.status == "conflict")


@settings(max_examples=40)
@given(st.integers(0, 10**6))
def test_puc_responds_to_all_operators_pairs_together(seed: int) -> None:
    from ridecharge.assignment import assignment_matrix
    from ridecharge.compete import combined_puc_response
    from ridecharge.incentives import puc_best_response

    inst = _random(seed, loss_range=(-3.0, 3.0), free=None)
    run = _iterate(inst, "gauss-seidel", 1, 1e-9, True, None)
    charges = _charges(inst, run.request_evs)
    got = combined_puc_response(inst, charges)
    # the single-utility response on the operators' EVs stacked as one fleet
    stacked = np.vstack([assignment_matrix(ce, op.n_evs)
                         for ce, op in zip(charges, inst.operators, strict=True)])
    first = inst.operators[0]
    ref = puc_best_response(stacked, inst.charge_station, first.loss_target, first.rho_min,
                            first.rho_max, *first.charge_bounds)
    assert np.allclose(np.vstack(got), ref, rtol=0, atol=1e-12)


def test_puc_shares_a_station_total_between_operators() -> None:
    from ridecharge.compete import combined_puc_response

    def op() -> SlotInstance:
        return SlotInstance(
            ride_cost=np.zeros((1, 0)), charge_cost=np.zeros((1, 2)),
            ride_feasible=np.zeros((1, 0), bool), charge_feasible=np.ones((1, 2), bool),
            ride_fixed_incentive=np.zeros((1, 0)), charge_station=np.array([0, 0]),
            loss_target=np.array([3.0]), rho_min=np.array([-10.0]), rho_max=np.array([10.0]))
    inst = CompeteInstance((op(), op()))
    y = combined_puc_response(inst, [np.array([0, -1]), np.array([-1, 0])])
    # by hand: k_s = 2 pairs, rho* = clip(3, max(-10, -2), min(10, 2)) = 2, one each
    assert y[0][0, 0] == 1.0 and y[1][0, 1] == 1.0
