"""Fault injection (issue 13): every way a real input or a sweep can lie, made to happen.

Covers, per defect of the issue: sparse trip data and empty days (1), corrupt
results and index (2), killed main process (3), edited input files (4),
killed workers, timeouts, bad inputs and schedulers (5), full disk and
interrupted reruns of ``ridecharge run`` (6), and suspect inputs (7).
"""

from __future__ import annotations

import contextlib
import errno
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from ridecharge.analysis.sweep import (
    CorruptResultWarning,
    RunSpec,
    SchedulerError,
    SweepInputError,
    derive_seed,
    load_failures,
    load_results,
    make_grid,
    run_sweep,
)
from ridecharge.cli import main
from ridecharge.demand import PAPER_ZONE_AREAS, Demand, load_tlc_parquet, save_demand_csv

REPO = Path(__file__).resolve().parents[3]
SHORT = ["--start", "06:00", "--end", "06:30"]
ZONES = np.array(sorted(PAPER_ZONE_AREAS))


# ------------------------------------------------------------------ helpers
def fault_run(spec: RunSpec) -> dict[str, float]:
    """Toy run steered by files in the folder of its "ctl" override."""
    ctl = Path(dict(spec.overrides)["ctl"])
    once = ctl / f"die-once-{spec.replicate}"
    if once.exists():
        once.unlink()
        os._exit(9)
    if (ctl / f"die-{spec.replicate}").exists():
        os._exit(9)
    if (ctl / f"hang-{spec.replicate}").exists():
        time.sleep(60)
    delay = dict(spec.overrides).get("delay", 0.0)
    if delay:
        time.sleep(delay)
    rng = np.random.default_rng(spec.seed)
    return {"qos": float(rng.uniform(0.9, 1.0)), "rides_served": int(rng.integers(100, 200))}


def fault_specs(ctl: Path, n: int, **extra: object) -> list[RunSpec]:
    return [RunSpec("case1", "sunny", 0.0, 100, r, derive_seed(0, r),
                    {"ctl": str(ctl), **extra}) for r in range(n)]  # fmt: skip


def tlc_file(path: Path, minutes: np.ndarray, seed: int = 0) -> Path:
    rng = np.random.default_rng(seed)
    pd.DataFrame({
        "tpep_pickup_datetime": pd.Timestamp("2022-03-01") + pd.to_timedelta(minutes, "min"),
        "PULocationID": rng.choice(ZONES, minutes.size),
        "DOLocationID": rng.choice(ZONES, minutes.size),
    }).to_parquet(path)  # fmt: skip
    return path


