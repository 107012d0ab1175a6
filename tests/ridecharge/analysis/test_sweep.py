"""Tests of ridecharge.analysis.sweep: grid, seeds, run ids, runner, crash tolerance, resume, storage."""

from __future__ import annotations

import ctypes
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

from gnep.exceptions import InvalidInputError
from ridecharge.analysis import sweep
from ridecharge.analysis.sweep import (
    SPEC_COLUMNS,
    RunSpec,
    check_n_seeds,
    derive_seed,
    load_failures,
    load_results,
    make_grid,
    run_sweep,
)

REPO = Path(__file__).resolve().parents[3]


# ------------------------------------------------------------------ toy run functions
# Module-level so that worker processes can unpickle them. A spec's behaviour is
# steered by files in the folder named by its "ctl" override, so a test can
# change it between two sweeps over the same specs.
def toy_run(spec: RunSpec) -> dict[str, float]:
    """Deterministic metrics from the seed; fails, exits or segfaults on request."""
    ctl = Path(dict(spec.overrides)["ctl"])
    if (ctl / f"raise-{spec.replicate}").exists():
        raise RuntimeError(f"toy failure of replicate {spec.replicate}")
    if (ctl / f"exit-{spec.replicate}").exists():
        os._exit(7)
    if (ctl / f"segv-{spec.replicate}").exists():
        ctypes.string_at(0)
    delay = dict(spec.overrides).get("delay", 0.0)
    if delay:
        time.sleep(delay)
    rng = np.random.default_rng(spec.seed)
    return {"qos": float(rng.uniform(0.9, 1.0)), "pl_total": float(rng.uniform(0.2, 0.5)),
            "rides_served": int(rng.integers(100, 200)), "label": f"r{spec.replicate}"}


def toy_with_series(spec: RunSpec) -> tuple[dict[str, float], pd.DataFrame]:
    metrics = toy_run(spec)
    return metrics, pd.DataFrame({"minute": np.arange(3), "n_idle": [5, 4, 3]})


def toy_not_a_mapping(spec: RunSpec) -> list[int]:
    return [1, 2]


def toy_bad_metric(spec: RunSpec) -> dict[str, object]:
    return {"qos": [1, 2]}


def toy_specs(ctl: Path, n: int = 6, **extra: object) -> list[RunSpec]:
    return [RunSpec("case1", "sunny", 0.0, 100, r, derive_seed(0, r),
                    {"ctl": str(ctl), **extra}) for r in range(n)]


def finished_ids(results: Path) -> list[str]:
    return sorted(p.stem for p in (results / "runs").glob("*.parquet"))


def metric_frame(results: Path) -> pd.DataFrame:
    frame = load_results(results).drop(columns=["elapsed_s"])
    return frame.sort_values("run_id").reset_index(drop=True)


# ------------------------------------------------------------------ seeds and ids
def test_derive_seed_is_deterministic_and_distinct() -> None:
    seeds = [derive_seed(0, r) for r in range(50)]
    assert seeds == [derive_seed(0, r) for r in range(50)]
    assert len(set(seeds)) == 50
    assert derive_seed(1, 0) != derive_seed(0, 0)
    expected = int(np.random.SeedSequence(0, spawn_key=(3,)).generate_state(1, np.uint32)[0])
    assert derive_seed(0, 3) == expected
    config = {"case": "case2", "weather": "sunny"}
    assert derive_seed(0, 3, config) == derive_seed(0, 3, dict(config))
    assert derive_seed(0, 3, config) != derive_seed(0, 3, {**config, "case": "case1"})
    with pytest.raises(ValueError, match="replicate"):
        derive_seed(0, -1)
    with pytest.raises(ValueError, match="base_seed"):
        derive_seed(-2, 0)


