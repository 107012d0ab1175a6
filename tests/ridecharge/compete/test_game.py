"""The gnep objects of the competing-operators slot, prices and the variational equilibrium.

Ground truth: :func:`gnep.solve` on :func:`compete_game` (the generic
solver), brute-force enumeration of integral joint assignments, and the
operators' best responses at one charger more / fewer (finite differences
of the optimal value bracket every LP dual).
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import gnep
from ridecharge.compete import (
    CompeteInstance,
    compete_game,
    compete_unstack,
    compete_vector,
    joint_violation,
    operator_best_response,
    operator_cost,
    operator_prices,
    operators_game,
    random_compete_instance,
    variational_point,
)
from ridecharge.compete.algorithm import _iterate
from ridecharge.slot import SlotInstance
from ridecharge.slot.instance import _kernel


def _random(seed: int, k_max: int = 3) -> CompeteInstance:
    rng = np.random.default_rng(seed)
    return random_compete_instance(
        rng, n_operators=int(rng.integers(1, k_max + 1)), n_evs=int(rng.integers(1, 8)),
        n_rides=int(rng.integers(0, 3)), n_charges=int(rng.integers(1, 5)),
        n_stations=int(rng.integers(1, 3)), ride_density=0.5, charge_density=0.7,
        loss_range=(-3.0, 1.0))


def _start(inst: CompeteInstance) -> np.ndarray:
    y_r = [op.ride_best_incentive for op in inst.operators]
    y_c = [_kernel(op).rest_matrix for op in inst.operators]
    xs: list[np.ndarray | None] = [None] * inst.n_operators
    for k in range(inst.n_operators):
        xs[k] = operator_best_response(
            inst, k, y_r[k], y_c[k],
            [None if a is None else a[op.n_rides:] for a, op in zip(xs, inst.operators,
                                                                    strict=True)])
    return compete_vector(inst, [a for a in xs if a is not None], y_r, y_c)


@settings(max_examples=25)
@given(st.integers(0, 10**6), st.sampled_from(["gauss-seidel", "jacobi"]))
def test_gnep_solve_reproduces_the_fast_path(seed: int, method: str) -> None:
    inst = _random(seed)
    if not any(_kernel(op).any_pair for op in inst.operators):
        return
    game = compete_game(inst)
    fast = _iterate(inst, method, 30, 1e-9, True, None)
    names = game.names
    order = None
    if method == "gauss-seidel":
        order = ([i for i, n in enumerate(names) if n == "puc"]
                 + [i for i, n in enumerate(names) if n.startswith("evs")]
                 + [i for i, n in enumerate(names) if n.startswith("rsp")])
    res = gnep.solve(game, _start(inst), method, tol=1e-9, maxiter=30, order=order,
                     keep_history=True)
    if fast.status == "conflict":
        # the generic solver has no notion of the conflict: the same infeasible iterate,
        # then a best response over an empty set
        assert res.status == "failed"
        z = compete_vector(inst, fast.request_evs, fast.y_rides, fast.y_charges)
        assert np.array_equal(res.history[fast.nit], z)
        return
    assert res.status == fast.status
    assert res.nit == fast.nit
    assert np.array_equal(res.z, compete_vector(inst, fast.request_evs, fast.y_rides,
                                                fast.y_charges))


def test_vector_round_trip() -> None:
    inst = _random(11)
    run = _iterate(inst, "gauss-seidel", 30, 1e-9, True, None)
    z = compete_vector(inst, run.request_evs, run.y_rides, run.y_charges)
    xs, yr, yc = compete_unstack(inst, z)
    for k, op in enumerate(inst.operators):
        served = np.flatnonzero(run.request_evs[k] >= 0)
        assert xs[k].sum() == served.size
        assert (xs[k][run.request_evs[k][served], served] == 1).all()
        assert np.array_equal(yr[k][op.ride_feasible], run.y_rides[k][op.ride_feasible])
        assert np.array_equal(yc[k][op.charge_feasible], run.y_charges[k][op.charge_feasible])


def _enumerate(inst: CompeteInstance, cost: list[np.ndarray]) -> float:
    """Least potential over every integral joint assignment in X (brute force)."""
    per_op = []
    for op in inst.operators:
        n_req = op.n_rides + op.n_charges
        options = []
        for choice in itertools.product(*[[-1, *np.flatnonzero(op.feasible[i]).tolist()]
                                          for i in range(op.n_evs)]):
            used = [c for c in choice if c >= 0]
            if len(used) != len(set(used)):
                continue
            request_ev = np.full(n_req, -1)
            for i, c in enumerate(choice):
                if c >= 0:
                    request_ev[c] = i
            options.append(request_ev)
        per_op.append(options)
    best = np.inf
    for combo in itertools.product(*per_op):
        charges = [x[op.n_rides:] for x, op in zip(combo, inst.operators, strict=True)]
        if joint_violation(inst, charges) != (0, 0):
            continue
        value = 0.0
        for k, x in enumerate(combo):
            served = np.flatnonzero(x >= 0)
            value += float(cost[k][x[served], served].sum())
        best = min(best, value)
    return best


@settings(max_examples=25)
@given(st.integers(0, 10**6))
def test_variational_point_is_the_enumerated_optimum(seed: int) -> None:
    rng = np.random.default_rng(seed)
    inst = random_compete_instance(rng, n_operators=2, n_evs=int(rng.integers(1, 4)),
                                   n_rides=1, n_charges=int(rng.integers(1, 4)), n_stations=2,
                                   ride_density=0.5, charge_density=0.7)
    run = _iterate(inst, "gauss-seidel", 30, 1e-9, True, None)
    cost = [inst.bases[k] - np.hstack([run.y_rides[k], run.y_charges[k]]) * inst.operators[
        k].feasible for k in range(2)]
    ve_evs, ve = variational_point(inst, run.y_rides, run.y_charges)
    assert ve.integral
    assert joint_violation(inst, [x[op.n_rides:] for x, op in zip(ve_evs, inst.operators,
                                                                   strict=True)]) == (0, 0)
    assert ve.value == pytest.approx(_enumerate(inst, cost), abs=1e-9)
    assert (ve.station_price >= -1e-9).all()


@settings(max_examples=25)
@given(st.integers(0, 10**6))
def test_verify_agrees_with_the_fast_gains_and_the_joint_lp(seed: int) -> None:
    inst = _random(seed)
    if not any(_kernel(op).any_pair for op in inst.operators):
        return
    run = _iterate(inst, "gauss-seidel", 30, 1e-9, True, None)
    z = compete_vector(inst, run.request_evs, run.y_rides, run.y_charges)
    sub = operators_game(inst, run.y_rides, run.y_charges)
    rep = gnep.verify(sub, z[: sub.n], 1e-6, merit=False)
    charges = [x[op.n_rides:] for x, op in zip(run.request_evs, inst.operators, strict=True)]
    gains = []
    for k, name in enumerate(inst.names):
        br = operator_best_response(inst, k, run.y_rides[k], run.y_charges[k], charges)
        gain = (operator_cost(inst, k, run.request_evs[k], run.y_rides[k], run.y_charges[k])
                - operator_cost(inst, k, br, run.y_rides[k], run.y_charges[k]))
        gains.append(gain)
        if f"rsp:{name}" in sub.names:
            line = rep.players[sub.index(f"rsp:{name}")]
            assert line.deviation_gain == pytest.approx(max(gain, 0.0), abs=1e-9)
    assert (rep.verdict == "equilibrium") == all(g <= 1e-9 for g in gains)
    potential = sum(operator_cost(inst, k, run.request_evs[k], run.y_rides[k], run.y_charges[k])
                    for k in range(inst.n_operators))
    _, ve = variational_point(inst, run.y_rides, run.y_charges)
    assert ve.value <= potential + 1e-9
    if rep.verdict == "equilibrium":
        assert (rep.variational == "yes") == (abs(potential - ve.value) <= 1e-9)
    full = gnep.verify(compete_game(inst), z, 1e-6, merit=False)
    assert full.variational == "not applicable"


def _value(inst: CompeteInstance, k: int, s: int, delta: float, run: object) -> float | None:
    free = inst.free_chargers.copy()
    free[s] += delta
    if free[s] < 0:
        return None
    moved = CompeteInstance(inst.operators, free, inst.names)
    charges = [x[op.n_rides:] for x, op in zip(run.request_evs, inst.operators, strict=True)]
    try:
        br = operator_best_response(moved, k, run.y_rides[k], run.y_charges[k], charges)
    except gnep.exceptions.InfeasibleError:
        return None
    return operator_cost(moved, k, br, run.y_rides[k], run.y_charges[k])


@settings(max_examples=30)
@given(st.integers(0, 10**6))
def test_prices_lie_between_one_charger_more_and_one_fewer(seed: int) -> None:
    inst = _random(seed)
    run = _iterate(inst, "gauss-seidel", 30, 1e-9, True, None)
    lps = operator_prices(inst, run.request_evs, run.y_rides, run.y_charges)
    for k in range(inst.n_operators):
        for s in range(inst.n_stations):
            now = _value(inst, k, s, 0.0, run)
            more = _value(inst, k, s, 1.0, run)
            fewer = _value(inst, k, s, -1.0, run)
            price = lps[k].station_price[s]
            assert now is not None and more is not None
            assert lps[k].value == pytest.approx(now, abs=1e-9)
            assert price >= now - more - 1e-9
            if fewer is not None:
                assert price <= fewer - now + 1e-9


def test_price_of_a_charger_taken_by_the_other_operator() -> None:
    def op(d: float) -> SlotInstance:
        return SlotInstance(
            ride_cost=np.zeros((1, 0)), charge_cost=np.array([[d, d]]),
            ride_feasible=np.zeros((1, 0), bool), charge_feasible=np.ones((1, 2), bool),
            ride_fixed_incentive=np.zeros((1, 0)), charge_station=np.array([0, 0]),
            loss_target=np.zeros(1), rho_min=-np.ones(1), rho_max=np.ones(1))
    inst = CompeteInstance((op(0.0), op(1.0)), np.array([1.0]))
    run = _iterate(inst, "gauss-seidel", 30, 1e-9, False, None)
    assert (run.request_evs[0] >= 0).sum() == 1 and (run.request_evs[1] >= 0).sum() == 0
    lps = operator_prices(inst, run.request_evs, run.y_rides, run.y_charges)
    # one more charger lets the second operator serve the open request: M - d
    assert lps[1].station_price[0] == pytest.approx(inst.big_m - 1.0)
    # the VE gives the charger to the cheaper EV (the first operator's, d = 0): a VE here
    _, ve = variational_point(inst, run.y_rides, run.y_charges)
    assert ve.value == pytest.approx(-inst.big_m)