def cli(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    code = main(argv)
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def run_files(results: Path) -> list[str]:
    return sorted(p.stem for p in (results / "runs").glob("*.parquet"))


# ------------------------------------------------- defect 1: sampling and empty days
def test_bernoulli_sampling_is_unbiased_on_sparse_data(tmp_path: Path) -> None:
    # 3 trips in every minute of 06:00-24:00: the paper's round(3/8) = 0 keeps nothing.
    minutes = np.repeat(np.arange(360, 1440), 3)
    path = tlc_file(tmp_path / "sparse.parquet", minutes)
    n, f = minutes.size, 1 / 8
    paper, report = load_tlc_parquet(path, date="2022-03-01", rng=0, sampling="paper-rounding")
    assert len(paper) == 0 and report.subsampled == n  # the defect, kept as an option
    kept = [len(load_tlc_parquet(path, date="2022-03-01", rng=seed)[0]) for seed in range(20)]
    # Each draw is Binomial(n, f): the mean of 20 is within 4 standard errors of n f.
    se = np.sqrt(n * f * (1 - f) / len(kept))
    assert abs(np.mean(kept) - n * f) < 4 * se
    assert all(abs(k - n * f) < 5 * np.sqrt(n * f * (1 - f)) for k in kept)
    # Hour by hour too (no minute-level rounding left): 180 trips per hour.
    demand, report = load_tlc_parquet(path, date="2022-03-01", rng=1)
    per_hour = np.bincount(demand.minute // 60 - 6, minlength=18)
    assert abs(per_hour.mean() - 180 * f) < 4 * np.sqrt(180 * f * (1 - f) / 18)
    assert report.kept + report.subsampled == n


def test_paper_rounding_bias_on_dense_minutes(tmp_path: Path) -> None:
    # 12 trips per minute: round(1.5) = 2 (+33 %); Bernoulli keeps 1.5 per minute on average.
    minutes = np.repeat(np.arange(360, 480), 12)
    path = tlc_file(tmp_path / "dense.parquet", minutes)
    paper, _ = load_tlc_parquet(path, date="2022-03-01", rng=0, sampling="paper-rounding")
    assert len(paper) == 2 * 120
    fair, _ = load_tlc_parquet(path, date="2022-03-01", rng=0)
    n, f = minutes.size, 1 / 8
    assert abs(len(fair) - n * f) < 4 * np.sqrt(n * f * (1 - f))


def test_run_prints_the_drop_report_and_refuses_an_empty_day(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tlc_file(tmp_path / "trips.parquet", np.array([361, 370, 380]))
    out = tmp_path / "r"
    argv = ["run", "--quiet", "--no-plots", "--case", "bau", *SHORT, "--demand", str(path),
            "--date", "2022-03-01", "--out", str(out)]
    code, stdout, stderr = cli(argv, capsys)
    assert code == 2 and stderr.count("\n") == 1 and "--allow-empty" in stderr
    assert not out.exists()
    code, stdout, stderr = cli([*argv, "--sample-fraction", "1", "--allow-empty"], capsys)
    assert code == 0, stderr
    assert "demand: 3 trips" in stdout and "kept 3" in stdout and "sampled out 0" in stdout
    summary = json.loads((out / "bau" / "summary.json").read_text())
    assert summary["demand"]["sampling"] == "bernoulli"
    assert summary["demand"]["requests"] == summary["ride_requests"] == 3
    code, _, stderr = cli([*argv, "--sample-fraction", "0"], capsys)
    assert code == 2 and "--sample-fraction" in stderr


# ------------------------------------------------- defect 2: corrupt results and index
def _truncate(path: Path) -> None:
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])


def test_truncated_result_is_reported_moved_aside_and_rerun(tmp_path: Path) -> None:
    ctl = tmp_path / "ctl"
    ctl.mkdir()
    specs = fault_specs(ctl, 4)
    results = tmp_path / "results"
    run_sweep(specs, results, workers=1, run_fn=fault_run, progress=False)
    reference = load_results(results)
    victim = results / "runs" / f"{specs[1].run_id}.parquet"
    _truncate(victim)
    # With an index in place, the truncated file is still noticed (its size changed).
    with pytest.warns(CorruptResultWarning, match=specs[1].run_id):
        frame = load_results(results)
    assert specs[1].run_id not in set(frame["run_id"]) and len(frame) == 3
    report = run_sweep(specs, results, workers=1, run_fn=fault_run, progress=False)
    assert (report.completed, report.skipped, len(report.corrupt)) == (1, 3, 1)
    assert list((results / "corrupt").iterdir())  # kept for inspection, never read
    pd.testing.assert_frame_equal(load_results(results).drop(columns="elapsed_s"),
                                  reference.drop(columns="elapsed_s"))


def fault_run_with_series(spec: RunSpec) -> tuple[dict[str, float], pd.DataFrame]:
    return fault_run(spec), pd.DataFrame({"minute": np.arange(4), "n_idle": [4, 3, 2, 1]})


def test_corrupt_series_reruns_its_run(tmp_path: Path) -> None:
    ctl = tmp_path / "ctl"
    ctl.mkdir()
    specs = fault_specs(ctl, 3)
    results = tmp_path / "results"
    run_sweep(specs, results, workers=1, run_fn=fault_run_with_series, progress=False)
    _truncate(results / "series" / f"{specs[2].run_id}.parquet")
    with pytest.warns(CorruptResultWarning, match="unreadable"):
        assert len(load_results(results)) == 2
    report = run_sweep(specs, results, workers=1, run_fn=fault_run_with_series,
                       progress=False)
    assert (report.completed, report.skipped) == (1, 2)
    series = pd.read_parquet(results / "series" / f"{specs[2].run_id}.parquet")
    assert series["n_idle"].tolist() == [4, 3, 2, 1]


def test_a_bit_flip_that_still_parses_fails_the_checksum(tmp_path: Path) -> None:
    ctl = tmp_path / "ctl"
    ctl.mkdir()
    specs = fault_specs(ctl, 2)
    results = tmp_path / "results"
    run_sweep(specs, results, workers=1, run_fn=fault_run, progress=False)
    victim = results / "runs" / f"{specs[0].run_id}.parquet"
    import pyarrow.parquet as pq

    table = pq.read_table(victim)
    row = table.to_pylist()[0]
    row["qos"] = 0.5  # a plausible, wrong value written with the old checksum kept
    import pyarrow as pa

    forged = pa.Table.from_pylist([row]).replace_schema_metadata(table.schema.metadata)
    pq.write_table(forged, victim)
    (results / "index.parquet").unlink()
    with pytest.warns(CorruptResultWarning, match="checksum"):
        assert len(load_results(results)) == 1


def test_truncated_index_and_failure_record(tmp_path: Path) -> None:
    ctl = tmp_path / "ctl"
    ctl.mkdir()
    (ctl / "die-2").touch()
    specs = fault_specs(ctl, 4)
    results = tmp_path / "results"
    first = run_sweep(specs, results, workers=1, run_fn=fault_run, progress=False,
                      max_retries=0)
    assert first.failed_ids == (specs[2].run_id,)
    _truncate(results / "index.parquet")
    _truncate(results / "failed" / f"{specs[2].run_id}.json")
    (ctl / "die-2").unlink()
    # No crash: the index is rebuilt, the unreadable record moved aside and its run rerun.
    report = run_sweep(specs, results, workers=1, run_fn=fault_run, progress=False)
    assert (report.completed, report.skipped, report.failed) == (1, 3, 0)
    assert any("index.parquet" in line for line in report.corrupt)
    assert any("failed/" in line for line in report.corrupt)
    assert len(load_results(results)) == 4 and load_failures(results).empty


# ------------------------------------------------- defect 4: edited inputs
def test_editing_the_demand_file_in_place_reruns(tmp_path: Path) -> None:
    path = tmp_path / "demand.csv"
    minutes = np.arange(360, 400, 2)
    save_demand_csv(Demand(minutes, minutes % 9, (minutes + 1) % 9), path)
    kwargs = {"fleet_sizes": 10, "fixed": {"end_minute": 400}, "demand": str(path)}
    specs = make_grid("case1", **kwargs)
    results = tmp_path / "results"
    first = run_sweep(specs, results, workers=1, progress=False)
    assert first.completed == 1
    before = load_results(results)["ride_requests"].tolist()
    save_demand_csv(Demand(minutes[:12], minutes[:12] % 9, (minutes[:12] + 1) % 9), path)
    edited = make_grid("case1", **kwargs)
    assert edited[0].run_id != specs[0].run_id
    again = run_sweep(edited, results, workers=1, progress=False)
    assert (again.completed, again.skipped) == (1, 0)
    after = load_results(results, run_ids=[edited[0].run_id])["ride_requests"].tolist()
    assert before == [20] and after == [12]
    # Specs planned before the edit do not run on the new content.
    with pytest.raises(SweepInputError, match="changed since"):
        run_sweep(specs, tmp_path / "other", workers=1, progress=False)


# ------------------------------------------------- defect 5: faults classified
def test_a_worker_that_dies_once_is_retried_not_failed(tmp_path: Path) -> None:
    ctl = tmp_path / "ctl"
    ctl.mkdir()
    (ctl / "die-once-1").touch()
    (ctl / "die-3").touch()
    specs = fault_specs(ctl, 5)
    report = run_sweep(specs, tmp_path / "r", workers=2, run_fn=fault_run, progress=False,
                       max_retries=2)
    assert report.failed_ids == (specs[3].run_id,)
    assert report.completed == 4 and report.retried >= 2
    failure = load_failures(tmp_path / "r").iloc[0]
    assert failure["kind"] == "worker-died" and "3 times" in failure["error"]
    assert "--retry-failed" in report.summary()


def test_a_hung_run_times_out_and_the_others_finish(tmp_path: Path) -> None:
    ctl = tmp_path / "ctl"
    ctl.mkdir()
    (ctl / "hang-0").touch()
    specs = fault_specs(ctl, 3)
    t0 = time.monotonic()
    report = run_sweep(specs, tmp_path / "r", workers=2, run_fn=fault_run, progress=False,
                       timeout=1.0, max_retries=1)
    assert time.monotonic() - t0 < 30
    assert report.failed_ids == (specs[0].run_id,) and report.completed == 2
    failure = load_failures(tmp_path / "r").iloc[0]
    assert failure["kind"] == "timeout" and "2 times" in failure["error"]


def test_bad_demand_fails_once_before_the_sweep_with_the_run_message(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bad = tmp_path / "bad.csv"
    bad.write_text("minute,origin\n360,1\n")
    specs = make_grid("case1", fleet_sizes=10, fixed={"end_minute": 400}, demand=str(bad),
                      validate=False)
    results = tmp_path / "results"
    with pytest.raises(SweepInputError) as caught:
        run_sweep(specs, results, workers=1, progress=False)
    assert caught.value.option == "--demand" and "destination" in caught.value.message
    assert run_files(results) == [] and load_failures(results).empty
    code, _, stderr = cli(["run", "--quiet", "--no-plots", "--case", "case1", "--start",
                           "06:00", "--end", "06:40", "--demand", str(bad), "--out",
                           str(tmp_path / "out")], capsys)
    assert code == 2
    assert stderr.strip() == f"ridecharge run: error: --demand: {caught.value.message}"


def test_unreachable_and_malformed_scheduler_are_one_line_errors(tmp_path: Path) -> None:
    pytest.importorskip("distributed")
    specs = fault_specs(tmp_path, 1)
    t0 = time.monotonic()
    with pytest.raises(SchedulerError, match="cannot reach") as caught:
        run_sweep(specs, tmp_path / "r", scheduler="tcp://127.0.0.1:9", run_fn=fault_run,
                  progress=False, connect_timeout=1.0)
    assert time.monotonic() - t0 < 15 and "\n" not in str(caught.value)
    with pytest.raises(SweepInputError, match="local process pool"):
        run_sweep(specs, tmp_path / "r", scheduler="local", timeout=5, run_fn=fault_run,
                  progress=False)
    with pytest.raises(SchedulerError, match="not a scheduler address"):
        run_sweep(specs, tmp_path / "r", scheduler="nonsense", run_fn=fault_run,
                  progress=False)


def test_killed_dask_scheduler_ends_the_sweep_without_failures(tmp_path: Path) -> None:
    distributed = pytest.importorskip("distributed")
    import threading

    ctl = tmp_path / "ctl"
    ctl.mkdir()
    specs = fault_specs(ctl, 8, delay=0.3)
    results = tmp_path / "results"
    cluster = distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                                       dashboard_address=None)  # fmt: skip

    def kill_when_started() -> None:
        deadline = time.monotonic() + 30
        while not run_files(results) and time.monotonic() < deadline:
            time.sleep(0.05)
        cluster.sync(cluster.scheduler.close)

    killer = threading.Thread(target=kill_when_started)
    killer.start()
    try:
        with pytest.raises(SchedulerError, match="lost the Dask scheduler"):
            run_sweep(specs, results, scheduler=cluster.scheduler_address, run_fn=fault_run,
                      progress=False, connect_timeout=2.0)
    finally:
        killer.join()
        with contextlib.suppress(Exception):  # its scheduler is gone: do not wait for it
            cluster.close(timeout=1)
    done = run_files(results)
    assert 1 <= len(done) < 8 and load_failures(results).empty
    report = run_sweep(specs, results, workers=2, run_fn=fault_run, progress=False)
    assert report.skipped == len(done) and report.completed == 8 - len(done) and report.ok


# ------------------------------------------------- defect 3: clean shutdown
def _descendants(pid: int) -> list[int]:
    psutil = pytest.importorskip("psutil")
    try:
        return [p.pid for p in psutil.Process(pid).children(recursive=True)]
    except psutil.NoSuchProcess:
        return []


def _alive(pids: list[int]) -> list[int]:
    import psutil

    out = []
    for pid in pids:
        try:
            if psutil.Process(pid).status() != psutil.STATUS_ZOMBIE:
                out.append(pid)
        except psutil.NoSuchProcess:
            pass
    return out


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGKILL, signal.SIGINT])
def test_killing_the_main_process_leaves_no_orphan(tmp_path: Path, sig: int) -> None:
    pytest.importorskip("psutil")
    script = (
        "from pathlib import Path\n"
        "from ridecharge.analysis.sweep import run_sweep\n"
        "from tests.ridecharge.analysis.test_faults import fault_run, fault_specs\n"
        "if __name__ == '__main__':\n"
        f"    specs = fault_specs(Path({str(tmp_path)!r}), 6, delay=20)\n"
        f"    run_sweep(specs, {str(tmp_path / 'r')!r}, workers=2, run_fn=fault_run,\n"
        "              progress=False)\n"
    )
    proc = subprocess.Popen([sys.executable, "-c", script], cwd=REPO,
                            env={**os.environ, "PYTHONPATH": str(REPO)},
                            stderr=subprocess.DEVNULL)  # fmt: skip
    try:
        deadline = time.monotonic() + 60
        # forkserver, resource tracker and two workers
        while len(_descendants(proc.pid)) < 4:
            assert time.monotonic() < deadline, "the sweep did not start its workers"
            assert proc.poll() is None
            time.sleep(0.1)
        time.sleep(0.5)
        family = _descendants(proc.pid)
        proc.send_signal(sig)
        proc.wait(timeout=30)
        deadline = time.monotonic() + 10
        while _alive(family) and time.monotonic() < deadline:
            time.sleep(0.1)
        assert _alive(family) == [], f"orphans after signal {sig}"
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