def test_run_id_is_stable_and_order_free() -> None:
    a = RunSpec("case2", "cloudy_am", 0.75, 100, 4, 123, {"end_minute": 720, "fast_charging": True})
    b = RunSpec("case2", "cloudy_am", 0.75, 100, 9, 123, (("fast_charging", True),
                                                          ("end_minute", 720)))
    assert a.run_id == b.run_id  # the replicate index is a label, the seed is the identity
    assert len(a.run_id) == 12 and int(a.run_id, 16) >= 0
    assert a.overrides == (("end_minute", 720), ("fast_charging", True))
    # Pinned: run ids must not change between versions, or resumes would rerun everything.
    assert RunSpec("case1", "sunny", 0.0, 100, 0, 0).run_id == "65c56b40e932"
    assert RunSpec("case1", "sunny", 0.0, 100, 0, 1).run_id != RunSpec(
        "case1", "sunny", 0.0, 100, 0, 0).run_id
    assert RunSpec.from_row(a.to_row()) == a
    assert list(a.to_row()) == list(SPEC_COLUMNS)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"case": "case3"}, "case"),
        ({"weather": "rainy"}, "weather"),
        ({"willingness": 1.5}, "willingness"),
        ({"n_evs": -1}, "n_evs"),
        ({"seed": 1.5}, "seed"),
        ({"overrides": {"seed": 3}}, "grid axis"),
        ({"overrides": {"fleet__n_evs": 3}}, "n_evs"),
        ({"overrides": {"x": float("nan")}}, "finite"),
        ({"overrides": {"x": object()}}, "JSON"),
    ],
)
def test_runspec_rejects_bad_values(kwargs: dict, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        RunSpec(**kwargs)


def test_make_grid_counts_collapses_willingness_and_uses_common_seeds() -> None:
    specs = make_grid(["bau", "case1", "case2"], ["sunny", "cloudy_pm"], [1.0, 0.5],
                      fleet_sizes=[100, 135], seeds=3)
    # bau and case1: 2 weathers x 2 fleets; case2: x 2 shares; all x 3 seeds
    assert len(specs) == (2 * 2 + 2 * 2 + 2 * 2 * 2) * 3
    assert len({s.run_id for s in specs}) == len(specs)
    assert {s.willingness for s in specs if s.case != "case2"} == {0.0}
    by_rep = {}
    for s in specs:
        by_rep.setdefault(s.replicate, set()).add(s.seed)
    assert all(len(seeds) == 1 for seeds in by_rep.values())  # common random numbers
    assert by_rep[2] == {derive_seed(0, 2)}
    independent = make_grid(["bau", "case1"], seeds=2, common_random_numbers=False)
    assert len({s.seed for s in independent}) == 4


def test_make_grid_vary_fixed_and_validation() -> None:
    specs = make_grid("case1", seeds=[5, 7], vary={"fast_charging": [False, True]},
                      fixed={"end_minute": 600})
    assert len(specs) == 4
    assert {s.replicate for s in specs} == {5, 7}
    assert all(dict(s.overrides)["end_minute"] == 600 for s in specs)
    assert {dict(s.overrides)["fast_charging"] for s in specs} == {False, True}
    scenario = specs[-1].scenario()
    assert scenario.end_minute == 600 and scenario.seed == specs[-1].seed
    with pytest.raises(InvalidInputError, match="no_such_field"):
        make_grid("case1", fixed={"no_such_field": 1})
    with pytest.raises(ValueError, match="both"):
        make_grid("case1", vary={"end_minute": [600]}, fixed={"end_minute": 700})
    with pytest.raises(ValueError, match="weathers"):
        make_grid("case1", weathers=[])


# ------------------------------------------------------------------ runner
def test_failures_are_recorded_skipped_and_retried(tmp_path: Path) -> None:
    ctl = tmp_path / "ctl"
    ctl.mkdir()
    (ctl / "raise-1").touch()
    (ctl / "raise-4").touch()
    specs = toy_specs(ctl)
    results = tmp_path / "results"
    report = run_sweep(specs, results, workers=2, run_fn=toy_run, progress=False)
    assert (report.total, report.completed, report.failed) == (6, 4, 2)
    failed = {specs[1].run_id, specs[4].run_id}
    assert set(report.failed_ids) == failed and not report.ok
    failures = load_failures(results)
    assert set(failures["run_id"]) == failed
    assert failures["error"].str.contains("toy failure").all()
    assert failures["traceback"].str.contains("RuntimeError").all()
    assert (failures["kind"] == "exception").all()
    # Resume: nothing left to do without retry_failed.
    again = run_sweep(specs, results, workers=2, run_fn=toy_run, progress=False)
    # "skipped" counts finished runs only; the failed ones are counted apart, with the fix.
    assert (again.skipped, again.skipped_failed, again.completed, again.failed,
            again.backend) == (4, 2, 0, 0, "none")
    assert not again.ok and "--retry-failed" in again.summary()
    # Fix the cause, retry: exactly the full set, once.
    (ctl / "raise-1").unlink()
    (ctl / "raise-4").unlink()
    retry = run_sweep(specs, results, workers=2, run_fn=toy_run, progress=False,
                      retry_failed=True)
    assert (retry.skipped, retry.completed, retry.failed) == (4, 2, 0)
    frame = load_results(results)
    assert sorted(frame["run_id"]) == sorted(s.run_id for s in specs)
    assert load_failures(results).empty
    assert frame["label"].tolist() == [f"r{s.replicate}" for s in
                                       sorted(specs, key=lambda s: s.run_id)]


def test_worker_crash_loses_only_its_run(tmp_path: Path) -> None:
    ctl = tmp_path / "ctl"
    ctl.mkdir()
    (ctl / "exit-2").touch()
    (ctl / "segv-5").touch()
    specs = toy_specs(ctl, n=8)
    results = tmp_path / "results"
    report = run_sweep(specs, results, workers=2, run_fn=toy_run, progress=False)
    crashed = {specs[2].run_id, specs[5].run_id}
    assert set(report.failed_ids) == crashed
    assert set(finished_ids(results)) == {s.run_id for s in specs} - crashed
    failures = load_failures(results)
    assert (failures["kind"] == "worker-died").all()
    assert failures["error"].str.contains("died").all()
    (ctl / "exit-2").unlink()
    (ctl / "segv-5").unlink()
    retry = run_sweep(specs, results, workers=2, run_fn=toy_run, progress=False,
                      retry_failed=True)
    assert retry.completed == 2 and retry.ok
    assert finished_ids(results) == sorted(s.run_id for s in specs)


def test_one_and_two_workers_give_identical_results(tmp_path: Path) -> None:
    ctl = tmp_path / "ctl"
    ctl.mkdir()
    specs = toy_specs(ctl, n=10)
    run_sweep(specs, tmp_path / "one", workers=1, run_fn=toy_run, progress=False)
    run_sweep(specs[::-1], tmp_path / "two", workers=2, run_fn=toy_run, progress=False)
    pd.testing.assert_frame_equal(metric_frame(tmp_path / "one"), metric_frame(tmp_path / "two"))


def test_real_simulation_is_worker_count_independent(tmp_path: Path) -> None:
    specs = make_grid(["case1", "case2"], "sunny", 0.75, fleet_sizes=20, seeds=2,
                      fixed={"end_minute": 400})
    one = run_sweep(specs, tmp_path / "one", workers=1, progress=False, keep_series=True)
    two = run_sweep(specs, tmp_path / "two", workers=2, progress=False)
    assert one.ok and two.ok, load_failures(tmp_path / "one")["error"].tolist()
    a, b = metric_frame(tmp_path / "one"), metric_frame(tmp_path / "two")
    pd.testing.assert_frame_equal(a, b)
    assert {"qos", "pl_total", "pl_per_station", "rides_served"} <= set(a.columns)
    assert a["qos"].between(0, 1).all()
    series = pd.read_parquet(tmp_path / "one" / "series" / f"{specs[0].run_id}.parquet")
    assert len(series) == 40 and "n_idle" in series


def test_killed_sweep_resumes_to_the_full_set_once(tmp_path: Path) -> None:
    ctl = tmp_path / "ctl"
    ctl.mkdir()
    results = tmp_path / "results"
    script = (
        "import sys\n"
        "from pathlib import Path\n"
        "from ridecharge.analysis.sweep import run_sweep\n"
        "from tests.ridecharge.analysis.test_sweep import toy_run, toy_specs\n"
        "if __name__ == '__main__':\n"
        f"    specs = toy_specs(Path({str(ctl)!r}), n=16, delay=0.15)\n"
        f"    run_sweep(specs, {str(results)!r}, workers=2, run_fn=toy_run, progress=False)\n"
    )
    proc = subprocess.Popen([sys.executable, "-c", script], cwd=REPO, start_new_session=True,
                            env={**os.environ, "PYTHONPATH": str(REPO)})
    deadline = time.monotonic() + 60
    while len(finished_ids(results)) < 4:
        assert time.monotonic() < deadline, "the sweep made no progress"
        assert proc.poll() is None, "the sweep ended before it could be killed"
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    done = finished_ids(results)
    assert 4 <= len(done) < 16
    for run_id in done:  # every visible file is complete
        assert len(pd.read_parquet(results / "runs" / f"{run_id}.parquet")) == 1
    specs = toy_specs(ctl, n=16, delay=0.15)
    report = run_sweep(specs, results, workers=2, run_fn=toy_run, progress=False)
    assert report.skipped == len(done) and report.completed == 16 - len(done)
    frame = load_results(results)
    assert sorted(frame["run_id"]) == sorted(s.run_id for s in specs)
    assert not list((results / "runs").glob(".*"))  # the killed writer's leftovers are gone
    run_sweep(specs, tmp_path / "clean", workers=2, run_fn=toy_run, progress=False)
    pd.testing.assert_frame_equal(metric_frame(results), metric_frame(tmp_path / "clean"))


# ------------------------------------------------------------------ storage
def test_atomic_write_never_exposes_a_partial_file(tmp_path: Path) -> None:
    target = tmp_path / "x.parquet"

    def partial(path: Path) -> None:
        path.write_bytes(b"PAR1 half a file")
        raise OSError("disk full")

    with pytest.raises(OSError, match="disk full"):
        sweep._atomic_write(target, partial)
    assert not target.exists() and list(tmp_path.iterdir()) == []
    sweep._atomic_write(target, lambda p: p.write_text("v1"))
    with pytest.raises(OSError):
        sweep._atomic_write(target, partial)
    assert target.read_text() == "v1" and list(tmp_path.iterdir()) == [target]


def test_load_results_ignores_temporary_files_and_stale_index(tmp_path: Path) -> None:
    ctl = tmp_path / "ctl"
    ctl.mkdir()
    specs = toy_specs(ctl, n=3)
    results = tmp_path / "results"
    run_sweep(specs[:2], results, workers=1, run_fn=toy_run, progress=False)
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    junk = results / "runs" / f".abc.parquet.{dead.pid}.tmp"
    junk.write_bytes(b"partial")
    assert len(load_results(results)) == 2
    # A run file written after the index (e.g. by a killed sweep): the index is stale.
    outcome = sweep._execute(toy_run, specs[2])
    sweep._write_outcome(results, specs[2], outcome)
    assert sorted(load_results(results)["run_id"]) == sorted(s.run_id for s in specs)
    assert list(load_results(results, run_ids=[specs[0].run_id])["run_id"]) == [specs[0].run_id]
    run_sweep(specs, results, workers=1, run_fn=toy_run, progress=False)
    assert not junk.exists()
    with pytest.raises(FileNotFoundError, match="run a sweep"):
        load_results(tmp_path / "nowhere")


def test_series_and_bad_outputs(tmp_path: Path) -> None:
    ctl = tmp_path / "ctl"
    ctl.mkdir()
    specs = toy_specs(ctl, n=2)
    run_sweep(specs, tmp_path / "s", workers=1, run_fn=toy_with_series, progress=False)
    series = pd.read_parquet(tmp_path / "s" / "series" / f"{specs[0].run_id}.parquet")
    assert series["n_idle"].tolist() == [5, 4, 3]
    report = run_sweep(specs, tmp_path / "bad", workers=1, run_fn=toy_not_a_mapping,
                       progress=False)
    assert report.failed == 2
    assert load_failures(tmp_path / "bad")["error"].str.contains("mapping").all()
    report = run_sweep(specs, tmp_path / "worse", workers=1, run_fn=toy_bad_metric,
                       progress=False)
    failures = load_failures(tmp_path / "worse")
    assert report.failed == 2 and (failures["kind"] == "store").all()
    record = json.loads((tmp_path / "worse" / "failed" / f"{specs[0].run_id}.json").read_text())
    assert RunSpec(**{k: record["spec"][k] for k in ("case", "weather", "willingness", "n_evs",
                                                      "replicate", "seed")},
                   overrides=record["spec"]["overrides"]) == specs[0]


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [({"workers": 0}, "workers"), ({"scheduler": " "}, "scheduler"),
     ({"mp_context": "teleport"}, "mp_context")],
)
def test_run_sweep_rejects_bad_options(tmp_path: Path, kwargs: dict, match: str) -> None:
    specs = toy_specs(tmp_path, n=1)
    with pytest.raises(ValueError, match=match):
        run_sweep(specs, tmp_path / "r", run_fn=toy_run, progress=False, **kwargs)


