"""Scenario: paper defaults, validation messages, overrides, schedules, TOML round trip."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gnep.exceptions import InvalidInputError
from ridecharge import pv
from ridecharge.scenario import (
    CASES,
    WEATHERS,
    ChargingParams,
    FleetParams,
    IncentiveSchedule,
    Scenario,
    StationParams,
    paper_scenario,
)


def test_paper_defaults_match_spec():
    s = paper_scenario()
    f, c, st_, inc = s.fleet, s.charging, s.stations, s.incentives
    assert (s.case, s.weather, s.willingness) == ("case1", "sunny", 1.0)
    assert (f.n_evs, f.battery_kwh, f.drive_kwh_per_min) == (100, 50.0, 0.1)
    assert (f.low_soc_kwh, f.high_soc_kwh) == (6.0, 31.0)
    assert (f.pickup_radius_hops, f.station_radius_hops, f.seats, f.trip_fixed_minutes) == (
        2, 1, 4, 5)
    assert f.charge_request_max_soc_fraction == pytest.approx(2 / 3)
    assert (c.charge_kwh_per_min, c.charger_kw) == (0.2, 12.0)
    assert (c.fast_charge_kwh_per_min, c.fast_charger_kw) == (1.15, 69.0)
    assert not (c.fast_charging or c.night_grid_charging)
    assert st_.areas == (2, 4, 7, 8) and st_.n_stations == (12, 19, 6, 2)
    assert st_.peak_kw == (300.0, 475.0, 150.0, 50.0)
    assert inc.block_minutes == 108
    assert inc.c_rer[3] == 0.1 and inc.h_hi[4] == 0.75 and inc.beta[1] == 0.1
    assert (s.start_minute, s.end_minute) == (360, 1455)
    assert s.bernoulli_gate and s.compliance_probability == 1.0
    assert not (s.autonomous_fleet or s.interrupt_charging)
    assert s.max_detour_minutes == 4.0


def test_weathers_match_pv_module():
    assert WEATHERS == pv.WEATHERS


def test_case_defaults():
    assert paper_scenario("bau").grid_charge_when_low
    assert not paper_scenario("case1").grid_charge_when_low
    assert paper_scenario("case1", grid_charge_when_low=True).grid_charge_when_low
    assert not paper_scenario("fossil").uses_energy
    assert paper_scenario("case2").ride_sharing and not paper_scenario("case1").ride_sharing
    assert paper_scenario(fast_charging=True).charging.rate_kwh_per_min == 1.15
    assert paper_scenario(fast_charging=True).charging.power_kw == 69.0


@pytest.mark.parametrize(
    ("overrides", "field"),
    [
        ({"n_evs": -1}, "n_evs"),
        ({"willingness": 1.5}, "willingness"),
        ({"willingness": -0.1}, "willingness"),
        ({"weather": "rainy"}, "weather"),
        ({"case": "case3"}, "case"),
        ({"low_soc_kwh": 40.0}, "low_soc_kwh"),
        ({"high_soc_kwh": 60.0}, "high_soc_kwh"),
        ({"battery_kwh": 0.0}, "battery_kwh"),
        ({"compliance_probability": 2.0}, "compliance_probability"),
        ({"start_minute": 900, "end_minute": 800}, "start_minute"),
        ({"initial_soc": "half"}, "initial_soc"),
        ({"n_stations": (1, 2)}, "n_stations"),
        ({"h_lo": (1.0,) * 10}, "h_lo"),
        ({"c_rer": (1.0,) * 3}, "h_lo"),
        ({"b_min_high": 1.0}, "b_min_high"),
        ({"charger_kw": -1.0}, "charger_kw"),
        ({"seed": -3}, "seed"),
        ({"slot_method": "newton"}, "slot_method"),
        ({"certificate": "proof"}, "certificate"),
        ({"areas": (2, 4, 7, 9)}, "areas"),
        ({"n_evs": 2.5}, "n_evs"),
        ({"bernoulli_gate": 1}, "bernoulli_gate"),
        ({"demand_end_minute": 2000}, "demand_end_minute"),
    ],
)
def test_validation_errors_name_the_field(overrides, field):
    with pytest.raises(InvalidInputError, match=field) as info:
        paper_scenario(**overrides)
    assert isinstance(info.value, ValueError)


def test_unknown_override_names_the_key():
    with pytest.raises(InvalidInputError, match="fleet_size"):
        paper_scenario(fleet_size=3)
    with pytest.raises(InvalidInputError, match=r"fleet.*nope"):
        paper_scenario(fleet__nope=3)


def test_override_forms_agree():
    a = paper_scenario("case2", willingness=0.5, n_evs=135)
    b = paper_scenario("case2", willingness=0.5, fleet__n_evs=135)
    c = paper_scenario("case2", willingness=0.5, fleet=FleetParams(n_evs=135))
    assert a == b == c
    assert a.fleet.n_evs == 135 and a.fleet.battery_kwh == 50.0


def test_frozen():
    s = paper_scenario()
    with pytest.raises(dataclasses.FrozenInstanceError):
        s.seed = 3  # type: ignore[misc]


def test_schedule_blocks_and_night():
    inc = IncentiveSchedule()
    minutes = np.array([0, 359, 360, 467, 468, 1439, 1440, 1450, 1440 + 360])
    c = inc.values_at("c_rer", minutes)
    np.testing.assert_array_equal(
        c, [1e-5, 1e-5, 1e-5, 1e-5, 1e-4, 1e-6, 1e-5, 1e-5, 1e-5])
    h = inc.values_at("h_hi", minutes)
    assert h[0] == inc.h_hi_night == 1e-5 and h[2] == 1e-5 and h[4] == 1e-3
    with pytest.raises(InvalidInputError, match="r_min"):
        inc.values_at("r_min", minutes)


def test_demand_window():
    assert paper_scenario().demand_window == (360, 1440)
    assert paper_scenario(start_minute=600, end_minute=660).demand_window == (600, 660)
    assert paper_scenario(end_minute=2880).demand_window == (360, 2880)
    assert paper_scenario(demand_end_minute=1455).demand_window == (360, 1455)


def test_toml_round_trip_default(tmp_path):
    s = paper_scenario()
    path = s.to_toml(tmp_path / "s.toml")
    assert Scenario.from_toml(path) == s


_FLOATS = st.floats(0.0, 1.0, allow_nan=False)


@settings(max_examples=25)
@given(
    case=st.sampled_from(CASES),
    weather=st.sampled_from(WEATHERS),
    willingness=_FLOATS,
    seed=st.integers(0, 2**32),
    n_evs=st.integers(0, 500),
    compliance=_FLOATS,
    fast=st.booleans(),
    grid_low=st.sampled_from([None, True, False]),
    demand_seed=st.sampled_from([0, 7]),
    from_seed=st.booleans(),
    drive=st.floats(0.0, 1.0, allow_nan=False, allow_subnormal=False),
)
def test_toml_round_trip_exact(tmp_path_factory, case, weather, willingness, seed, n_evs,
                               compliance, fast, grid_low, demand_seed, from_seed, drive):
    s = Scenario(
        case=case, weather=weather, willingness=willingness, seed=seed,
        fleet=FleetParams(n_evs=n_evs, drive_kwh_per_min=drive),
        charging=ChargingParams(fast_charging=fast, grid_charge_when_low=grid_low),
        stations=StationParams(areas=(0, 8), n_stations=(3, 1)),
        compliance_probability=compliance, demand_seed=demand_seed, demand_from_seed=from_seed,
        network_edges=None if seed % 2 else ((0, 1), (1, 2), (2, 8)),
    )  # fmt: skip
    path = s.to_toml(tmp_path_factory.mktemp("toml") / "s.toml")
    back = Scenario.from_toml(path)
    assert back == s
    assert back.to_dict() == s.to_dict()


def test_toml_unknown_key_and_malformed(tmp_path):
    p = tmp_path / "bad.toml"
    p.write_text('case = "bau"\ncolour = "red"\n')
    with pytest.raises(InvalidInputError, match="colour"):
        Scenario.from_toml(p)
    p.write_text('[fleet]\nn_evs = 10\nwheels = 4\n')
    with pytest.raises(InvalidInputError, match=r"fleet\.wheels"):
        Scenario.from_toml(p)
    p.write_text("case = \n")
    with pytest.raises(InvalidInputError, match="malformed"):
        Scenario.from_toml(p)
    p.write_text('willingness = 3.0\n')
    with pytest.raises(InvalidInputError, match="willingness"):
        Scenario.from_toml(p)


def test_toml_partial_file_takes_defaults(tmp_path):
    p = tmp_path / "s.toml"
    p.write_text('case = "case2"\nwillingness = 0.25\n[fleet]\nn_evs = 135\n[charging]\n'
                 'fast_charging = true\n')
    s = Scenario.from_toml(p)
    assert s == paper_scenario("case2", willingness=0.25, n_evs=135, fast_charging=True)


def test_nested_groups_from_mappings():
    s = Scenario(fleet={"n_evs": 5}, charging={"fast_charging": True})
    assert s.fleet == FleetParams(n_evs=5) and s.charging.fast_charging
    with pytest.raises(InvalidInputError, match=r"Scenario\.fleet\.wheels"):
        Scenario(fleet={"wheels": 4})


# Non-default values for EVERY field of the scenario and its groups: the round trip
# below covers them all, and the coverage assertion fails when a field is added
# without a value here.
NON_DEFAULT = {
    "case": "case2", "weather": "cloudy_pm", "willingness": 0.25, "seed": 17,
    "start_minute": 400, "end_minute": 900, "bernoulli_gate": False,
    "compliance_probability": 0.8, "redispatch_declined": True, "autonomous_fleet": True,
    "interrupt_charging": True, "sharing_rule": "authors", "max_detour_minutes": 3.0,
    "edge_minutes": 7, "network_edges": ((0, 1), (1, 2), (2, 3), (3, 0), (1, 3)),
    "demand_seed": 5, "demand_from_seed": True, "demand_end_minute": 880,
    "slot_method": "jacobi", "slot_maxiter": 9, "slot_tol": 1e-7, "certificate": "merit",
    "slot_proximal": 0.5, "slot_damping": 0.5, "puc_loss": "linear", "fixed_passes": 2,
    "slot_start": "uniform", "rsp_variant": "padded-1e5", "charge_start_delay_minutes": 1,
    "tie_break": "random", "count_last_charging_minute": False, "round_surplus": True,
    "fleet": dict(n_evs=12, battery_kwh=40.0, drive_kwh_per_min=0.12, low_soc_kwh=5.0,
                  high_soc_kwh=30.0, charge_request_max_soc_fraction=0.5,
                  pickup_radius_hops=3, station_radius_hops=2, seats=3,
                  trip_fixed_minutes=4, charge_trip_fixed_minutes=3, initial_soc="full",
                  initial_soc_min_kwh=7.0),
    "charging": dict(charge_kwh_per_min=0.3, charger_kw=18.0, fast_charging=True,
                     fast_charge_kwh_per_min=1.0, fast_charger_kw=60.0,
                     finishing_window_minutes=3.0, grid_charge_when_low=True,
                     night_grid_charging=True, night_start_minute=10, night_end_minute=200),
    "stations": dict(areas=(0, 3), n_stations=(4, 5), station_peak_kw=20.0,
                     request_unit_kw=20.0),
    "incentives": dict(c_rer=(1e-3, 2e-3), h_lo=(0.0, 0.1), h_hi=(0.2, 0.3),
                       alpha=(0.01, 0.02), beta=(0.03, 0.04), c_rer_night=2e-5,
                       h_lo_night=1e-6, h_hi_night=2e-6, alpha_night=0.001,
                       beta_night=0.002, ride_min=-2.0, ride_max=2.0, charge_min=-3.0,
                       charge_max=3.0, b_min_low=-5.0, b_min_high=-1.0, b_max_low=1.0,
                       b_max_high=5.0, day_start_minute=400, day_end_minute=1400),
    "inputs": dict(demand="/data/day.csv", date="2022-03-01", minute_origin=360,
                   pv="/data/pv.csv", pv_column="Cloud am", pv_normalize=True,
                   sample_fraction=0.25, sampling="paper-rounding"),
}


def test_toml_round_trips_every_field(tmp_path):
    from ridecharge.scenario import PARAMETER_GROUPS as _GROUPS
    from ridecharge.scenario import Scenario

    top = {f.name for f in dataclasses.fields(Scenario)}
    assert set(NON_DEFAULT) == top
    for group, cls in _GROUPS.items():
        assert set(NON_DEFAULT[group]) == {f.name for f in dataclasses.fields(cls)}, group
    groups = {g: _GROUPS[g](**NON_DEFAULT[g]) for g in _GROUPS}
    s = Scenario(**{**NON_DEFAULT, **groups})
    default = Scenario()
    for name in top:
        if name in _GROUPS:
            for f in dataclasses.fields(_GROUPS[name]):
                assert getattr(getattr(s, name), f.name) != getattr(
                    getattr(default, name), f.name), f"{name}.{f.name} is not a change"
        else:
            assert getattr(s, name) != getattr(default, name), f"{name} is not a change"
    back = Scenario.from_toml(s.to_toml(tmp_path / "s.toml"))
    assert back == s


def test_scenario_file_uses_area_labels_one_to_n(tmp_path):
    import tomllib

    from ridecharge.scenario import Scenario

    s = Scenario()
    assert s.stations.areas == (2, 4, 7, 8)  # internal 0-based indices
    data = tomllib.loads(s.to_toml(tmp_path / "s.toml").read_text())
    assert data["stations"]["areas"] == [3, 5, 8, 9]  # the paper's areas
    edges = paper_scenario(network_edges=((0, 1), (1, 2), (2, 0)), stations__areas=(0,),
                           stations__n_stations=(1,))
    data = tomllib.loads(edges.to_toml(tmp_path / "e.toml").read_text())
    assert data["network_edges"] == [[1, 2], [2, 3], [3, 1]]
    assert Scenario.from_toml(tmp_path / "e.toml") == edges
    (tmp_path / "zero.toml").write_text("[stations]\nareas = [0, 4]\nn_stations = [1, 1]\n")
    with pytest.raises(InvalidInputError, match="1-based"):
        Scenario.from_toml(tmp_path / "zero.toml")


def test_weather_label_follows_the_pv_source():
    s = paper_scenario(weather="cloudy_am")
    assert s.weather_label == "cloudy_am"
    assert s.replace(inputs__pv="pvlib").weather_label == "pvlib:cloudy_am"
    assert s.replace(inputs__pv="/x/PV_norm.csv",
                     inputs__pv_column="Cloud pm").weather_label == "PV_norm.csv:Cloud pm"


def test_authors_code_switches_are_named_and_off_in_the_paper_preset():
    from ridecharge.scenario import AUTHORS_CODE, authors_code_scenario

    paper = paper_scenario()
    authors = authors_code_scenario()
    for key, value in AUTHORS_CODE.items():
        assert getattr(authors, key) == value
        assert getattr(paper, key) != value
    # the fixed 5 minutes on charge trips are the default of every preset, not a switch
    assert paper.fleet.charge_trip_fixed_minutes == authors.fleet.charge_trip_fixed_minutes == 5


def test_package_re_exports_every_submodule_name() -> None:
    """``ridecharge.scenario`` is a package: each module's names are importable from it."""
    import importlib
    import pkgutil

    import ridecharge.scenario as package

    # The public names of ridecharge/scenario.py before it became a package (issue 14).
    before = {"AUTHORS_CODE", "CASES", "CERTIFICATES", "INITIAL_SOC", "PUC_LOSSES",
              "RSP_VARIANTS", "SHARING_RULES", "SLOT_METHODS", "SLOT_STARTS", "TIE_BREAKS",
              "WEATHERS", "ChargingParams", "FleetParams", "IncentiveSchedule", "InputParams",
              "Scenario", "StationParams", "authors_code_scenario", "paper_scenario"}
    assert before <= set(package.__all__)
    modules = [m.name for m in pkgutil.iter_modules(package.__path__) if not m.name.startswith("_")]
    assert {"core", "groups", "choices", "presets", "serialize"} <= set(modules)
    for name in modules:
        module = importlib.import_module(f"ridecharge.scenario.{name}")
        for public in module.__all__:
            assert public in package.__all__, f"ridecharge.scenario.{name}.{public}"
            assert getattr(package, public) is getattr(module, public)


def test_sampling_choices_are_the_demand_loaders():
    from ridecharge.demand import SAMPLING_METHODS
    from ridecharge.scenario import SAMPLING

    assert SAMPLING == SAMPLING_METHODS


@pytest.mark.parametrize("field, value", [("sample_fraction", 0.0), ("sample_fraction", 1.5),
                                          ("sample_fraction", float("nan")),
                                          ("sampling", "stratified")])
def test_input_sampling_fields_are_checked(field, value):
    from gnep.exceptions import InvalidInputError
    from ridecharge.scenario import InputParams

    with pytest.raises(InvalidInputError, match=f"Scenario.inputs.{field}"):
        InputParams(**{field: value})
    InputParams(sample_fraction=1.0, sampling="bernoulli")  # the edges of what is allowed