# ------------------------------------------------- defect 6: atomic run outputs
def test_full_disk_leaves_the_previous_run_intact(
        tmp_path: Path, capsys: pytest.CaptureFixture[str],
        monkeypatch: pytest.MonkeyPatch) -> None:
    out = tmp_path / "r"
    argv = ["run", "--quiet", "--no-plots", "--case", "bau,case1", "--start", "06:00", "--end",
            "06:05", "--out", str(out)]
    assert cli(argv, capsys)[0] == 0
    before = {p.relative_to(out): p.read_bytes() for p in out.rglob("*") if p.is_file()}
    real = pd.DataFrame.to_csv

    def disk_full(self: pd.DataFrame, path: object = None, *args: object, **kw: object) -> object:
        if path is not None and str(path).endswith("rides.csv"):
            Path(str(path)).write_bytes(b"minute,origin\n36")  # a partial write, then ENOSPC
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        return real(self, path, *args, **kw)

    monkeypatch.setattr(pd.DataFrame, "to_csv", disk_full)
    code, _, stderr = cli([*argv[:4], "case1", *argv[5:]], capsys)
    assert code == 2 and "--out" in stderr and "No space left" in stderr
    after = {p.relative_to(out): p.read_bytes() for p in out.rglob("*") if p.is_file()}
    assert after == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r"]  # no partial folder beside it


