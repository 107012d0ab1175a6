"""The public phases of a simulated minute (issue 15's coordinator) and the result's reprs."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pandas as pd
import pytest

from gnep.exceptions import InvalidInputError
from ridecharge import slot
from ridecharge.scenario import paper_scenario
from ridecharge.simulation import MinuteState, Simulation, SlotDraft, simulate

NOON = 720


def _frames_equal(a, b) -> None:
    for part in ("series", "slots", "rides"):
        pd.testing.assert_frame_equal(getattr(a, part), getattr(b, part), check_exact=True)


def _by_phases(sim: Simulation, solve=None) -> None:
    """Run the window through the public phases, solving with ``solve(draft)``."""
    while not sim.done:
        state = sim.begin_minute()
        committed, v_ch = sim.station_counts()
        req = sim.charge_requests(committed) if sim.scenario.issues_charge_requests else (
            np.zeros(0, dtype=np.int64))
        draft = sim.build_slot(state, req, v_ch if sim.scenario.issues_charge_requests else None)
        result = None if draft is None else (solve(draft) if solve else sim.solve_slot(draft))
        sim.finish_slot(state, draft, result)
        sim.end_minute(state)


@pytest.mark.parametrize("overrides", [
    dict(case="case2", willingness=0.6, compliance_probability=0.7, redispatch_declined=True,
         tie_break="random"),
    dict(case="case1", interrupt_charging=True, n_evs=60),
    dict(case="bau"),
])
def test_the_phases_called_from_outside_give_the_outputs_of_step(overrides) -> None:
    """A coordinator solving each draft itself with ridecharge.slot reproduces step() bit for bit."""
    sc = paper_scenario(start_minute=NOON - 30, end_minute=NOON + 30, seed=3, **overrides)
    reference = simulate(sc)
    sim = Simulation(sc)
    seen = []

    def solve(draft: SlotDraft):
        seen.append(draft.minute)
        return slot.solve_slot(draft.instance, **sim.solve_options)

    _by_phases(sim, solve)
    result = sim.result()
    _frames_equal(reference, result)
    assert len(seen) == len(result.slots) > 0
    assert seen == result.slots["minute"].tolist()


def test_finish_slot_dispatches_the_result_it_is_given() -> None:
    """A result from elsewhere is dispatched as given: rows -> EVs, unserved rides missed."""
    sc = paper_scenario("case1", start_minute=NOON, end_minute=NOON + 5, seed=1)
    sim = Simulation(sc)
    state = sim.begin_minute()
    committed, v_ch = sim.station_counts()
    draft = sim.build_slot(state, sim.charge_requests(committed), v_ch)
    assert draft is not None and draft.n_rides >= 2
    solved = sim.solve_slot(draft)
    served = np.flatnonzero(solved.ride_ev >= 0)
    assert served.size >= 2
    # the coordinator drops the first served ride and every charge
    ride_ev = solved.ride_ev.copy()
    ride_ev[served[0]] = -1
    charge_ev = np.full(draft.n_charges, -1)
    foreign = dataclasses.replace(solved, ride_ev=ride_ev, charge_ev=charge_ev)
    sim.finish_slot(state, draft, foreign)
    sim.end_minute(state)
    ids = draft.rides
    assert not sim.served[ids[served[0]]]
    kept = served[1:]
    assert sim.served[ids[kept]].all()
    np.testing.assert_array_equal(sim.ride_ev[ids[kept]], draft.evs[ride_ev[kept]])
    row = sim.recorder.frame().iloc[0]
    assert row["rides_served"] == kept.size
    assert row["rides_missed"] == ids.size - kept.size
    assert row["charges_assigned"] == 0
    assert row["charge_requests"] == draft.n_charges


def test_charge_requests_of_combined_counts_by_hand() -> None:
    """floor((P_ref - 12 kW x committed) / 25 kW) per station, by hand at 12:00 sunny."""
    sc = paper_scenario("case1", start_minute=NOON, end_minute=NOON + 1, bernoulli_gate=False)
    sim = Simulation(sc)
    pv = 0.8377144070485937  # paper_profile("sunny")[720]
    assert sim.pv[0] == pytest.approx(pv, rel=1e-12)
    # P_ref = 300, 475, 150, 50 kW x pv = 251.31, 397.91, 125.66, 41.89 kW
    np.testing.assert_allclose(sim.pv_reference(), [251.314, 397.914, 125.657, 41.886],
                               atol=1e-3)
    sim.begin_minute()
    # nothing committed: 10, 15, 5, 1 requests
    np.testing.assert_array_equal(
        np.bincount(sim.charge_requests(np.zeros(4, dtype=int)), minlength=4), [10, 15, 5, 1])
    # two fleets' counts summed: (4+6, 20+0, 1+2, 0+4) -> 131.3, 157.9, 89.7, -6.1 kW surplus
    combined = np.array([4, 20, 1, 0]) + np.array([6, 0, 2, 4])
    np.testing.assert_array_equal(
        np.bincount(sim.charge_requests(combined), minlength=4), [5, 6, 3, 0])
    with pytest.raises(InvalidInputError, match="committed"):
        sim.charge_requests(np.zeros(3, dtype=int))


def test_loss_target_and_bounds_are_the_instance_inputs() -> None:
    """L_s = c_RER (P_ref,s - v_ch,s p_ch) and rho bounds go into the draft's instance."""
    sc = paper_scenario("case1", start_minute=NOON, end_minute=NOON + 1, bernoulli_gate=False)
    sim = Simulation(sc)
    state = sim.begin_minute()
    v_ch = np.array([3, 0, 1, 2])
    expected = 0.1 * (sim.pv_reference() - 12.0 * v_ch)  # c_rer = 0.1 at noon
    np.testing.assert_allclose(sim.loss_target(v_ch), expected, rtol=1e-12)
    np.testing.assert_array_equal(sim.loss_target(None), np.zeros(4))
    draft = sim.build_slot(state, sim.charge_requests(np.zeros(4, dtype=int)), v_ch)
    assert draft is not None
    np.testing.assert_array_equal(draft.instance.loss_target, sim.loss_target(v_ch))
    lo, hi = sim.charge_incentive_bounds()
    np.testing.assert_array_equal(draft.instance.rho_min, lo)
    np.testing.assert_array_equal(draft.instance.rho_max, hi)
    with pytest.raises(InvalidInputError, match="v_ch"):
        sim.loss_target(np.zeros(2))


