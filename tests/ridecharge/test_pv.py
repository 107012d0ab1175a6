"""Tests of ridecharge.pv: the fitted paper preset, pvlib profiles and CSV profiles."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from hypothesis import given
from hypothesis import strategies as st

from gnep.exceptions import InvalidInputError
from ridecharge.pv import (
    PAPER_PROFILES,
    WEATHERS,
    ParametricProfile,
    Window,
    cloud_modulation,
    daily_energy_hours,
    hourly_means,
    load_profile_csv,
    paper_profile,
    pvlib_profile,
)

# Hourly means (24 clock hours, 00-01 h first) and daily energies [peak-hours]
# of the authors' normalized PV curves (their PV_norm.csv: 1440 per-minute
# rows, columns Sunny / Cloud am / Cloud pm), derived from that file by
# `python -m ridecharge.analysis.fit_pv PATH/TO/PV_norm.csv --table`. The file itself is
# not part of this repository.
CSV_HOURLY_MEANS = {
    "sunny": (
        0.0050, 0.0030, 0.0102, 0.0027, 0.0002, 0.0004, 0.0295, 0.2128,
        0.4830, 0.6798, 0.7685, 0.7980, 0.8383, 0.9364, 0.8146, 0.7132,
        0.6390, 0.4794, 0.2101, 0.0281, 0.0005, 0.0004, 0.0113, 0.0107,
    ),
    "cloudy_am": (
        0.0002, 0.0002, 0.0002, 0.0002, 0.0002, 0.0002, 0.0002, 0.1052,
        0.2159, 0.4164, 0.1882, 0.3122, 0.5550, 0.9028, 0.7320, 0.4645,
        0.1896, 0.1224, 0.0417, 0.0017, 0.0011, 0.0012, 0.0003, 0.0002,
    ),
    "cloudy_pm": (
        0.0002, 0.0001, 0.0001, 0.0002, 0.0001, 0.0006, 0.0515, 0.1771,
        0.2737, 0.5207, 0.7157, 0.8759, 0.9098, 0.6543, 0.1692, 0.1492,
        0.4580, 0.1958, 0.0868, 0.0032, 0.0017, 0.0016, 0.0015, 0.0016,
    ),
}  # fmt: skip
CSV_DAILY_ENERGY_HOURS = {"sunny": 7.67494, "cloudy_am": 4.25183, "cloudy_pm": 5.24852}


def test_embedded_table_is_consistent() -> None:
    # the hourly means of the table add up to its daily energies (rounding only)
    for weather in WEATHERS:
        assert sum(CSV_HOURLY_MEANS[weather]) == pytest.approx(
            CSV_DAILY_ENERGY_HOURS[weather], abs=24 * 5e-5
        )


@pytest.mark.parametrize("weather", WEATHERS)
def test_paper_profile_shape_range_peak(weather: str) -> None:
    pv = paper_profile(weather)
    assert pv.shape == (1440,)
    assert pv.dtype == float
    assert np.all(np.isfinite(pv))
    assert pv.min() >= 0.0
    assert pv.max() == pytest.approx(1.0, abs=1e-12)
    # night is dark: the bell is zero before 06:00 and after 20:00
    assert np.all(pv[: 6 * 60] == 0.0)
    assert np.all(pv[20 * 60 :] == 0.0)


@pytest.mark.parametrize("weather", WEATHERS)
def test_paper_profile_matches_authors_daily_energy_within_1_percent(weather: str) -> None:
    energy = daily_energy_hours(paper_profile(weather))
    assert energy == pytest.approx(CSV_DAILY_ENERGY_HOURS[weather], rel=0.01)


@pytest.mark.parametrize("weather", WEATHERS)
def test_paper_profile_matches_authors_hourly_means(weather: str) -> None:
    ours = hourly_means(paper_profile(weather))
    theirs = np.asarray(CSV_HOURLY_MEANS[weather])
    assert np.corrcoef(ours, theirs)[0, 1] >= 0.99
    assert np.max(np.abs(ours - theirs)) < 0.1


def test_weathers_differ_as_the_paper_describes() -> None:
    sunny, am, pm = (paper_profile(w) for w in WEATHERS)
    morning, afternoon = slice(7 * 60, 12 * 60), slice(13 * 60, 18 * 60)
    assert am[morning].sum() < 0.6 * sunny[morning].sum()
    assert pm[afternoon].sum() < 0.6 * sunny[afternoon].sum()
    assert am[afternoon].sum() > pm[afternoon].sum()
    assert pm[morning].sum() > am[morning].sum()
    assert daily_energy_hours(sunny) > daily_energy_hours(pm) > daily_energy_hours(am)


def test_paper_profile_is_read_only_and_unknown_weather_rejected() -> None:
    pv = paper_profile()
    with pytest.raises(ValueError, match="read-only"):
        pv[0] = 1.0
    with pytest.raises(InvalidInputError, match="weather must be one of"):
        paper_profile("rainy")


def test_presets_share_one_bell() -> None:
    bells = {(p.sunrise_hour, p.sunset_hour, p.exponent) for p in PAPER_PROFILES.values()}
    assert len(bells) == 1
    assert set(PAPER_PROFILES) == set(WEATHERS)


@given(
    sunrise=st.floats(3.0, 9.0),
    length=st.floats(6.0, 14.0),
    exponent=st.floats(0.3, 4.0),
    windows=st.lists(
        st.tuples(st.floats(-0.9, 0.9), st.floats(5.0, 20.0), st.floats(0.1, 3.0)), max_size=4
    ),
)
def test_parametric_profile_properties(
    sunrise: float, length: float, exponent: float, windows: list[tuple[float, float, float]]
) -> None:
    spec = ParametricProfile(
        sunrise, sunrise + length, exponent, tuple(Window(*w) for w in windows)
    )
    pv = spec.profile()
    assert pv.min() >= 0.0
    assert pv.max() == pytest.approx(1.0)
    minutes = np.arange(1440) / 60
    assert np.all(pv[(minutes <= sunrise) | (minutes >= sunrise + length)] == 0.0)


def test_parametric_profile_validation() -> None:
    with pytest.raises(InvalidInputError, match="sunset_hour"):
        ParametricProfile(18.0, 6.0, 1.0)
    with pytest.raises(InvalidInputError, match="exponent"):
        ParametricProfile(6.0, 18.0, 0.0)
    with pytest.raises(InvalidInputError, match="width_hours"):
        Window(-0.5, 12.0, 0.0)
    with pytest.raises(InvalidInputError, match="windows"):
        ParametricProfile(6.0, 18.0, 1.0, windows=((-0.5, 12.0, 1.0),))  # type: ignore[arg-type]
    with pytest.raises(InvalidInputError, match="zero all day"):
        ParametricProfile(6.0, 18.0, 1.0, windows=(Window(-5.0, 12.0, 50.0),)).profile()


def test_cloud_modulation() -> None:
    np.testing.assert_array_equal(cloud_modulation("sunny"), np.ones(1440))
    am = cloud_modulation("cloudy_am", np.array([9.0, 15.0]))
    assert am[0] < 0.8  # a cloudy morning darkens 09:00
    with pytest.raises(InvalidInputError, match="weather"):
        cloud_modulation("foggy")


@pytest.mark.parametrize("model", ["ineichen", "haurwitz", "simplified_solis"])
def test_pvlib_profile_new_york_sunny(model: str) -> None:
    pv = pvlib_profile(model=model)
    assert pv.shape == (1440,)
    assert pv.min() >= 0.0
    assert pv.max() == pytest.approx(1.0)
    # 2022-03-01 in New York (EST): sunrise ~06:32, solar noon ~12:09, sunset ~17:50
    assert 11 * 60 + 50 <= int(np.argmax(pv)) <= 12 * 60 + 30
    lit = np.flatnonzero(pv > 0)
    assert 6 * 60 <= lit[0] <= 7 * 60
    assert 17 * 60 + 30 <= lit[-1] <= 18 * 60 + 30


def test_pvlib_profile_cloudy_and_summer() -> None:
    sunny = pvlib_profile()
    am = pvlib_profile(weather="cloudy_am")
    assert am.max() == pytest.approx(1.0)
    assert daily_energy_hours(am) < daily_energy_hours(sunny)
    morning = slice(7 * 60, 12 * 60)
    assert am[morning].sum() < sunny[morning].sum()
    summer = pvlib_profile(date="2022-06-21")
    assert daily_energy_hours(summer) > daily_energy_hours(sunny)
    # daylight-saving day keeps 1440 wall-clock minutes
    assert pvlib_profile(date="2022-03-13").shape == (1440,)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"latitude": 95.0}, "latitude"),
        ({"longitude": -200.0}, "longitude"),
        ({"weather": "hail"}, "weather"),
        ({"model": "perez"}, "model"),
        ({"date": "not a date"}, "date"),
        ({"tz": "Mars/Olympus"}, "tz"),
    ],
)
def test_pvlib_profile_validation(kwargs: dict, match: str) -> None:
    with pytest.raises(InvalidInputError, match=match):
        pvlib_profile(**kwargs)


def test_load_profile_csv_per_minute_round_trip(tmp_path: Path) -> None:
    path = tmp_path / "pv.csv"
    sunny = paper_profile("sunny")
    pd.DataFrame({"time": np.arange(1440), "mine": sunny}).to_csv(path, index=False)
    loaded = load_profile_csv(path, "mine")
    np.testing.assert_allclose(loaded, sunny, atol=1e-12)


def test_load_profile_csv_hourly_interpolates(tmp_path: Path) -> None:
    path = tmp_path / "hourly.csv"
    hourly = np.clip(np.sin(np.pi * (np.arange(24) - 6) / 12), 0, None)
    pd.DataFrame({"pv": hourly}).to_csv(path, index=False)
    loaded = load_profile_csv(path, "pv")
    assert loaded.shape == (1440,)
    np.testing.assert_allclose(loaded[np.arange(24) * 60 + 30], hourly)
    assert loaded[12 * 60] == pytest.approx((hourly[11] + hourly[12]) / 2)


def test_load_profile_csv_normalize(tmp_path: Path) -> None:
    path = tmp_path / "kw.csv"
    kw = 50.0 * paper_profile("cloudy_pm")
    kw[:10] = -0.01  # sensor noise at night
    pd.DataFrame({"kw": kw}).to_csv(path, index=False)
    with pytest.raises(InvalidInputError, match="normalize=True"):
        load_profile_csv(path, "kw")
    loaded = load_profile_csv(path, "kw", normalize=True)
    assert loaded.min() == 0.0
    assert loaded.max() == pytest.approx(1.0)
    np.testing.assert_allclose(loaded[10:], paper_profile("cloudy_pm")[10:], atol=1e-12)


@pytest.mark.parametrize(
    ("frame", "column", "match"),
    [
        (pd.DataFrame({"a": np.zeros(1440)}), "b", r"column 'b' not found.*\['a'\]"),
        (pd.DataFrame({"a": np.zeros(100)}), "a", "100 rows"),
        (pd.DataFrame({"a": ["x"] + [0.5] * 1439}), "a", "non-numeric"),
        (pd.DataFrame({"a": [np.nan] + [0.5] * 23}), "a", "missing"),
    ],
)
def test_load_profile_csv_errors(
    tmp_path: Path, frame: pd.DataFrame, column: str, match: str
) -> None:
    path = tmp_path / "bad.csv"
    frame.to_csv(path, index=False)
    with pytest.raises(InvalidInputError, match=match):
        load_profile_csv(path, column)


def test_load_profile_csv_all_zero_cannot_normalize(tmp_path: Path) -> None:
    path = tmp_path / "dark.csv"
    pd.DataFrame({"a": np.zeros(24)}).to_csv(path, index=False)
    assert load_profile_csv(path, "a").max() == 0.0
    with pytest.raises(InvalidInputError, match="zero all day"):
        load_profile_csv(path, "a", normalize=True)


def test_hourly_means_shape_check() -> None:
    with pytest.raises(InvalidInputError, match="1440"):
        hourly_means(np.zeros(100))


def test_non_finite_profile_parameters_are_named() -> None:
    from ridecharge.pv import ParametricProfile, Window

    with pytest.raises(InvalidInputError, match=r"Window\.center_hour must be finite"):
        Window(0.1, float("nan"), 1.0)
    with pytest.raises(InvalidInputError, match=r"ParametricProfile\.sunset_hour must be finite"):
        ParametricProfile(6.0, float("inf"), 1.0)
    window = Window(1, 12, 2)  # integers are stored as floats
    assert isinstance(window.amplitude, float) and window.amplitude == 1.0