def test_missing_dask_gives_install_hint(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "distributed", None)
    with pytest.raises(ImportError, match=r"ridecharge\[dask\]"):
        run_sweep(toy_specs(tmp_path, n=1), tmp_path / "r", scheduler="local",
                  run_fn=toy_run, progress=False)


def test_dask_scheduler_gives_the_same_results(tmp_path: Path) -> None:
    distributed = pytest.importorskip("distributed")
    ctl = tmp_path / "ctl"
    ctl.mkdir()
    (ctl / "raise-3").touch()
    specs = toy_specs(ctl, n=5)
    with distributed.LocalCluster(n_workers=1, threads_per_worker=2, processes=False,
                                  dashboard_address=None) as cluster:
        report = run_sweep(specs, tmp_path / "dask", scheduler=cluster.scheduler_address,
                           run_fn=toy_run, progress=False)
    assert report.backend == "dask" and report.failed_ids == (specs[3].run_id,)
    run_sweep(specs, tmp_path / "pool", workers=2, run_fn=toy_run, progress=False)
    pd.testing.assert_frame_equal(metric_frame(tmp_path / "dask"), metric_frame(tmp_path / "pool"))


def test_demand_file_is_part_of_the_run(tmp_path: Path) -> None:
    from ridecharge.demand import save_demand_csv, synthetic_day

    path = tmp_path / "demand.csv"
    save_demand_csv(synthetic_day(3, start_minute=360, end_minute=400, n_per_day=2480), path)
    specs = make_grid("case1", fleet_sizes=20, fixed={"end_minute": 400}, demand=str(path))
    (spec,) = specs
    assert spec.run_id != make_grid("case1", fleet_sizes=20, fixed={"end_minute": 400})[0].run_id
    assert RunSpec.from_row(spec.to_row()) == spec
    metrics, series = sweep.simulate_run(spec, keep_series=True)
    assert metrics["ride_requests"] == len(pd.read_csv(path)) > 0
    assert len(series) == 40
    with pytest.raises(FileNotFoundError, match="no such file"):
        make_grid("case1", demand=str(tmp_path / "missing.csv"))
    # A TLC-like trip-record parquet: sub-sampled 1/8 per minute with the demand seed.
    from ridecharge.demand import PAPER_ZONE_AREAS

    rng = np.random.default_rng(0)
    zones = np.array(sorted(PAPER_ZONE_AREAS))
    minutes = rng.integers(360, 400, size=800)
    trips = pd.DataFrame({
        "tpep_pickup_datetime": pd.Timestamp("2022-03-01") + pd.to_timedelta(minutes, "min"),
        "PULocationID": rng.choice(zones, 800), "DOLocationID": rng.choice(zones, 800),
    })  # fmt: skip
    tlc = tmp_path / "yellow_tripdata_2022-03.parquet"
    trips.to_parquet(tlc)
    (spec,) = make_grid("case1", fleet_sizes=20, fixed={"end_minute": 400}, demand=str(tlc),
                        demand_date="2022-03-01")
    metrics, _ = sweep.simulate_run(spec)
    # Default: a Bernoulli(1/8) draw per trip; 800 trips -> 100 +- sqrt(800 * 1/8 * 7/8) = 9.4.
    assert abs(metrics["ride_requests"] - 100) <= 4 * np.sqrt(800 / 8 * 7 / 8)
    (paper,) = make_grid("case1", fleet_sizes=20, fixed={"end_minute": 400}, demand=str(tlc),
                         demand_date="2022-03-01", sampling="paper-rounding")
    assert paper.run_id != spec.run_id
    metrics, _ = sweep.simulate_run(paper)
    per_minute = np.bincount(minutes - 360, minlength=40)
    assert metrics["ride_requests"] == int(np.round(per_minute / 8).sum())
    with pytest.raises(ValueError, match="demand_date"):
        RunSpec(demand="trips.parquet")
    with pytest.raises(ValueError, match="YYYY-MM-DD"):
        RunSpec(demand="trips.parquet", demand_date="March 1st")


