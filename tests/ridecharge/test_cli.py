"""Tests for the ``ridecharge`` command, run in-process through ``main([...])``."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from ridecharge.cli import CLIError, main, parse_cases, parse_clock
from ridecharge.demand import Demand, save_demand_csv
from ridecharge.scenario import Scenario

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
CASE_FILES = ("series.parquet", "series.csv", "slots.csv", "rides.csv", "summary.json",
              "scenario.toml")
SUMMARY_KEYS = {"case", "qos", "pl_total", "rides_missed", "ride_requests", "equilibrium",
                "scenario", "demand", "pv", "runtime_seconds", "files"}
SHORT = ["--start", "06:00", "--end", "06:30"]


def run(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    code = main(argv)
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def load_summary(path: Path) -> dict:
    return json.loads(path.read_text(encoding="utf-8"))


def test_default_cases_write_all_files(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "run"
    code, stdout, stderr = run(["run", "--quiet", *SHORT, "--out", str(out)], capsys)
    assert code == 0, stderr
    for case in ("bau", "case1"):
        for name in CASE_FILES:
            assert (out / case / name).is_file(), (case, name)
        pngs = sorted((out / case / "plots").glob("*.png"))
        assert [p.stem for p in pngs] == sorted(
            ["availability", "soc", "power_total", "power_stations", "incentives",
             "missed_rides"])
        assert all(p.read_bytes()[:8] == PNG_MAGIC for p in pngs)
        summary = load_summary(out / case / "summary.json")
        assert SUMMARY_KEYS <= set(summary)
        assert summary["case"] == case
        assert summary["scenario"]["start_minute"] == 360
        assert summary["scenario"]["end_minute"] == 390
        eq = summary["equilibrium"]
        assert {"slots_total", "slots_certified", "slots_cycled", "slots_maxiter"} <= set(eq)
        assert 0 <= eq["slots_certified"] <= eq["slots_total"]
        assert 0.0 <= summary["qos"] <= 1.0
        series = pd.read_parquet(out / case / "series.parquet")
        assert len(series) == 30
        assert series["minute"].tolist() == list(range(360, 390))
        assert pd.read_csv(out / case / "series.csv").shape == series.shape
        rides = pd.read_csv(out / case / "rides.csv")
        assert len(rides) == summary["ride_requests"]
        assert Scenario.from_toml(out / case / "scenario.toml").case == case
    comparison = pd.read_csv(out / "comparison.csv")
    assert comparison["case"].tolist() == ["bau", "case1"]
    assert {"qos", "pl_total", "rides_missed"} <= set(comparison.columns)
    assert sorted(p.name for p in (out / "plots").glob("*.png")) == [
        "compare_availability.png", "compare_missed_rides.png", "compare_power.png"]
    lines = stdout.splitlines()
    assert "QoS %" in lines[0] and "PL %" in lines[0]
    assert lines[2].split()[0] == "bau" and lines[3].split()[0] == "case1"
    assert str(out) in stdout and "plots" in stdout
    assert stderr == "", "--quiet must not print progress"


def test_single_case_no_plots_and_progress(tmp_path: Path,
                                           capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "r"
    code, stdout, stderr = run(
        ["run", "--case", "case2", "--willingness", "0.5", "--fleet", "30", "--seed", "3",
         "--start", "07:00", "--end", "07:20", "--no-plots", "--out", str(out)], capsys)
    assert code == 0, stderr
    assert not (out / "case2" / "plots").exists()
    assert not (out / "comparison.csv").exists()
    assert not (out / "bau").exists()
    summary = load_summary(out / "case2" / "summary.json")
    assert (summary["willingness"], summary["n_evs"], summary["seed"]) == (0.5, 30, 3)
    assert "case2" in stdout
    assert "20/20" in stderr or "min" in stderr  # the tqdm bar goes to stderr


def test_repeat_and_comma_cases(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "r"
    code, _, stderr = run(["run", "--quiet", "--no-plots", "--case", "fossil,bau",
                           "--case", "fossil", "--start", "06:00", "--end", "06:10",
                           "--out", str(out)], capsys)
    assert code == 0, stderr
    assert pd.read_csv(out / "comparison.csv")["case"].tolist() == ["fossil", "bau"]


def test_same_seed_same_outputs(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    args = ["run", "--quiet", "--no-plots", "--case", "case1", "--seed", "7", *SHORT]
    assert main([*args, "--out", str(tmp_path / "a")]) == 0
    assert main([*args, "--out", str(tmp_path / "b")]) == 0
    capsys.readouterr()
    for name in ("series.csv", "slots.csv", "rides.csv"):
        assert (tmp_path / "a/case1" / name).read_bytes() == (tmp_path / "b/case1" / name).read_bytes()


def test_multi_day_window(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "r"
    code, _, stderr = run(["run", "--quiet", "--no-plots", "--case", "bau", "--start", "23:50",
                           "--end", "24:10", "--out", str(out)], capsys)
    assert code == 0, stderr
    series = pd.read_csv(out / "bau" / "series.csv", dtype={"clock": str})
    assert series["minute"].iloc[-1] == 1449
    assert series["clock"].iloc[-1] == "00:09"


def test_scenario_round_trip(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "my.toml"
    code, _, stderr = run(["scenario", "--case", "case2", "--willingness", "0.75",
                           "--weather", "cloudy_pm", "--out", str(path)], capsys)
    assert code == 0, stderr
    written = Scenario.from_toml(path)
    assert (written.case, written.weather, written.willingness) == ("case2", "cloudy_pm", 0.75)
    assert written == Scenario(case="case2", weather="cloudy_pm", willingness=0.75)

    out = tmp_path / "r"
    code, _, stderr = run(["run", "--quiet", "--no-plots", "--scenario", str(path),
                                "--fleet", "40", *SHORT, "--out", str(out)], capsys)
    assert code == 0, stderr
    assert [p.name for p in out.iterdir() if p.is_dir()] == ["case2"], "the file's case runs"
    saved = Scenario.from_toml(out / "case2" / "scenario.toml")
    assert saved == written.replace(n_evs=40, start_minute=360, end_minute=390)
    assert load_summary(out / "case2" / "summary.json")["weather"] == "cloudy_pm"


def test_scenario_to_stdout(capsys: pytest.CaptureFixture[str]) -> None:
    code, stdout, _ = run(["scenario", "--case", "bau"], capsys)
    assert code == 0
    assert 'case = "bau"' in stdout
    assert "[fleet]" in stdout


def test_demand_and_pv_csv_inputs(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    demand_path = tmp_path / "demand.csv"
    minutes = np.array([360, 361, 361, 365, 370, 400])  # the last one is outside the window
    save_demand_csv(Demand(minutes, np.array([0, 1, 2, 3, 4, 5]), np.array([1, 2, 3, 4, 5, 6]),
                           source="test"), demand_path)
    pv_path = tmp_path / "pv.csv"
    pd.DataFrame({"solar": np.linspace(0.0, 200.0, 24)}).to_csv(pv_path, index=False)
    out = tmp_path / "r"
    argv = ["run", "--quiet", "--no-plots", "--case", "case1", *SHORT, "--demand",
            str(demand_path), "--pv", str(pv_path), "--pv-column", "solar", "--pv-normalize",
            "--out", str(out)]
    # A request outside the window is not simulated: a warning with the counts, and the
    # summary tells the requests read from those in the window.
    with pytest.warns(UserWarning, match="1 of 6 requests fall outside"):
        code, _, stderr = run(argv, capsys)
    assert code == 0, stderr
    counts = load_summary(out / "case1" / "summary.json")["requests"]
    assert counts["read"] == 6 and counts["in_window"] == 5
    save_demand_csv(Demand(minutes[:-1], np.arange(5), np.arange(1, 6), source="t"), demand_path)
    code, _, stderr = run(argv, capsys)
    assert code == 0, stderr
    summary = load_summary(out / "case1" / "summary.json")
    assert summary["ride_requests"] == 5 == summary["demand"]["requests"]
    assert summary["demand"]["source"] == "csv:demand.csv"
    assert summary["pv"]["source"] == "csv:pv.csv:solar"
    series = pd.read_csv(out / "case1" / "series.csv")
    assert series["ride_requests"].sum() == 5


@pytest.mark.parametrize(
    ("argv", "option"),
    [
        (["run", "--case", "taxi"], "--case"),
        (["run", "--case", "bau,,nope"], "--case"),
        (["run", "--start", "6am"], "--start"),
        (["run", "--end", "06:61"], "--end"),
        (["run", "--start", "08:00", "--end", "07:00"], "--end"),
        (["run", "--willingness", "1.5"], "--willingness"),
        (["run", "--fleet", "-3"], "--fleet"),
        (["run", "--seed", "-1"], "--seed"),
        (["run", "--demand", "MISSING/demand.csv"], "--demand"),
        (["run", "--demand", "DIR/trips.parquet"], "--date"),
        (["run", "--date", "2022-13-01"], "--date"),
        (["run", "--pv", "MISSING/pv.csv"], "--pv"),
        (["run", "--pv", "DIR/pv.csv", "--pv-column", "nope"], "--pv-column"),
        (["run", "--scenario", "MISSING/s.toml"], "--scenario"),
        (["run", "--scenario", "DIR/bad.toml"], "--scenario"),
        (["run", "--weather", "rainy"], "--weather"),
        (["run", "--fleet", "many"], "--fleet"),
        (["run", "--out", "DIR/pv.csv"], "--out"),
        (["scenario", "--case", "bau,case1"], "--case"),
        (["bogus"], "invalid choice"),
    ],
)
def test_bad_input_exit_2_names_option(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], argv: list[str], option: str
) -> None:
    (tmp_path / "trips.parquet").write_bytes(b"not parquet")
    (tmp_path / "bad.toml").write_text("case = 'bau'\nfleet_size = 3\n", encoding="utf-8")
    pd.DataFrame({"pv": np.zeros(24)}).to_csv(tmp_path / "pv.csv", index=False)
    argv = [a.replace("DIR", str(tmp_path)).replace("MISSING", str(tmp_path / "missing"))
            for a in argv]
    out = tmp_path / "out"
    if argv[0] == "run" and "--out" not in argv:
        # Later flags win in argparse: the tested ones come after these defaults.
        argv = [argv[0], "--out", str(out), "--quiet", "--no-plots",
                "--start", "06:00", "--end", "06:05", *argv[1:]]
    code, _, stderr = run(argv, capsys)
    assert code == 2
    assert option in stderr
    assert "Traceback" not in stderr
    assert not out.exists(), "nothing may be written on bad input"


def test_bad_scenario_file_names_field(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "s.toml"
    path.write_text("case = 'bau'\nwillingness = 3.0\n", encoding="utf-8")
    code, _, stderr = run(["run", "--scenario", str(path), "--out", str(tmp_path / "o")], capsys)
    assert code == 2
    assert "--scenario" in stderr and "willingness" in stderr


def test_help_exits_zero(capsys: pytest.CaptureFixture[str]) -> None:
    code, stdout, _ = run(["run", "--help"], capsys)
    assert code == 0
    assert "--willingness" in stdout and "bau,case1" in stdout


@pytest.mark.parametrize(
    ("text", "minute"), [("06:00", 360), ("6:05", 365), ("24:15", 1455), ("42:00", 2520),
                         ("00:00", 0)])
def test_parse_clock(text: str, minute: int) -> None:
    assert parse_clock(text) == minute


@pytest.mark.parametrize("text", ["6", "06:60", "-1:00", "06-00", "", "1000:00", "ab:cd"])
def test_parse_clock_rejects(text: str) -> None:
    with pytest.raises(CLIError, match="--end"):
        parse_clock(text, "--end")


def test_parse_cases() -> None:
    assert parse_cases(None) == ["bau", "case1"]
    assert parse_cases(["CASE2, bau", "case2"]) == ["case2", "bau"]
    with pytest.raises(CLIError, match="unknown case 'x'"):
        parse_cases(["x"])


def test_tlc_parquet_demand(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "trips.parquet"
    times = pd.to_datetime(["2022-03-01 06:01", "2022-03-01 06:02", "2022-03-01 06:02",
                            "2022-03-01 05:00", None, "2022-03-01 06:10"])
    pd.DataFrame({
        "tpep_pickup_datetime": times,
        "PULocationID": [12, 125, 1, 12, 12, 45],
        "DOLocationID": [125, 12, 12, 125, 125, 164],
    }).to_parquet(path)
    out = tmp_path / "r"
    argv = ["run", "--quiet", "--no-plots", "--case", "bau", *SHORT, "--demand", str(path),
            "--date", "2022-03-01", "--sample-fraction", "0.5", "--out", str(out)]
    code, _, stderr = run(argv, capsys)
    # At most 3 trips survive: an empty day is an error unless allowed.
    assert code == 2 and "--demand" in stderr and "--allow-empty" in stderr
    assert not out.exists()
    code, stdout, stderr = run([*argv, "--allow-empty"], capsys)
    assert code == 0, stderr
    assert "demand: 6 trips" in stdout and "outside window 1" in stdout
    summary = load_summary(out / "bau" / "summary.json")
    drops = summary["demand"]["drops"]
    assert drops["input_rows"] == 6
    assert drops["bad_timestamp"] == 1 and drops["outside_window"] == 1
    assert drops["outside_areas"] == 1
    assert drops["kept"] + drops["subsampled"] == 3
    assert summary["ride_requests"] == drops["kept"] == summary["demand"]["requests"]


def test_rerun_from_scenario_file_draws_the_same_tlc_sample(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    # The sub-sampling options are recorded in scenario.toml: a rerun from the file keeps the
    # same trips (before they were recorded, the rerun drew a Bernoulli 1/8 sample instead).
    rng = np.random.default_rng(3)
    n = 400
    minutes = rng.integers(0, 30, n)
    zones = np.array([12, 125, 45, 158, 79, 68, 107, 246, 164])
    path = tmp_path / "trips.parquet"
    pd.DataFrame({
        "tpep_pickup_datetime": pd.Timestamp("2022-03-01 06:00") + pd.to_timedelta(minutes, "m"),
        "PULocationID": zones[rng.integers(0, 9, n)],
        "DOLocationID": zones[rng.integers(0, 9, n)],
    }).to_parquet(path)
    first = tmp_path / "first"
    code, _, stderr = run(["run", "--quiet", "--no-plots", "--case", "bau", *SHORT, "--demand",
                           str(path), "--date", "2022-03-01", "--sampling", "paper-rounding",
                           "--sample-fraction", "0.5", "--out", str(first)], capsys)
    assert code == 0, stderr
    saved = Scenario.from_toml(first / "bau" / "scenario.toml")
    assert (saved.inputs.sampling, saved.inputs.sample_fraction) == ("paper-rounding", 0.5)
    again = tmp_path / "again"
    code, _, stderr = run(["run", "--quiet", "--no-plots", "--scenario",
                           str(first / "bau" / "scenario.toml"), "--out", str(again)], capsys)
    assert code == 0, stderr
    a = load_summary(first / "bau" / "summary.json")["demand"]
    b = load_summary(again / "bau" / "summary.json")["demand"]
    assert a["requests"] == b["requests"] == a["drops"]["kept"]
    assert a["drops"]["kept"] > 150  # about half of the 400 trips, not 1/8 of them
    pd.testing.assert_frame_equal(pd.read_csv(first / "bau" / "rides.csv"),
                                  pd.read_csv(again / "bau" / "rides.csv"))
    # a new --demand source drops the file's sampling options (they belong to the TLC file)
    csv = tmp_path / "day.csv"
    save_demand_csv(Demand(minute=np.array([361]), origin=np.array([0]),
                           destination=np.array([1])), csv)
    code, _, stderr = run(["run", "--quiet", "--no-plots", "--allow-empty", "--scenario",
                           str(first / "bau" / "scenario.toml"), "--demand", str(csv),
                           "--out", str(tmp_path / "csv")], capsys)
    assert code == 0, stderr


def test_pvlib_source(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "r"
    code, _, stderr = run(["run", "--quiet", "--no-plots", "--case", "case1", *SHORT,
                           "--pv", "pvlib", "--date", "2022-06-21", "--out", str(out)], capsys)
    assert code == 0, stderr
    summary = load_summary(out / "case1" / "summary.json")
    assert summary["pv"]["source"] == "pvlib:2022-06-21:sunny"
    preset = tmp_path / "p"
    assert main(["run", "--quiet", "--no-plots", "--case", "case1", *SHORT,
                 "--out", str(preset)]) == 0
    pv_a = pd.read_csv(out / "case1" / "series.csv")["pv_kw_total"]
    pv_b = pd.read_csv(preset / "case1" / "series.csv")["pv_kw_total"]
    assert not np.allclose(pv_a, pv_b)


def test_rerun_removes_stale_outputs(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "r"
    base = ["run", "--quiet", "--no-plots", "--start", "06:00", "--end", "06:05",
            "--out", str(out)]
    assert main([*base, "--case", "bau,case1"]) == 0
    assert (out / "comparison.csv").is_file()
    (out / "plots").mkdir()
    (out / "plots" / "compare_power.png").write_bytes(PNG_MAGIC)
    (out / "case1" / "plots").mkdir()
    (out / "case1" / "plots" / "soc.png").write_bytes(PNG_MAGIC)
    assert main([*base, "--case", "case1"]) == 0
    capsys.readouterr()
    assert not (out / "comparison.csv").exists()
    assert not (out / "plots" / "compare_power.png").exists()
    assert not (out / "case1" / "plots" / "soc.png").exists()
    # The folder holds one run: the earlier run's other case is gone too.
    assert sorted(p.name for p in out.iterdir()) == [".ridecharge-run", "case1"]
    assert not list(tmp_path.glob(".r.*")), "no temporary or old folder is left beside it"


def test_out_is_checked_before_simulating(tmp_path: Path,
                                          capsys: pytest.CaptureFixture[str]) -> None:
    import os

    base = ["run", "--quiet", "--no-plots", "--case", "bau", "--start", "06:00", "--end", "06:05"]
    other = tmp_path / "mine"
    other.mkdir()
    (other / "thesis.tex").write_text("precious")
    code, _, stderr = run([*base, "--out", str(other)], capsys)
    assert code == 2 and "--out" in stderr and "other files" in stderr
    assert (other / "thesis.tex").read_text() == "precious"
    if os.geteuid() != 0:  # root ignores permissions
        locked = tmp_path / "locked"
        locked.mkdir(mode=0o500)
        code, _, stderr = run([*base, "--out", str(locked / "r")], capsys)
        assert code == 2 and "--out" in stderr and len(stderr.strip().splitlines()) == 1
    code, _, stderr = run([*base, "--out", "/proc/ridecharge-test/r"], capsys)
    assert code == 2 and "--out" in stderr and len(stderr.strip().splitlines()) == 1
    code, _, stderr = run([*base, "--out", str(tmp_path / ("x" * 300))], capsys)
    assert code == 2 and "--out" in stderr and len(stderr.strip().splitlines()) == 1
