"""The slot's arrays (ridecharge.slot_builder) against a pair-by-pair construction."""

from __future__ import annotations

import numpy as np
import pytest

from ridecharge.city import city_scenario
from ridecharge.fleet import IDLE
from ridecharge.scenario import paper_scenario
from ridecharge.simulation import Simulation
from ridecharge.slot_builder import candidate_pool, slot_arrays, usable_candidates


def _advance_to(sim: Simulation, minutes: int) -> None:
    for _ in range(minutes):
        sim.step()


@pytest.mark.parametrize("make", [
    lambda: Simulation(paper_scenario("case1", start_minute=700, end_minute=760, seed=2,
                                      bernoulli_gate=False)),
    lambda: city_scenario(n_evs=300, case="case1", start_minute=700, end_minute=760,
                          bernoulli_gate=False).simulation(reduce_slots="never"),
])
def test_arrays_equal_the_rules_pair_by_pair(make) -> None:
    """Feasibility and costs of every (EV, request) pair from scalar lookups of the rules."""
    sim = make()
    _advance_to(sim, 10)
    state = sim.begin_minute()
    committed, _ = sim.station_counts()
    req = sim.charge_requests(committed)
    rides = state.rides
    assert rides.size and req.size
    tables, fleet = sim.tables, sim.fleet
    origin, dest = sim.ride_origin[rides], sim.ride_dest[rides]
    cand = usable_candidates(tables, fleet, candidate_pool(tables, fleet), origin, dest, req)
    arrays = slot_arrays(tables, fleet, cand, origin, dest, None, req, reduce_min_entries=np.inf)
    evs = arrays.cand[arrays.rows]
    for r, i in enumerate(evs):
        node, soc = int(fleet.node[i]), float(fleet.soc[i])
        for j in range(rides.size):
            o, d = int(origin[j]), int(dest[j])
            assert arrays.ride_feasible[r, j] == (soc >= tables.ride_soc[node, o, d])
            assert arrays.ride_cost[r, j] == float(tables.hops[node, o])
        for k, s in enumerate(req):
            ok = (soc >= tables.station_soc[node, s]) and soc <= tables.charge_cap
            assert arrays.charge_feasible[r, k] == ok
            assert arrays.charge_cost[r, k] == tables.station_hops[node, s]
    # every usable candidate has a feasible pair, and every idle EV with one is a row
    assert (arrays.ride_feasible.any(axis=1) | arrays.charge_feasible.any(axis=1)).all()
    idle = np.flatnonzero(fleet.status == IDLE)
    has_pair = [
        any(fleet.soc[i] >= tables.ride_soc[fleet.node[i], o, d]
            for o, d in zip(origin, dest, strict=True))
        or any(fleet.soc[i] >= tables.station_soc[fleet.node[i], s]
               and fleet.soc[i] <= tables.charge_cap for s in np.unique(req))
        for i in idle
    ]
    np.testing.assert_array_equal(np.sort(evs), idle[np.asarray(has_pair, dtype=bool)])
    sim.end_minute(state)


def test_the_instance_w_is_the_formula_of_each_pair() -> None:
    """w_ij = h_j - alpha (c_ij + trip hops_j) (no sharing rows), from the per-area gather."""
    sc = paper_scenario("case1", start_minute=700, end_minute=705, seed=1)
    sim = Simulation(sc)
    state = sim.begin_minute()
    committed, v_ch = sim.station_counts()
    draft = sim.build_slot(state, sim.charge_requests(committed), v_ch)
    assert draft is not None
    rides = draft.rides
    inst = draft.instance
    trip = np.asarray(sim.network.hops)[sim.ride_origin[rides], sim.ride_dest[rides]]
    alpha = sim.alpha[state.row]
    expected = sim.ride_bid[rides][None, :] - alpha * (inst.ride_cost + trip[None, :])
    np.testing.assert_array_equal(inst.ride_fixed_incentive, expected)


def test_a_soc_exactly_at_the_station_threshold_may_charge() -> None:
    """The rule is SOC >= the trip's energy (minus round-off): equality is feasible."""
    sim = Simulation(paper_scenario("case1", start_minute=700, end_minute=701))
    tables, fleet = sim.tables, sim.fleet
    sim.begin_minute()
    i = int(np.flatnonzero(fleet.status == IDLE)[0])
    node = int(fleet.node[i])
    stations = np.flatnonzero(np.isfinite(tables.station_soc[node]))
    s = int(stations[np.argmax(tables.station_soc[node, stations])])
    fleet.soc[i] = tables.station_soc[node, s]
    assert fleet.soc[i] <= tables.charge_cap
    req = np.array([s])
    cand = np.array([i])
    none = np.zeros(0, dtype=np.int64)
    arrays = slot_arrays(tables, fleet, cand, none, none, None, req, reduce_min_entries=np.inf)
    assert arrays.charge_feasible.tolist() == [[True]]
    fleet.soc[i] = np.nextafter(tables.station_soc[node, s], -np.inf)
    arrays = slot_arrays(tables, fleet, cand, none, none, None, req, reduce_min_entries=np.inf)
    assert arrays.rows.size == 0