def test_unpicklable_run_fn_is_rejected(tmp_path: Path) -> None:
    with pytest.raises(TypeError, match="module-level"):
        run_sweep(toy_specs(tmp_path, n=1), tmp_path / "r", run_fn=lambda spec: {},
                  progress=False)


def test_unguarded_script_fails_fast_with_the_fix(tmp_path: Path) -> None:
    script = tmp_path / "unguarded.py"
    script.write_text(
        "from ridecharge.analysis.sweep import run_sweep\n"
        "from tests.ridecharge.analysis.test_sweep import toy_run, toy_specs\n"
        f"run_sweep(toy_specs(__import__('pathlib').Path({str(tmp_path)!r}), n=3),\n"
        f"          {str(tmp_path / 'r')!r}, workers=1, run_fn=toy_run, progress=False)\n"
    )
    proc = subprocess.run([sys.executable, str(script)], cwd=REPO, capture_output=True,
                          text=True, timeout=120, env={**os.environ, "PYTHONPATH": str(REPO)})
    assert proc.returncode != 0
    assert "if __name__ == '__main__':" in proc.stderr.splitlines()[-1]
    assert finished_ids(tmp_path / "r") == []


@pytest.mark.parametrize("bad", [0, -1, True, 2.0, "3", None])
def test_check_n_seeds_rejects_what_is_not_a_count(bad: object) -> None:
    with pytest.raises(ValueError, match=r"n_seeds = .* is invalid: expected an integer >= 1"):
        check_n_seeds(bad)  # type: ignore[arg-type]  # the wrong types are the test


def test_check_n_seeds_returns_a_count() -> None:
    assert check_n_seeds(1) == 1 and check_n_seeds(100) == 100