def test_interrupted_rerun_leaves_one_complete_run(
        tmp_path: Path, capsys: pytest.CaptureFixture[str],
        monkeypatch: pytest.MonkeyPatch) -> None:
    from ridecharge import cli as cli_module

    out = tmp_path / "r"
    argv = ["run", "--quiet", "--no-plots", "--start", "06:00", "--end", "06:05", "--out",
            str(out)]
    assert cli([*argv, "--case", "bau,case1"], capsys)[0] == 0
    before = sorted(str(p.relative_to(out)) for p in out.rglob("*"))
    real = cli_module._write_case
    calls = []

    def interrupted(*args: object, **kwargs: object) -> object:
        calls.append(1)
        if len(calls) == 2:
            raise KeyboardInterrupt
        return real(*args, **kwargs)

    monkeypatch.setattr(cli_module, "_write_case", interrupted)
    assert cli([*argv, "--case", "fossil,case2"], capsys)[0] == 130
    assert sorted(str(p.relative_to(out)) for p in out.rglob("*")) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r"]


# ------------------------------------------------- defect 7: suspect inputs
def _header_only(tmp: Path) -> list[str]:
    path = tmp / "empty.csv"
    path.write_text("minute,origin,destination\n")
    return ["--demand", str(path)]


def _no_trips_that_day(tmp: Path) -> list[str]:
    path = tlc_file(tmp / "other_day.parquet", np.arange(360, 400) + 1440)
    return ["--demand", str(path), "--date", "2022-03-01", "--sample-fraction", "1"]


