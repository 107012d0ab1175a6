"""solve_compete_slot: dispatch, Jacobi's fallback, certificates, K = 1."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ridecharge.compete import (
    CompeteInstance,
    joint_violation,
    random_compete_instance,
    solve_compete_slot,
)
from ridecharge.compete.algorithm import _iterate
from ridecharge.slot import random_slot_instance, solve_slot


def _random(seed: int) -> CompeteInstance:
    rng = np.random.default_rng(seed)
    return random_compete_instance(
        rng, n_operators=int(rng.integers(2, 4)), n_evs=int(rng.integers(2, 8)),
        n_rides=int(rng.integers(0, 4)), n_charges=int(rng.integers(1, 5)),
        n_stations=int(rng.integers(1, 3)), charge_density=0.7, ride_density=0.5,
        loss_range=(-3.0, 1.0))


def _conflicts(n: int) -> list[CompeteInstance]:
    """The first ``n`` instances of the seed sequence on which Jacobi conflicts."""
    found = []
    for seed in range(5000):
        inst = _random(seed)
        if _iterate(inst, "jacobi", 50, 1e-9, True, None).status == "conflict":
            found.append(inst)
            if len(found) == n:
                break
    return found


def _charges(res: object, inst: CompeteInstance) -> list[np.ndarray]:
    return [r.charge_ev for r in res.operators]  # type: ignore[attr-defined]


def test_jacobi_conflict_falls_back_to_gauss_seidel() -> None:
    cases = _conflicts(3)
    assert len(cases) == 3  # the seed sequence has conflicts (about 1 in 150)
    for inst in cases:
        res = solve_compete_slot(inst, method="jacobi")
        assert res.fallback and res.scheme == "gauss-seidel"
        assert res.statuses["jacobi"] == "conflict"
        assert joint_violation(inst, _charges(res, inst)) == (0, 0)
        gs = _iterate(inst, "gauss-seidel", 50, 1e-9, True, None)
        for r, x, _op in zip(res.operators, gs.request_evs, inst.operators, strict=True):
            assert np.array_equal(np.concatenate([r.ride_ev, r.charge_ev]), x)
        assert "conflicted" in res.message


@settings(max_examples=40)
@given(st.integers(0, 10**6), st.sampled_from(["gauss-seidel", "jacobi"]))
def test_dispatched_point_never_violates_capacity(seed: int, method: str) -> None:
    inst = _random(seed)
    res = solve_compete_slot(inst, method=method, certificate="fast")
    charges = _charges(res, inst)
    assert joint_violation(inst, charges) == (0, 0)
    used = np.zeros(inst.n_stations)
    for ce in charges:
        used += np.bincount(inst.charge_station[ce >= 0], minlength=inst.n_stations)
    assert (used <= inst.free_chargers).all()
    assert np.array_equal(used, res.capacity_used)
    assert (res.prices >= -1e-9).all()


@settings(max_examples=30)
@given(st.integers(0, 10**6))
def test_one_operator_slot_results_are_solve_slots(seed: int) -> None:
    rng = np.random.default_rng(seed)
    inst = random_slot_instance(rng, n_evs=int(rng.integers(1, 30)),
                                n_rides=int(rng.integers(0, 6)),
                                n_charges=int(rng.integers(0, 6)), loss_range=(-2.0, 2.0))
    ref = solve_slot(inst)
    res = solve_compete_slot(CompeteInstance((inst,)), compare=False)
    got = res.operators[0]
    for name in ("ride_ev", "charge_ev", "x", "y"):
        assert np.array_equal(getattr(got, name), getattr(ref, name))
    for name in ("ride_incentive", "charge_incentive"):
        assert np.array_equal(getattr(got, name), getattr(ref, name), equal_nan=True)
    for name in ("status", "nit", "cycle_length", "ni_gap", "ni_gains", "certified", "message"):
        assert getattr(got, name) == getattr(ref, name)
    # the full verification agrees with the slot's own certificate on a converged slot
    if ref.status == "converged":
        assert res.verdict == "equilibrium"


def test_certificate_fields() -> None:
    inst = _random(3)
    res = solve_compete_slot(inst)
    assert res.verdict in ("equilibrium", "not an equilibrium", "inconclusive")
    assert res.variational == "not applicable"
    assert res.variational_operators in ("yes", "no", "inconclusive", "not applicable")
    assert res.prices.shape == (inst.n_operators, inst.n_stations)
    assert np.allclose(res.price_requests * res.big_m + res.price_net, res.prices)
    assert res.ve_value <= res.potential + 1e-9
    none = solve_compete_slot(inst, certificate="none")
    assert not none.certified and none.verdict is None


def test_bad_options() -> None:
    inst = _random(0)
    with pytest.raises(ValueError, match="method"):
        solve_compete_slot(inst, method="newton")
    with pytest.raises(ValueError, match="certificate"):
        solve_compete_slot(inst, certificate="merit")


def _one_charger(d_first: float, d_second: float) -> CompeteInstance:
    from ridecharge.slot import SlotInstance

    def op(d: float) -> SlotInstance:
        return SlotInstance(
            ride_cost=np.zeros((1, 0)), charge_cost=np.array([[d, d]]),
            ride_feasible=np.zeros((1, 0), bool), charge_feasible=np.ones((1, 2), bool),
            ride_fixed_incentive=np.zeros((1, 0)), charge_station=np.array([0, 0]),
            loss_target=np.array([0.5]), rho_min=-np.ones(1), rho_max=np.ones(1))
    return CompeteInstance((op(d_first), op(d_second)), np.array([1.0]))


def test_first_mover_gets_the_charger_and_the_ve_says_who_should() -> None:
    # the first operator moves first and takes the only charger either way
    fair = solve_compete_slot(_one_charger(0.0, 1.0))
    assert fair.capacity_by_operator.tolist() == [[1], [0]]
    assert fair.variational_operators == "yes"
    assert np.array_equal(fair.ve_capacity_by_operator, fair.capacity_by_operator)
    # its EV is the costlier one: a GNE that is not variational; the VE gives it to B
    unfair = solve_compete_slot(_one_charger(1.0, 0.0))
    assert unfair.verdict == "equilibrium" and unfair.variational == "not applicable"
    assert unfair.capacity_by_operator.tolist() == [[1], [0]]
    assert unfair.variational_operators == "no"
    assert unfair.ve_capacity_by_operator.tolist() == [[0], [1]]
    # by hand: the PUC pays A's pair L = 0.5, so A's effective cost is 1 - 0.5, B's 0 - 0
    assert unfair.potential - unfair.ve_value == pytest.approx(0.5)
    # the operator left out would pay about M for the charger, the holder nothing more
    assert unfair.prices[1, 0] == pytest.approx(unfair.big_m - 0.0 - 0.0, abs=1.0)
    assert unfair.price_requests[1, 0] == 1
    # swapping the order hands the charger to B: who gets it is who moves first
    swapped = solve_compete_slot(_one_charger(1.0, 0.0), order=[1, 0])
    assert swapped.capacity_by_operator.tolist() == [[0], [1]]
    assert swapped.variational_operators == "yes"


def test_a_tied_ve_keeps_the_points_allocation() -> None:
    # equal costs, no incentives: every allocation of the charger is a VE; the joint LP's
    # vertex gives it to A, but the point (B first) is a VE too and keeps it with B
    res = solve_compete_slot(_one_charger(0.0, 0.0), incentives=False, order=[1, 0])
    assert res.capacity_by_operator.tolist() == [[0], [1]]
    assert res.variational_operators == "yes"
    assert res.ve_capacity_by_operator.tolist() == [[0], [1]]


def test_one_operator_on_real_slots_of_a_day() -> None:
    from ridecharge.scenario import paper_scenario
    from ridecharge.simulation import Simulation

    seen: list[tuple[object, object]] = []
    sim = Simulation(paper_scenario("case1", start_minute=600, end_minute=660, seed=2),
                     on_slot=lambda minute, inst, res: seen.append((inst, res)))
    sim.run()
    assert len(seen) > 30
    for inst, ref in seen:
        got = solve_compete_slot(CompeteInstance((inst,)), certificate="fast",  # type: ignore[arg-type]
                                 compare=False).operators[0]
        assert np.array_equal(got.x, ref.x) and np.array_equal(got.y, ref.y)  # type: ignore[attr-defined]
        assert (got.status, got.nit, got.certified) == (ref.status, ref.nit, ref.certified)  # type: ignore[attr-defined]


def test_verify_price_ranges_on_the_one_charger_slot() -> None:
    fair = solve_compete_slot(_one_charger(0.0, 1.0), shared_prices=True)
    unfair = solve_compete_slot(_one_charger(1.0, 0.0), shared_prices=True)
    # by hand (M = 5): the holder's multiplier may be anything in [0, M - (d - y)], the
    # other operator's at least M - d; the ranges meet only when the holder is the cheaper EV
    assert fair.prices_equal_verify == "yes" and unfair.prices_equal_verify == "no"
    assert unfair.price_lower[1, 0] == pytest.approx(unfair.big_m - 0.0, abs=1e-6)
    assert unfair.price_upper[0, 0] == pytest.approx(unfair.big_m - 0.5, abs=1e-6)
    assert np.isinf(unfair.price_upper[1, 0])
    # HiGHS reports unequal prices at the fair (variational) point: degenerate duals
    assert not fair.prices_equal and fair.variational_operators == "yes"


@settings(max_examples=25)
@given(st.integers(0, 10**6))
def test_equal_prices_answer_is_the_variational_answer(seed: int) -> None:
    res = solve_compete_slot(_random(seed), shared_prices=True, compare=False)
    if res.verdict_operators == "equilibrium" and res.prices_equal_verify != "inconclusive":
        assert (res.prices_equal_verify == "yes") == (res.variational_operators == "yes")
    # every HiGHS dual lies in verify's range of multipliers (two independent computations)
    finite = ~np.isnan(res.price_lower)
    assert (res.prices[finite] >= res.price_lower[finite] - 1e-6 * res.big_m).all()
    assert (res.prices[finite] <= res.price_upper[finite] + 1e-6 * res.big_m).all()
