"""Tests of ridecharge.demand: Demand, the TLC loader, the CSV format, the synthetic day."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
from hypothesis import given
from hypothesis import strategies as st

from gnep.exceptions import InvalidInputError
from ridecharge.demand import (
    PAPER_ZONE_AREAS,
    SYNTHETIC_AREA_WEIGHTS,
    SYNTHETIC_COMMUTE_SHARE,
    SYNTHETIC_HOME_WEIGHTS,
    SYNTHETIC_HOURLY_WEIGHTS,
    SYNTHETIC_WORK_WEIGHTS,
    Demand,
    DropReport,
    load_demand_csv,
    load_tlc_parquet,
    save_demand_csv,
    synthetic_commute_share,
    synthetic_day,
    synthetic_minute_weights,
    synthetic_od_matrix,
)
from ridecharge.network import grid_network, paper_network

DAY = pd.Timestamp("2022-03-01")


def _write_trips(path: Path, pickups: list, pu: list, do: list, **extra: list) -> Path:
    """Write a small TLC-like parquet file (timestamps, nullable int64 zones)."""
    columns = {
        "VendorID": pa.array([1] * len(pickups), type=pa.int64()),
        "tpep_pickup_datetime": pa.array(pickups, type=pa.timestamp("us")),
        "PULocationID": pa.array(pu, type=pa.int64()),
        "DOLocationID": pa.array(do, type=pa.int64()),
    }
    columns.update({k: pa.array(v) for k, v in extra.items()})
    pq.write_table(pa.table(columns), path)
    return path


def _at(minute: int) -> pd.Timestamp:
    return DAY + pd.Timedelta(minutes=minute) + pd.Timedelta(seconds=17)


# --------------------------------------------------------------------------- Demand


def test_demand_stores_read_only_int_arrays() -> None:
    d = Demand([360, 361], [0, 8], [4, 4], source="x")
    assert d.minute.dtype == np.int64
    assert len(d) == d.n_requests == 2
    assert d.n_areas_needed == 9
    with pytest.raises(ValueError, match="read-only"):
        d.origin[0] = 3
    assert d == Demand(np.array([360, 361]), [0, 8], [4, 4], source="x")
    assert d != Demand([360, 361], [0, 8], [4, 5], source="x")
    assert "2 requests" in repr(d)


@pytest.mark.parametrize(
    ("args", "match"),
    [
        (([1, 0], [0, 0], [0, 0]), "sorted"),
        (([0, 1], [0], [0, 0]), "same length"),
        (([0, 1], [0, -1], [0, 0]), "origin"),
        (([-5, 1], [0, 1], [0, 0]), "minute"),
        (([0.5, 1], [0, 1], [0, 0]), "minute must hold integers"),
        (([[0, 1]], [[0, 1]], [[0, 0]]), "1-D"),
    ],
)
def test_demand_validation(args: tuple, match: str) -> None:
    with pytest.raises(InvalidInputError, match=match):
        Demand(*args)


def test_demand_window_counts_and_check_areas() -> None:
    d = Demand([5, 5, 7, 9], [0, 1, 2, 9], [0, 0, 0, 0])
    assert d.window(5, 8).minute.tolist() == [5, 5, 7]
    assert d.counts_per_minute(4, 10).tolist() == [0, 2, 0, 1, 0, 1]
    with pytest.raises(InvalidInputError, match=r"origin\[3\] = 9"):
        d.check_areas(9)
    d.check_areas(10)
    empty = Demand([], [], [])
    assert len(empty) == 0 and empty.n_areas_needed == 0


# --------------------------------------------------------------------------- TLC loader


def test_zone_table_matches_the_paper() -> None:
    assert len(PAPER_ZONE_AREAS) == 6 + 4 + 3 + 4 + 2 + 3 + 2 + 3 + 3
    assert PAPER_ZONE_AREAS[261] == 0  # World Trade Center, area 1
    assert PAPER_ZONE_AREAS[4] == 4  # Alphabet City, area 5
    assert PAPER_ZONE_AREAS[137] == 8  # Kips Bay, area 9
    assert sorted(set(PAPER_ZONE_AREAS.values())) == list(range(9))


def test_loader_counts_every_dropped_trip(tmp_path: Path) -> None:
    rows = [
        # (pickup time, PU, DO, expected fate)
        (_at(400), 12, 79, "kept"),
        (_at(400), 4, 4, "kept"),
        (None, 12, 79, "bad_timestamp"),
        (_at(100), 12, 79, "outside_window"),
        (_at(1440), 12, 79, "outside_window"),
        (DAY - pd.Timedelta(minutes=30), 12, 79, "outside_window"),
        (_at(500), None, 79, "unknown_zone"),
        (_at(500), 12, 0, "unknown_zone"),
        (_at(500), 266, 79, "unknown_zone"),
        (_at(500), 1, 79, "outside_areas"),  # Newark Airport
        (_at(500), 79, 161, "outside_areas"),  # Midtown Center
        (_at(1439), 164, 246, "kept"),
    ]
    path = _write_trips(
        tmp_path / "trips.parquet",
        [r[0] for r in rows],
        [r[1] for r in rows],
        [r[2] for r in rows],
    )
    demand, report = load_tlc_parquet(path, date="2022-03-01", sample_fraction=1.0)
    fates = pd.Series([r[3] for r in rows]).value_counts()
    assert report.input_rows == len(rows)
    assert report.kept == len(demand) == fates["kept"]
    for reason in ("bad_timestamp", "outside_window", "unknown_zone", "outside_areas"):
        assert getattr(report, reason) == fates[reason], reason
    assert report.subsampled == 0
    assert report.kept + report.dropped == report.input_rows
    assert demand.minute.tolist() == [400, 400, 1439]
    assert demand.origin.tolist() == [0, 4, 8]
    assert demand.destination.tolist() == [4, 4, 7]
    assert report.to_dict()["dropped"] == len(rows) - 3


def test_loader_window_spans_midnight(tmp_path: Path) -> None:
    minutes = [1430, 1445, 2000, 2879, 2880]
    path = _write_trips(tmp_path / "t.parquet", [_at(m) for m in minutes], [12] * 5, [13] * 5)
    demand, report = load_tlc_parquet(
        path, date="2022-03-01", start_minute=1440, end_minute=2880, sample_fraction=1.0
    )
    assert demand.minute.tolist() == [1445, 2000, 2879]
    assert report.outside_window == 2


def test_loader_parses_string_timestamps_and_counts_garbage(tmp_path: Path) -> None:
    table = pa.table(
        {
            "tpep_pickup_datetime": ["2022-03-01 08:00:05", "garbage", None, "2022-03-01 08:01:00"],
            "PULocationID": pa.array([12, 12, 12, 12], type=pa.int32()),
            "DOLocationID": pa.array([13, 13, 13, 13], type=pa.int32()),
        }
    )
    path = tmp_path / "strings.parquet"
    pq.write_table(table, path)
    demand, report = load_tlc_parquet(path, date="2022-03-01", sample_fraction=1.0)
    assert demand.minute.tolist() == [480, 481]
    assert report.bad_timestamp == 2


def test_loader_subsamples_each_minute(tmp_path: Path) -> None:
    # minute 400: 16 trips -> 2 kept; minute 401: 4 trips -> round(0.5) = 0; 402: 12 -> round(1.5) = 2
    counts = {400: 16, 401: 4, 402: 12}
    pickups = [_at(m) for m, n in counts.items() for _ in range(n)]
    zones = list(PAPER_ZONE_AREAS)
    pu = [zones[i % len(zones)] for i in range(len(pickups))]
    do = [zones[(3 * i) % len(zones)] for i in range(len(pickups))]
    path = _write_trips(tmp_path / "s.parquet", pickups, pu, do)
    demand, report = load_tlc_parquet(path, date="2022-03-01", rng=np.random.default_rng(3),
                                      sampling="paper-rounding")
    assert demand.counts_per_minute(400, 403).tolist() == [2, 0, 2]
    assert report.subsampled == sum(counts.values()) - 4
    assert report.kept + report.dropped == report.input_rows
    again, _ = load_tlc_parquet(path, date="2022-03-01", rng=3, sampling="paper-rounding")
    assert again == demand
    # the kept trips are trips of the file
    pairs = {(PAPER_ZONE_AREAS[a], PAPER_ZONE_AREAS[b]) for a, b in zip(pu, do, strict=True)}
    assert set(zip(demand.origin.tolist(), demand.destination.tolist(), strict=True)) <= pairs


@given(
    per_minute=st.lists(st.integers(0, 30), min_size=1, max_size=6),
    fraction=st.sampled_from([1 / 8, 1 / 3, 0.5, 1.0]),
    seed=st.integers(0, 2**16),
)
def test_loader_subsample_property(
    tmp_path_factory: pytest.TempPathFactory, per_minute: list[int], fraction: float, seed: int
) -> None:
    pickups = [_at(600 + k) for k, n in enumerate(per_minute) for _ in range(n)]
    if not pickups:
        pickups = [_at(10)]  # one trip outside the window
    n = len(pickups)
    path = _write_trips(tmp_path_factory.mktemp("p") / "h.parquet", pickups, [12] * n, [79] * n)
    demand, report = load_tlc_parquet(path, date="2022-03-01", sample_fraction=fraction, rng=seed,
                                      sampling="paper-rounding")
    expected = [int(np.round(k * fraction)) for k in per_minute]
    assert demand.counts_per_minute(600, 600 + len(per_minute)).tolist() == expected
    assert report.kept + report.dropped == report.input_rows == n
    # The default Bernoulli draw: at most the minute's trips, all of them at fraction 1,
    # the same trips for the same seed.
    fair, report = load_tlc_parquet(path, date="2022-03-01", sample_fraction=fraction, rng=seed)
    counts = fair.counts_per_minute(600, 600 + len(per_minute))
    assert np.all(counts <= per_minute) if per_minute else True
    if fraction == 1.0:
        assert counts.tolist() == per_minute
    assert report.kept + report.subsampled + report.outside_window == n
    assert load_tlc_parquet(path, date="2022-03-01", sample_fraction=fraction, rng=seed)[0] == fair


def test_loader_missing_column_is_named(tmp_path: Path) -> None:
    path = tmp_path / "no_do.parquet"
    pq.write_table(
        pa.table({"tpep_pickup_datetime": pa.array([_at(400)]), "PULocationID": [12]}), path
    )
    with pytest.raises(InvalidInputError, match="DOLocationID"):
        load_tlc_parquet(path, date="2022-03-01", sample_fraction=1.0)


def test_loader_rejects_non_time_pickups(tmp_path: Path) -> None:
    path = tmp_path / "ints.parquet"
    pq.write_table(
        pa.table(
            {"tpep_pickup_datetime": [1, 2], "PULocationID": [12, 12], "DOLocationID": [4, 4]}
        ),
        path,
    )
    with pytest.raises(InvalidInputError, match="tpep_pickup_datetime"):
        load_tlc_parquet(path, date="2022-03-01", sample_fraction=1.0)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"sample_fraction": 0.0}, "sample_fraction"),
        ({"sample_fraction": 1.5}, "sample_fraction"),
        ({"sample_fraction": 0.5}, "rng is required"),
        ({"sampling": "nope", "sample_fraction": 1.0}, "sampling"),
        ({"start_minute": 500, "end_minute": 400, "sample_fraction": 1.0}, "end_minute"),
        ({"start_minute": -1, "sample_fraction": 1.0}, "start_minute"),
        ({"zone_areas": {0: 1}, "sample_fraction": 1.0}, "zone_areas"),
        ({"zone_areas": {12: -1}, "sample_fraction": 1.0}, "zone_areas"),
        ({"date": "2022-03-01 08:00", "sample_fraction": 1.0}, "date"),
        ({"date": "yesterday-ish", "sample_fraction": 1.0}, "date"),
    ],
)
def test_loader_argument_validation(tmp_path: Path, kwargs: dict, match: str) -> None:
    path = _write_trips(tmp_path / "ok.parquet", [_at(400)], [12], [13])
    kwargs = {"date": "2022-03-01", **kwargs}
    with pytest.raises(InvalidInputError, match=match):
        load_tlc_parquet(path, **kwargs)


def test_loader_missing_file(tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError):
        load_tlc_parquet(tmp_path / "nope.parquet", date="2022-03-01", sample_fraction=1.0)


def test_drop_report_must_add_up() -> None:
    with pytest.raises(InvalidInputError, match="add up"):
        DropReport(input_rows=10, kept=5, outside_window=4)
    with pytest.raises(InvalidInputError, match="kept"):
        DropReport(input_rows=0, kept=-1, outside_window=1)


# --------------------------------------------------------------------------- CSV


def test_csv_round_trip_uses_one_based_labels(tmp_path: Path) -> None:
    demand = synthetic_day(5, start_minute=360, end_minute=420, n_per_day=2480)
    path = tmp_path / "demand.csv"
    save_demand_csv(demand, path)
    frame = pd.read_csv(path)
    assert list(frame.columns) == ["minute", "origin", "destination"]
    assert frame["origin"].min() >= 1 and frame["origin"].max() <= 9
    np.testing.assert_array_equal(frame["origin"].to_numpy() - 1, demand.origin)
    back = load_demand_csv(path, n_areas=9)
    np.testing.assert_array_equal(back.minute, demand.minute)
    np.testing.assert_array_equal(back.origin, demand.origin)
    np.testing.assert_array_equal(back.destination, demand.destination)
    assert back.source == "csv:demand.csv"


def test_csv_sorts_unsorted_rows(tmp_path: Path) -> None:
    path = tmp_path / "u.csv"
    pd.DataFrame({"minute": [5, 3, 4], "origin": [1, 2, 3], "destination": [9, 9, 9]}).to_csv(
        path, index=False
    )
    d = load_demand_csv(path)
    assert d.minute.tolist() == [3, 4, 5]
    assert d.origin.tolist() == [1, 2, 0]


@pytest.mark.parametrize(
    ("frame", "match"),
    [
        (pd.DataFrame({"minute": [1], "origin": [1]}), "destination"),
        (pd.DataFrame({"minute": [1], "origin": [0], "destination": [1]}), "labels 1..n"),
        (pd.DataFrame({"minute": [1], "origin": [1], "destination": [10]}), "n_areas=9"),
        (pd.DataFrame({"minute": [1.5], "origin": [1], "destination": [1]}), "non-integer"),
        (pd.DataFrame({"minute": [None, 2], "origin": [1, 1], "destination": [1, 1]}), "missing"),
        (pd.DataFrame({"minute": [-3], "origin": [1], "destination": [1]}), "minute"),
    ],
)
def test_csv_errors(tmp_path: Path, frame: pd.DataFrame, match: str) -> None:
    path = tmp_path / "bad.csv"
    frame.to_csv(path, index=False)
    with pytest.raises(InvalidInputError, match=match):
        load_demand_csv(path, n_areas=9)


# --------------------------------------------------------------------------- synthetic day


def test_synthetic_day_default() -> None:
    d = synthetic_day()
    assert len(d) == 2480
    assert d.minute.min() >= 360 and d.minute.max() < 1440
    assert np.all(np.diff(d.minute) >= 0)
    d.check_areas(9)
    assert "synthetic" in d.source
    # every area and a good share of OD pairs appear
    assert set(d.origin.tolist()) == set(range(9))
    assert len(set(zip(d.origin.tolist(), d.destination.tolist(), strict=True))) > 60
    # trips are longer than the old uncalibrated day (1.11 hops, 24 % intra-area)
    hops = paper_network().hops[d.origin, d.destination]
    assert 1.25 < hops.mean() < 1.6
    assert 0.08 < (hops == 0).mean() < 0.22


def test_synthetic_day_determinism() -> None:
    assert synthetic_day(11) == synthetic_day(11)
    a, b = synthetic_day(11), synthetic_day(12)
    assert not np.array_equal(a.minute, b.minute)
    assert not np.array_equal(a.origin, b.origin)
    again = synthetic_day(np.random.default_rng(4))
    assert again.minute.tolist() == synthetic_day(4).minute.tolist()
    assert again.destination.tolist() == synthetic_day(4).destination.tolist()


def test_synthetic_day_weekday_shape() -> None:
    d = synthetic_day(0, n_per_day=200_000)
    hourly = np.bincount(d.minute // 60, minlength=24)[6:24]
    hours = np.arange(6, 24)
    share = dict(zip(hours.tolist(), (hourly / hourly.sum()).tolist(), strict=True))
    assert share[6] < share[7] < share[8]  # morning ramp
    assert max(share, key=share.get) == 18  # evening peak
    midday = np.mean([share[h] for h in range(10, 16)])
    assert min(share[17], share[18], share[19]) > 1.15 * midday  # a marked evening peak
    assert share[19] > share[20] > share[21] > share[23]  # decline to midnight


def test_synthetic_day_follows_the_hourly_shape_exactly() -> None:
    # hour by hour apportionment: each clock hour holds its expected count within 1
    weights = synthetic_minute_weights()
    expected = 2480 * np.bincount(np.arange(360, 1440) // 60, weights=weights[360:1440])
    expected = expected[6:24] / weights[360:1440].sum()
    for seed in (0, 1, 2):
        counts = np.bincount(synthetic_day(seed).minute // 60, minlength=24)[6:24]
        assert np.all(np.abs(counts - expected) < 1)
        assert counts.sum() == 2480


def test_synthetic_od_gravity_part() -> None:
    od = synthetic_od_matrix()
    assert od.shape == (9, 9)
    assert od.sum() == pytest.approx(1.0)
    np.testing.assert_allclose(od, od.T)  # the gravity part is symmetric
    hops = paper_network().hops
    w = np.asarray(SYNTHETIC_AREA_WEIGHTS)
    ratio = od / np.outer(w, w)
    # at fixed endpoint weights, farther pairs get fewer trips
    assert ratio[0, 0] > ratio[0, 1] > ratio[0, 3] > ratio[0, 5] > ratio[0, 8]
    assert ratio[0, 3] == pytest.approx(ratio[hops == 2].mean())
    # the busiest areas are the northern ones: 9, 8, 6 (indices 8, 7, 5)
    assert set(np.argsort(od.sum(axis=1))[-3:].tolist()) == {5, 7, 8}
    # around midday there are no commutes: requests follow the gravity part
    d = synthetic_day(1, n_per_day=200_000)
    noon = (d.minute >= 11 * 60 + 30) & (d.minute < 15 * 60 + 30)
    assert np.all(synthetic_commute_share()[690:930] == 0)
    counts = np.zeros((9, 9))
    np.add.at(counts, (d.origin[noon], d.destination[noon]), 1)
    np.testing.assert_allclose(counts / noon.sum(), od, atol=0.004)
    np.testing.assert_allclose(synthetic_od_matrix(minute_of_day=13 * 60), od)


def test_synthetic_commute_share() -> None:
    share = synthetic_commute_share()
    assert share.shape == (1440,)
    assert share.min() == 0 and share.max() <= 1
    np.testing.assert_allclose(share[np.arange(24) * 60 + 30], SYNTHETIC_COMMUTE_SHARE)
    assert np.all(share[:360] == 0) and np.all(share[22 * 60 :] == 0)  # none at night
    # the evening commute is stronger than the morning one
    assert share[1080:1200].mean() > share[420:600].mean() > 0


def test_synthetic_od_commutes_reverse_between_morning_and_evening() -> None:
    morning = synthetic_od_matrix(minute_of_day=8 * 60 + 30)
    evening = synthetic_od_matrix(minute_of_day=18 * 60 + 30)
    for od in (morning, evening):
        assert od.sum() == pytest.approx(1.0) and (od >= 0).all()
        assert not np.allclose(od, od.T)
    # area 1 (Financial District): a morning destination and an evening origin
    assert morning[:, 0].sum() > 1.5 * morning[0, :].sum()
    assert evening[0, :].sum() > 1.5 * evening[:, 0].sum()
    # the commute part is home -> work in the morning and its transpose in the evening
    gravity = synthetic_od_matrix()
    c_am = synthetic_commute_share()[8 * 60 + 30]
    c_pm = synthetic_commute_share()[18 * 60 + 30]
    np.testing.assert_allclose(
        (morning - (1 - c_am) * gravity) / c_am, ((evening - (1 - c_pm) * gravity) / c_pm).T
    )
    home = np.asarray(SYNTHETIC_HOME_WEIGHTS)
    work = np.asarray(SYNTHETIC_WORK_WEIGHTS)
    commute = (morning - (1 - c_am) * gravity) / c_am
    np.testing.assert_allclose(np.diag(commute), 0.0, atol=1e-15)  # no intra-area commute
    expected = np.outer(home, work)
    np.fill_diagonal(expected, 0.0)
    np.testing.assert_allclose(commute, expected / expected.sum())
    # absolute minutes are taken modulo one day; other networks have no commutes
    np.testing.assert_allclose(synthetic_od_matrix(minute_of_day=1440 + 510), morning)
    net = grid_network(2, 3)
    np.testing.assert_allclose(
        synthetic_od_matrix(net, minute_of_day=510), synthetic_od_matrix(net)
    )


def test_synthetic_day_draws_the_time_of_day_mixture() -> None:
    d = synthetic_day(2, n_per_day=200_000)
    weights = synthetic_minute_weights()
    for lo, hi in ((8 * 60, 9 * 60), (18 * 60, 19 * 60)):
        inside = (d.minute >= lo) & (d.minute < hi)
        counts = np.zeros((9, 9))
        np.add.at(counts, (d.origin[inside], d.destination[inside]), 1)
        expected = (
            sum(weights[m] * synthetic_od_matrix(minute_of_day=m) for m in range(lo, hi))
            / weights[lo:hi].sum()
        )
        np.testing.assert_allclose(counts / inside.sum(), expected, atol=0.005)


def test_synthetic_day_multi_day_matches_paper_42h_run() -> None:
    d = synthetic_day(0, days=2)
    assert d.minute.min() >= 360 and d.minute.max() < 2880
    day1 = int((d.minute < 1440).sum())
    day2 = len(d) - day1
    assert day1 == 2480
    # a full second day, night included: the paper's run had 2 676 on day 2 (5 156 total)
    assert abs(day2 - 2676) <= 10
    assert (d.minute >= 1440).any() and (d.minute < 1440 + 360).any()
    # same window given as absolute minutes
    absolute = synthetic_day(0, start_minute=360, end_minute=2880)
    np.testing.assert_array_equal(absolute.minute, d.minute)
    np.testing.assert_array_equal(absolute.origin, d.origin)


def test_synthetic_day_fresh_draws_each_day() -> None:
    d = synthetic_day(3, days=3, start_minute=360, end_minute=1440)
    day = d.minute // 1440
    first = d.minute[day == 1] - 1440
    second = d.minute[day == 2] - 2880
    assert not np.array_equal(np.sort(first), np.sort(second))


@given(
    seed=st.integers(0, 2**32 - 1),
    start=st.integers(0, 2000),
    length=st.integers(1, 1500),
    n_per_day=st.integers(0, 3000),
)
def test_synthetic_day_window_property(seed: int, start: int, length: int, n_per_day: int) -> None:
    d = synthetic_day(seed, start_minute=start, end_minute=start + length, n_per_day=n_per_day)
    assert np.all(d.minute >= start) and np.all(d.minute < start + length)
    assert np.all(np.diff(d.minute) >= 0)
    d.check_areas(9)
    weights = synthetic_minute_weights()
    minutes = np.arange(start, start + length)
    expected = n_per_day * weights[minutes % 1440].sum() / weights[360:1440].sum()
    assert abs(len(d) - expected) <= 1 + (start + length - 1) // 1440 - start // 1440


def test_synthetic_minute_weights() -> None:
    w = synthetic_minute_weights()
    assert w.shape == (1440,)
    assert w.sum() == pytest.approx(1.0)
    assert (w > 0).all()
    np.testing.assert_allclose(
        w[np.arange(24) * 60 + 30] / w[30],
        np.asarray(SYNTHETIC_HOURLY_WEIGHTS) / SYNTHETIC_HOURLY_WEIGHTS[0],
    )


def test_synthetic_day_other_network() -> None:
    net = grid_network(2, 2)
    d = synthetic_day(0, network=net, n_per_day=500)
    d.check_areas(4)
    assert set(d.origin.tolist()) == {0, 1, 2, 3}
    with pytest.raises(InvalidInputError, match="area_weights"):
        synthetic_day(0, network=net, area_weights=(1.0, 2.0))


def test_synthetic_day_is_calibrated_to_the_paper_bau() -> None:
    # The reason for the parameters: BAU misses rides (paper: QoS 94.5 %), mostly in the
    # evening peak. Three seeds of the preset (the calibration used 40, see the docstring).
    from ridecharge.scenario import paper_scenario
    from ridecharge.simulation import simulate

    qos, evening, missed = [], 0, 0
    for seed in range(3):
        result = simulate(paper_scenario("bau", seed=seed))
        qos.append(result.metrics.qos)
        rides = result.rides
        hour = rides.loc[~rides["served"], "minute"].to_numpy() // 60
        evening += int(((hour >= 17) & (hour < 21)).sum())
        missed += hour.size
    assert 0.92 < np.mean(qos) < 0.97
    assert evening > 0.7 * missed


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"days": 0}, "days"),
        ({"n_per_day": -1}, "n_per_day"),
        ({"start_minute": 500, "end_minute": 500}, "end_minute"),
        ({"start_minute": -10}, "start_minute"),
        ({"area_weights": (0.0,) * 9}, "area_weights"),
    ],
)
def test_synthetic_day_validation(kwargs: dict, match: str) -> None:
    with pytest.raises(InvalidInputError, match=match):
        synthetic_day(0, **kwargs)


@pytest.mark.parametrize("minute", [-1, 1.5, True, "noon"])
def test_synthetic_od_matrix_rejects_bad_minutes(minute: object) -> None:
    with pytest.raises(InvalidInputError, match="minute_of_day"):
        synthetic_od_matrix(minute_of_day=minute)  # type: ignore[arg-type]


def test_csv_minute_origin_argument_and_column(tmp_path):
    from ridecharge.demand import load_demand_csv

    path = tmp_path / "d.csv"
    path.write_text("minute,origin,destination\n0,1,2\n30,3,4\n")
    assert load_demand_csv(path).minute.tolist() == [0, 30]
    assert load_demand_csv(path, minute_origin=360).minute.tolist() == [360, 390]
    declared = tmp_path / "declared.csv"
    declared.write_text("minute,origin,destination,minute_origin\n0,1,2,360\n30,3,4,360\n")
    assert load_demand_csv(declared).minute.tolist() == [360, 390]
    assert load_demand_csv(declared, minute_origin=360).minute.tolist() == [360, 390]
    with pytest.raises(InvalidInputError, match="disagrees"):
        load_demand_csv(declared, minute_origin=0)
    mixed = tmp_path / "mixed.csv"
    mixed.write_text("minute,origin,destination,minute_origin\n0,1,2,360\n30,3,4,0\n")
    with pytest.raises(InvalidInputError, match="one integer"):
        load_demand_csv(mixed)
    with pytest.raises(InvalidInputError, match="before 00:00"):
        load_demand_csv(path, minute_origin=-10)


def test_subsample_paper_rounding_keeps_round_n_f_per_minute() -> None:
    """Per minute, round(n / 8) kept, halves to even (hand-computed: 0, 0, 1, 2, 2)."""
    from ridecharge.demand import subsample

    counts = [1, 4, 5, 12, 20]  # n / 8 = 0.125, 0.5, 0.625, 1.5, 2.5
    minutes = np.repeat(np.arange(len(counts)) * 10, counts)
    keep = subsample(minutes, 1 / 8, rng=0, sampling="paper-rounding")
    assert np.bincount(minutes[keep] // 10, minlength=len(counts)).tolist() == [0, 0, 1, 2, 2]
    assert np.unique(keep).size == keep.size and np.all(np.diff(keep) > 0)


def test_subsample_bernoulli_is_unbiased_and_seeded() -> None:
    from ridecharge.demand import subsample

    minutes = np.repeat(np.arange(20000), 1)  # one trip per minute: rounding would keep none
    keep = subsample(minutes, 0.25, rng=7)
    assert abs(keep.size - 5000) < 4.5 * np.sqrt(20000 * 0.25 * 0.75)
    assert np.array_equal(keep, subsample(minutes, 0.25, rng=7))
    assert subsample(minutes, 0.25, rng=7, sampling="paper-rounding").size == 0
    assert np.array_equal(subsample(minutes[:5], 1.0, rng=None), np.arange(5))


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"fraction": 0.5, "rng": 0, "sampling": "nope"}, "sampling"),
        ({"fraction": 0.0, "rng": 0}, "sample_fraction"),
        ({"fraction": 1.5, "rng": 0}, "sample_fraction"),
        ({"fraction": 0.5, "rng": None}, "rng is required"),
    ],
)
def test_subsample_rejects_bad_arguments(kwargs: dict, match: str) -> None:
    from ridecharge.demand import subsample

    with pytest.raises(InvalidInputError, match=match):
        subsample(np.arange(4), **kwargs)


def test_package_re_exports_every_submodule_name() -> None:
    """``ridecharge.demand`` is a package: each module's names are importable from it."""
    import importlib
    import pkgutil

    import ridecharge.demand as package

    # The public names of ridecharge/demand.py before it became a package (issue 14).
    before = {"MAX_TLC_ZONE", "PAPER_DAY_END_MINUTE", "PAPER_DAY_START_MINUTE",
              "PAPER_ZONE_AREAS", "SAMPLING_METHODS", "SYNTHETIC_AREA_WEIGHTS",
              "SYNTHETIC_COMMUTE_SHARE", "SYNTHETIC_HOME_WEIGHTS", "SYNTHETIC_HOP_DECAY",
              "SYNTHETIC_HOURLY_WEIGHTS", "SYNTHETIC_WORK_WEIGHTS", "TLC_COLUMNS", "Demand",
              "DropReport", "load_demand_csv", "load_tlc_parquet", "save_demand_csv",
              "synthetic_commute_share", "synthetic_day", "synthetic_minute_weights",
              "synthetic_od_matrix"}
    assert before <= set(package.__all__)
    assert package.MINUTES_PER_DAY == 1440  # a module constant before, not in __all__
    modules = [m.name for m in pkgutil.iter_modules(package.__path__) if not m.name.startswith("_")]
    assert {"core", "synthetic", "tlc", "sampling", "csv_format"} <= set(modules)
    for name in modules:
        module = importlib.import_module(f"ridecharge.demand.{name}")
        for public in module.__all__:
            assert public in package.__all__, f"ridecharge.demand.{name}.{public}"
            assert getattr(package, public) is getattr(module, public)
