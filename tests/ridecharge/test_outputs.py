"""The files of ``ridecharge run`` against the published schemas (ridecharge/schemas/)."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from ridecharge.cli import main
from ridecharge.outputs import (
    SCHEMAS,
    check_table,
    column_schema,
    rides_table,
    schema_markdown,
    slots_table,
    summary_schema,
    validate_run,
)

pytest.importorskip("jsonschema")


@pytest.fixture(scope="module")
def run_folder(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A short run of three cases (06:00-07:30, 15 EVs so that rides are missed)."""
    out = tmp_path_factory.mktemp("run") / "out"
    code = main(["run", "--case", "bau,case1,case2", "--end", "07:30", "--fleet", "15", "--out", str(out),
                 "--quiet", "--no-plots"])
    assert code == 0
    return out


@pytest.fixture
def copy(run_folder: Path, tmp_path: Path) -> Path:
    target = tmp_path / "out"
    shutil.copytree(run_folder, target)
    return target


def test_every_output_file_conforms(run_folder: Path) -> None:
    assert validate_run(run_folder) == []
    assert sorted(p.name for p in run_folder.iterdir()) == [".ridecharge-run", "bau", "case1",
                                                            "case2", "comparison.csv"]


def test_series_covers_the_window_as_documented(run_folder: Path) -> None:
    series = pd.read_csv(run_folder / "case1" / "series.csv")
    summary = json.loads((run_folder / "case1" / "summary.json").read_text())
    assert series["minute"].tolist() == list(range(summary["start_minute"],
                                                   summary["end_minute"]))
    assert series["clock"].iloc[0] == "06:00"


def test_rides_use_area_labels_and_empty_cells_for_not_served(run_folder: Path) -> None:
    rides = pd.read_csv(run_folder / "bau" / "rides.csv")
    assert rides["origin"].between(1, 9).all() and rides["destination"].between(1, 9).all()
    assert (rides["origin"] == 9).any() or (rides["destination"] == 9).any()
    missed = rides[~rides["served"]]
    assert len(missed), "the short BAU run should miss a ride to test this"
    assert missed[["ev", "assigned_minute", "incentive"]].isna().all().all()
    assert (rides[["ev", "assigned_minute"]].fillna(0) >= 0).all().all()  # no -1 anywhere


def test_rides_csv_reads_back_as_demand(run_folder: Path, tmp_path: Path) -> None:
    rides = run_folder / "case1" / "rides.csv"
    assert main(["run", "--case", "bau", "--end", "07:30", "--demand", str(rides),
                 "--out", str(tmp_path / "again"), "--quiet", "--no-plots"]) == 0
    first, again = pd.read_csv(rides), pd.read_csv(tmp_path / "again" / "bau" / "rides.csv")
    cols = ["minute", "origin", "destination"]
    pd.testing.assert_frame_equal(first[cols], again[cols])


def test_slots_have_a_clock_and_merit_is_empty_with_the_ni_certificate(run_folder: Path) -> None:
    slots = pd.read_csv(run_folder / "case1" / "slots.csv")
    assert list(slots.columns[:2]) == ["minute", "clock"]
    hours, minutes = (slots["minute"] % 1440) // 60, slots["minute"] % 60
    assert (slots["clock"] == [f"{h:02d}:{m:02d}" for h, m in zip(hours, minutes,
                                                                   strict=True)]).all()
    assert slots["merit"].isna().all()  # documented: only with --certificate merit


def test_an_undocumented_column_fails(copy: Path) -> None:
    path = copy / "case1" / "rides.csv"
    rides = pd.read_csv(path)
    rides["surprise"] = 1
    rides.to_csv(path, index=False)
    assert validate_run(copy) == ["case1/rides.csv: rides: column 'surprise' is not documented "
                                  "in rides.columns.json"]


def test_a_missing_column_and_a_zero_based_area_fail(copy: Path) -> None:
    path = copy / "case2" / "rides.csv"
    rides = pd.read_csv(path).drop(columns="declines")
    rides.loc[0, "origin"] = 0
    rides.to_csv(path, index=False)
    problems = validate_run(copy)
    assert any("'declines' is missing" in p for p in problems), problems
    assert any("rides.origin: value 0 below the documented minimum 1" in p for p in problems)


def test_an_undocumented_summary_field_or_a_percent_qos_fails(copy: Path) -> None:
    path = copy / "bau" / "summary.json"
    summary = json.loads(path.read_text())
    summary["qos"] = 94.7  # a percentage where a fraction is documented
    summary["extra"] = 1
    summary["equilibrium"]["bonus"] = 2
    path.write_text(json.dumps(summary))
    problems = "\n".join(validate_run(copy))
    assert "bau/summary.json qos: 94.7 is greater than the maximum of 1" in problems
    assert "'extra' was unexpected" in problems and "'bonus' was unexpected" in problems