def _zero_rows(tmp: Path) -> list[str]:
    path = tlc_file(tmp / "zero.parquet", np.zeros(0, dtype=np.int64))
    return ["--demand", str(path), "--date", "2022-03-01"]


def _huge_minute(tmp: Path) -> list[str]:
    path = tmp / "huge.csv"
    path.write_text("minute,origin,destination\n360,1,2\n1e30,1,2\n")
    return ["--demand", str(path)]


def _outside_window(tmp: Path) -> list[str]:
    path = tmp / "late.csv"
    path.write_text("minute,origin,destination\n"
                    + "".join(f"{2000 + k},1,2\n" for k in range(6)))
    return ["--demand", str(path)]


def _huge_window(tmp: Path) -> list[str]:
    return ["--end", "999:00"]


@pytest.mark.parametrize(("make", "option", "words"), [
    (_header_only, "--demand", "only 0 requests"),
    (_no_trips_that_day, "--demand", "'outside_window': 40"),
    (_zero_rows, "--demand", "only 0 requests"),
    (_huge_minute, "--demand", "out-of-range value"),
    (_outside_window, "--demand", "none of the 6 requests lies in the simulated window"),
    (_huge_window, "--end", "longer than"),
])  # fmt: skip
def test_suspect_inputs_exit_2_naming_the_field(
        tmp_path: Path, capsys: pytest.CaptureFixture[str], make: object, option: str,
        words: str) -> None:
    inputs = tmp_path / "in"
    inputs.mkdir()
    extra = make(inputs)  # type: ignore[operator]
    out = tmp_path / "out"
    argv = ["run", "--quiet", "--no-plots", "--case", "bau", "--start", "06:00", "--end",
            "06:30", *extra, "--out", str(out)]
    code, _, stderr = cli(argv, capsys)
    assert code == 2, stderr
    lines = stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"ridecharge run: error: {option}:")
    assert words in lines[0]
    assert not out.exists() and sorted(p.name for p in tmp_path.iterdir()) == ["in"]


