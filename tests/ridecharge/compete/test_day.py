"""The competing-operators day: K = 1 reproduces simulate, capacity over a day, the split."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from ridecharge.compete.day import simulate_compete
from ridecharge.compete.scenario import CompeteScenario, OperatorParams
from ridecharge.scenario import paper_scenario
from ridecharge.simulation import simulate


@pytest.mark.parametrize("case", ["case1", "bau"])
def test_one_operator_unlimited_reproduces_simulate(case: str) -> None:
    base = paper_scenario(case, start_minute=660, end_minute=720, seed=3)
    ref = simulate(base)
    got = simulate_compete(CompeteScenario(base, (OperatorParams("solo", 100, 1.0),),
                                           "unlimited"), certificate="fast")
    res = got.results[0]
    pd.testing.assert_frame_equal(res.series, ref.series)
    pd.testing.assert_frame_equal(res.slots, ref.slots)
    pd.testing.assert_frame_equal(res.rides, ref.rides)
    assert res.summary() == ref.summary()


def test_two_operators_never_exceed_the_chargers() -> None:
    base = paper_scenario("case1", start_minute=690, end_minute=750, seed=1)
    # few chargers so that capacity binds: 2, 3, 1, 1
    cs = CompeteScenario(base, (OperatorParams("A", 60, 0.5), OperatorParams("B", 60, 0.5)),
                         (2, 3, 1, 1))
    day = simulate_compete(cs, certificate="fast")
    sl = day.slots
    labels = [c[len("free_"):] for c in sl.columns if c.startswith("free_")]
    bound = False
    for lab in labels:
        used = sl[f"used_A_{lab}"] + sl[f"used_B_{lab}"]
        assert (used == sl[f"used_{lab}"]).all()
        assert (sl[f"used_{lab}"] <= sl[f"free_{lab}"]).all()
        assert (sl[f"free_{lab}"] >= 0).all()
        bound |= bool((sl[f"used_{lab}"] == sl[f"free_{lab}"]).any() & (sl["charge_requests"] >
                                                                         0).any())
    assert bound  # the capacity was reached at least once: the test exercises the limit
    # the requests were split, none lost: each ride of the day is one operator's
    total = sum(len(r.rides) for r in day.results)
    probe = simulate(base.replace(fleet__n_evs=0))
    assert total == len(probe.rides)
    assert set(day.summary()["operator"]) == {"A", "B", "all"}


def test_split_is_keyed_by_the_request() -> None:
    from ridecharge.compete.scenario import split_demand_indices

    a = split_demand_indices(200, [0.3, 0.7], 5)
    b = split_demand_indices(300, [0.3, 0.7], 5)
    assert np.array_equal(a, b[:200])  # adding requests does not move earlier ones
    assert abs((a == 0).mean() - 0.3) < 0.1
    assert set(np.unique(split_demand_indices(50, [1.0], 0))) == {0}


def test_unsupported_base_option_is_named() -> None:
    from gnep.exceptions import InvalidInputError

    base = paper_scenario("case1", start_minute=660, end_minute=662, puc_loss="linear")
    with pytest.raises(InvalidInputError, match="puc_loss"):
        simulate_compete(CompeteScenario(base))