def test_an_undocumented_file_fails(copy: Path) -> None:
    (copy / "case1" / "notes.txt").write_text("x")
    assert validate_run(copy) == ["case1/notes.txt: a file no schema documents"]


def test_check_table_types_nulls_enums_and_patterns() -> None:
    frame = pd.DataFrame({"minute": [360, 361], "clock": ["06:00", "6:01"], "n_evs": [3, 1.5],
                          "n_rides": [1, 1], "n_charges": [0, 0], "nit": [1, None],
                          "converged": [True, False], "status": ["converged", "stuck"],
                          "ni_gap": [0.0, 0.0], "merit": [None, None], "certified": [True, True]})
    problems = check_table(frame, "slots")
    assert "slots.clock: value '6:01' does not match ^[0-2][0-9]:[0-5][0-9]$" in problems
    assert "slots.n_evs: non-integer value 1.5 (documented integer)" in problems
    assert "slots.nit: 1 empty cells in a column that is never empty" in problems
    assert "slots.status: value 'stuck' not in ['converged', 'cycle', 'maxiter']" in problems
    assert len(problems) == 4, problems
    with pytest.raises(ValueError, match="not an output table"):
        check_table(frame, "summary")


def test_rides_table_on_hand_rows() -> None:
    rides = pd.DataFrame({"ride": [0, 1], "origin": [0, 8], "destination": [8, 3],
                          "served": [True, False], "ev": [4, -1], "assigned_minute": [361, -1],
                          "incentive": [0.25, np.nan]})
    out = rides_table(rides)
    assert out["origin"].tolist() == [1, 9] and out["destination"].tolist() == [9, 4]
    assert out.loc[0, "ev"] == 4 and out.loc[0, "assigned_minute"] == 361
    assert pd.isna(out.loc[1, "ev"]) and pd.isna(out.loc[1, "assigned_minute"])
    assert out.loc[0, "incentive"] == 0.25 and pd.isna(out.loc[1, "incentive"])
    assert rides["origin"].tolist() == [0, 8]  # the input is not changed
    with pytest.raises(KeyError, match="served"):
        rides_table(rides.drop(columns="served"))


def test_slots_table_clock_wraps_at_midnight() -> None:
    out = slots_table(pd.DataFrame({"minute": [1439, 1440, 1805], "nit": [1, 1, 1]}))
    assert out.columns.tolist() == ["minute", "clock", "nit"]
    assert out["clock"].tolist() == ["23:59", "00:00", "06:05"]


def test_slots_table_rejects_a_duplicated_minute_column() -> None:
    slots = pd.DataFrame([[1439, 1, 1440]], columns=["minute", "nit", "minute"])
    with pytest.raises(ValueError, match="more than one column 'minute'"):
        slots_table(slots)


def test_every_field_has_a_type_and_a_definition() -> None:
    for name in (k for k in SCHEMAS if k != "summary"):
        schema = column_schema(name)
        for field in [*schema["fields"], *schema.get("field_patterns", ())]:
            assert field["type"] in ("integer", "number", "string", "boolean"), field
            assert len(field["description"]) > 20, field

    def walk(props: dict) -> None:
        for key, prop in props.items():
            assert len(prop.get("description", "")) > 10, key
            if key != "scenario":
                walk(prop.get("properties", {}))

    walk(summary_schema()["properties"])


def test_schema_markdown_lists_every_field() -> None:
    text = schema_markdown("series")
    assert "| `pv_kw_N` | number | kW |" in text and "| `minute` | integer | min |" in text
    summary = schema_markdown("summary")
    for key in summary_schema()["properties"]:
        assert f"| `{key}` |" in summary
    assert "| `equilibrium.max_ni_gap` |" in summary


def test_an_edited_scenario_file_is_reported(copy: Path) -> None:
    path = copy / "case1" / "scenario.toml"
    path.write_text(path.read_text().replace("seed = 0", "seed = 7", 1))
    assert validate_run(copy) == ["case1/scenario.toml: differs from summary.json's scenario"]


def test_the_output_files_page_renders_every_schema() -> None:
    page = (Path(__file__).resolve().parents[2] / "docs" / "outputs.md").read_text(encoding="utf-8")
    for name in SCHEMAS:
        assert f"<!-- schema: {name} -->" in page, name
    for name in ("compete", "compete_slots"):
        assert column_schema(name)["name"] == name
        assert SCHEMAS[name] == f"{name}.columns.json"