def test_build_slot_reduce_override_keeps_every_request() -> None:
    """reduce=False keeps all charge columns; reduce=True may drop surplus ones, same optimum."""
    sc = paper_scenario("case1", start_minute=NOON, end_minute=NOON + 1, bernoulli_gate=False,
                        n_evs=30)
    values = {}
    for reduce in (False, True):
        sim = Simulation(sc)
        state = sim.begin_minute()
        committed, v_ch = sim.station_counts()
        req = sim.charge_requests(committed)
        draft = sim.build_slot(state, req, v_ch, reduce=reduce)
        assert draft is not None
        if not reduce:
            np.testing.assert_array_equal(draft.req_station, req)
        else:
            assert draft.n_charges <= req.size
        res = sim.solve_slot(draft)
        values[reduce] = (int((res.ride_ev >= 0).sum()), int((res.charge_ev >= 0).sum()))
    assert values[False] == values[True]


def test_phase_order_is_enforced() -> None:
    sc = paper_scenario("case1", start_minute=NOON, end_minute=NOON + 3, seed=2)
    sim = Simulation(sc)
    state = sim.begin_minute()
    assert isinstance(state, MinuteState) and state.minute == NOON
    with pytest.raises(RuntimeError, match="in progress"):
        sim.begin_minute()
    with pytest.raises(RuntimeError, match="in progress"):
        sim.step()
    committed, v_ch = sim.station_counts()
    draft = sim.build_slot(state, sim.charge_requests(committed), v_ch)
    assert draft is not None
    with pytest.raises(RuntimeError, match="already built"):
        sim.build_slot(state, sim.charge_requests(committed), v_ch)
    with pytest.raises(RuntimeError, match="built but not finished"):
        sim.end_minute(state)
    result = sim.solve_slot(draft)
    with pytest.raises(InvalidInputError, match="ride_ev"):
        sim.finish_slot(state, draft, dataclasses.replace(result, ride_ev=result.ride_ev[:-1]))
    with pytest.raises(InvalidInputError, match="rows outside"):
        sim.finish_slot(state, draft, dataclasses.replace(
            result, ride_ev=np.full(draft.n_rides, draft.evs.size)))
    with pytest.raises(InvalidInputError, match="no nit, converged, status, certified, ni_gap"):
        sim.finish_slot(state, draft, type("Partial", (), {
            "ride_ev": result.ride_ev, "charge_ev": result.charge_ev,
            "ride_incentive": result.ride_incentive,
            "charge_incentive": result.charge_incentive})())
    with pytest.raises(InvalidInputError, match="needs its SlotResult"):
        sim.finish_slot(state, draft, None)
    with pytest.raises(RuntimeError, match="not the one"):
        sim.finish_slot(state, None, None)
    sim.finish_slot(state, draft, result)
    with pytest.raises(RuntimeError, match="already finished"):
        sim.finish_slot(state, draft, result)
    sim.end_minute(state)
    with pytest.raises(RuntimeError, match="not the minute in progress"):
        sim.end_minute(state)
    # a minute whose slot is never built: its rides are missed, nothing solved
    state = sim.begin_minute()
    sim.end_minute(state)
    row = sim.recorder.frame().iloc[1]
    assert row["rides_served"] == 0 and row["rides_missed"] == state.rides.size
    assert len(sim.slot_recorder.frame()) == 1


def test_result_reprs_show_the_headline_figures() -> None:
    sc = paper_scenario("case1", start_minute=NOON, end_minute=NOON + 20, seed=4)
    result = simulate(sc)
    rides = result.rides
    qos = rides["served"].mean()  # from the rides table, not the metrics
    certified = int(result.slots["certified"].sum())
    text = repr(result)
    page = result._repr_html_()
    for shown in (text, page):
        assert "case1" in shown
        assert "12:00-12:20" in shown
        assert f"{100 * qos:.1f} %" in shown
        assert f"{int(rides['served'].sum())} of {len(rides)} rides served" in shown
        assert f"{certified} of {len(result.slots)}" in shown
        assert "100 EVs" in shown
    assert page.startswith("<table>") and "<caption>SimulationResult</caption>" in page
    assert "DataFrame" not in text and len(text.splitlines()) < 15
    assert math.isfinite(qos)