def test_sweep_commands_report_bad_inputs_and_schedulers_in_one_line(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bad = tmp_path / "bad.csv"
    bad.write_text("minute,origin\n360,1\n")
    base = ["table", "--seeds", "1", "--fleet", "10", "--set", "end_minute=380", "--quiet",
            "--out", str(tmp_path / "t")]
    code, _, stderr = cli([*base, "--demand", str(bad)], capsys)
    assert code == 2 and stderr.count("\n") == 1
    assert stderr.startswith("ridecharge table: error: --demand:") and "destination" in stderr
    assert not list((tmp_path / "t" / "results" / "failed").glob("*.json"))
    code, _, stderr = cli([*base, "--timeout", "-1"], capsys)
    assert code == 2 and "--timeout" in stderr
    pytest.importorskip("distributed")
    t0 = time.monotonic()
    code, _, stderr = cli([*base, "--scheduler", "tcp://127.0.0.1:9"], capsys)
    assert code == 2 and stderr.count("\n") == 1 and "--scheduler" in stderr
    assert time.monotonic() - t0 < 20


def test_a_huge_window_in_a_sweep_fails_when_planned() -> None:
    from gnep.exceptions import InvalidInputError

    with pytest.raises(InvalidInputError, match="end_minute"):
        make_grid("case1", fixed={"end_minute": 10**9})
