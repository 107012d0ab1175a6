"""CompeteScenario: TOML round trip, errors naming the field, seeds."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from gnep.exceptions import InvalidInputError
from ridecharge.compete.scenario import CompeteScenario, OperatorParams
from ridecharge.scenario import paper_scenario


def test_round_trip(tmp_path: Path) -> None:
    cs = CompeteScenario(paper_scenario("case1", seed=4),
                         (OperatorParams("A", 30, 0.25, ride_min=-0.5),
                          OperatorParams("B", 70, 0.75)), (1, 2, 3, 4), split_seed=9)
    path = cs.to_toml(tmp_path / "c.toml")
    back = CompeteScenario.from_toml(path)
    assert back == cs
    assert CompeteScenario.from_dict(CompeteScenario().to_dict()) == CompeteScenario()


@pytest.mark.parametrize(
    ("data", "match"),
    [
        ({"operators": [{"name": "A", "n_evs": 10, "share": 0.4}]}, r"share"),
        ({"operators": [{"name": "A", "n_evs": -1, "share": 1.0}]}, r"operators\[0\]\.n_evs"),
        ({"operators": [{"name": "A", "n_evs": 1, "share": 1.0, "fleet": 3}]},
         r"operators\[0\]\.fleet"),
        ({"operators": [{"name": "A", "share": 1.0}]}, r"operators\[0\].*n_evs"),
        ({"chargers": [1, 2]}, r"chargers"),
        ({"chargers": "many"}, r"chargers"),
        ({"operators": [{"name": "A", "n_evs": 1, "share": 0.5},
                        {"name": "A", "n_evs": 1, "share": 0.5}]}, r"unique"),
        ({"colour": 1}, r"CompeteScenario\.colour"),
        ({"operators": [{"name": "A", "n_evs": 1, "share": 1.0, "ride_min": 2.0}]},
         r"ride_min"),
    ],
)
def test_errors_name_the_field(data: dict, match: str) -> None:
    with pytest.raises(InvalidInputError, match=match):
        CompeteScenario.from_dict(data)


def test_malformed_toml(tmp_path: Path) -> None:
    path = tmp_path / "bad.toml"
    path.write_text("operators = [", encoding="utf-8")
    with pytest.raises(InvalidInputError, match="malformed TOML"):
        CompeteScenario.from_toml(path)


def test_seeds_and_fleets() -> None:
    base = paper_scenario("case1", seed=7)
    one = CompeteScenario(base, (OperatorParams("A", 100, 1.0),)).operator_scenarios()
    assert one[0] == base  # K = 1: the base scenario itself
    two = CompeteScenario(base).operator_scenarios()
    seeds = [s.seed for s in two]
    assert len(set(seeds)) == 2 and base.seed not in seeds
    assert [s.fleet.n_evs for s in two] == [50, 50]
    again = CompeteScenario(base).operator_scenarios()
    assert [s.seed for s in again] == seeds
    assert np.array_equal(CompeteScenario(base).charger_counts, [12, 19, 6, 2])
    assert np.isinf(CompeteScenario(base, chargers="unlimited").charger_counts).all()
