"""``ridecharge compete``: outputs in the single-run schema, compete tables, errors."""

from __future__ import annotations

import csv
import json
import os
import shutil
from collections.abc import Callable
from pathlib import Path

import pandas as pd
import pytest

from ridecharge import outputs
from ridecharge.cli import main
from ridecharge.compete.command import chargers_label, write_csv_atomic, write_text_atomic
from ridecharge.outputs import check_table, column_schema, schema_markdown, validate_compete_run


def test_compete_command_writes_the_runs(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    out = tmp_path / "out"
    code = main(["compete", "--start", "11:00", "--end", "11:20", "--out", str(out), "--quiet",
                 "--certificate", "fast", "--methods", "gauss-seidel"])
    assert code == 0
    table = pd.read_csv(out / "compete.csv")
    assert set(table["config"]) == {"one-100", "two-50", "two-100"}
    assert set(table[table["config"] == "two-50"]["operator"]) == {"A", "B", "all"}
    folder = out / "two-50" / "gauss-seidel" / "seed0"
    slots = pd.read_csv(folder / "compete_slots.csv")
    assert {"free_3", "used_A_3", "price_B_5", "verdict_operators"} <= set(slots.columns) or len(
        slots) == 0
    for op in ("A", "B"):
        for name in ("series", "slots", "rides"):
            frame = pd.read_csv(folder / op / f"{name}.csv")
            assert check_table(frame, name) == []
        assert (folder / op / "summary.json").exists()
    assert "qos_percent" in capsys.readouterr().out
    pytest.importorskip("jsonschema")
    assert validate_compete_run(out) == []  # one operator (one-100) and two, fast certificate


def test_compete_command_bad_scenario(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text("[[operators]]\nname = 'A'\nn_evs = 3\nshare = 0.2\n", encoding="utf-8")
    code = main(["compete", "--scenario", str(bad), "--out", str(tmp_path / "o"), "--quiet"])
    assert code == 2
    assert "--scenario" in capsys.readouterr().err


# ------------------------------------------------------- schemas of the outputs
@pytest.fixture(scope="module")
def compete_folder(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A tiny compete day: two operators of 50 EVs, 11:00-11:10, both schemes, gnep.verify."""
    pytest.importorskip("jsonschema")
    out = tmp_path_factory.mktemp("compete") / "out"
    code = main(["compete", "--configs", "two-50", "--start", "11:00", "--end", "11:10",
                 "--out", str(out), "--quiet"])
    assert code == 0
    return out


@pytest.fixture
def compete_copy(compete_folder: Path, tmp_path: Path) -> Path:
    target = tmp_path / "copy"
    shutil.copytree(compete_folder, target)
    return target


def test_every_compete_file_conforms(compete_folder: Path) -> None:
    assert validate_compete_run(compete_folder) == []
    files = sorted(str(p.relative_to(compete_folder)) for p in compete_folder.rglob("*")
                   if p.is_file())
    case = ["rides.csv", "scenario.toml", "series.csv", "series.parquet", "slots.csv",
            "summary.json"]
    expected = [".ridecharge-compete", "compete.csv"]
    for method in ("gauss-seidel", "jacobi"):
        run = f"two-50/{method}/seed0"
        expected += [f"{run}/{op}/{name}" for op in ("A", "B") for name in case]
        expected.append(f"{run}/compete_slots.csv")
    assert files == sorted(expected)  # every file written is one validate_compete_run reads
    slots = pd.read_csv(compete_folder / "two-50" / "jacobi" / "seed0" / "compete_slots.csv")
    assert len(slots) > 0 and slots["verdict"].notna().all()  # verify ran: verdicts checked


def test_chargers_cell_is_a_plain_word(compete_folder: Path) -> None:
    with (compete_folder / "compete.csv").open(newline="", encoding="utf-8") as handle:
        rows = list(csv.DictReader(handle))
    assert {r["chargers"] for r in rows} == {"stations"}
    assert '"' not in (compete_folder / "compete.csv").read_text(encoding="utf-8")
    assert chargers_label((12, 19, 6, 2)) == "12 19 6 2"
    assert chargers_label("unlimited") == "unlimited"
    table = pd.read_csv(compete_folder / "compete.csv", dtype={"chargers": str})
    table["chargers"] = '"stations"'
    assert any("compete.chargers" in p and "does not match" in p
               for p in check_table(table, "compete"))


def test_compete_columns_have_units_ranges_and_labels() -> None:
    slots = column_schema("compete_slots")
    labels = {f["label"] for f in slots["field_patterns"]}
    assert {"free_N", "used_O_N", "price_O_N", "price_requests_O_N", "gain_rsp:O"} <= labels
    text = schema_markdown("compete_slots")
    assert "| `used_O_N` | integer | chargers | ≥ 0 |" in text
    assert "| `price_O_N` | number | hops + USD per charger | ≥ 0 | yes |" in text
    assert "| `qos_percent` | number | % | [0, 100] | yes |" in schema_markdown("compete")


def _patched(monkeypatch: pytest.MonkeyPatch, filename: str, edit: Callable[[dict], None]) -> None:
    schema = json.loads(json.dumps(outputs._load(filename)))
    edit(schema)
    real = outputs._load

    def load(name: str) -> dict:
        return schema if name == filename else real(name)

    monkeypatch.setattr(outputs, "_load", load)


def test_a_column_dropped_from_the_schema_fails(compete_folder: Path,
                                                monkeypatch: pytest.MonkeyPatch) -> None:
    def drop(schema: dict) -> None:
        schema["fields"] = [f for f in schema["fields"] if f["name"] != "rides_served"]

    _patched(monkeypatch, "compete.columns.json", drop)
    assert validate_compete_run(compete_folder) == [
        "compete.csv: compete: column 'rides_served' is not documented in compete.columns.json"]


def test_a_pattern_dropped_from_the_schema_fails(compete_folder: Path,
                                                 monkeypatch: pytest.MonkeyPatch) -> None:
    def drop(schema: dict) -> None:
        schema["field_patterns"] = [f for f in schema["field_patterns"]
                                    if f["label"] != "price_net_O_N"]

    _patched(monkeypatch, "compete_slots.columns.json", drop)
    problems = validate_compete_run(compete_folder)
    # without its own pattern price_net_A_3 falls to price_O_N, whose minimum 0 it breaks,
    # or is undocumented: either way the folder no longer conforms
    assert problems and all("compete_slots.csv" in p for p in problems)


@pytest.mark.parametrize(("column", "maximum"), [("qos_percent", 1), ("n_evs", 49)])
def test_a_wrong_range_in_the_schema_fails(compete_folder: Path, monkeypatch: pytest.MonkeyPatch,
                                           column: str, maximum: int) -> None:
    def narrow(schema: dict) -> None:
        for f in schema["fields"]:
            if f["name"] == column:
                f["maximum"] = maximum

    _patched(monkeypatch, "compete.columns.json", narrow)
    problems = validate_compete_run(compete_folder)
    assert problems and all(f"compete.{column}: value" in p and "above the documented maximum"
                            in p for p in problems)


def test_a_wrong_unit_range_in_the_slots_schema_fails(compete_folder: Path,
                                                      monkeypatch: pytest.MonkeyPatch) -> None:
    def narrow(schema: dict) -> None:
        for f in schema["field_patterns"]:
            if f["label"] == "free_N":
                f["maximum"] = 1  # stations have more free chargers than that

    _patched(monkeypatch, "compete_slots.columns.json", narrow)
    assert any("compete_slots.free_" in p and "above the documented maximum" in p
               for p in validate_compete_run(compete_folder))


def test_stray_files_missing_folders_and_row_counts_are_reported(compete_copy: Path) -> None:
    run = compete_copy / "two-50" / "jacobi" / "seed0"
    (run / "old.csv").write_text("x\n1\n", encoding="utf-8")
    shutil.rmtree(run / "B")
    shutil.copytree(run / "A", compete_copy / "two-50" / "jacobi" / "seed9" / "A")
    path = compete_copy / "two-50" / "gauss-seidel" / "seed0" / "compete_slots.csv"
    slots = pd.read_csv(path)
    slots.iloc[1:].to_csv(path, index=False)
    problems = validate_compete_run(compete_copy)
    assert "two-50/jacobi/seed0/B: operator folder missing" in problems
    assert any(p.startswith("two-50/jacobi/seed0/old.csv: a file no schema") for p in problems)
    assert any(p.startswith("two-50/jacobi/seed9/A/summary.json: a file no schema")
               for p in problems)
    assert any(p.startswith("two-50/gauss-seidel/seed0/compete_slots.csv: ") and "rows, "
               "compete.csv says joint_slots" in p for p in problems)
    (compete_copy / ".ridecharge-compete").unlink()
    assert ".ridecharge-compete: missing" in validate_compete_run(compete_copy)


def test_a_rerun_leaves_no_stale_files(compete_copy: Path) -> None:
    (compete_copy / "two-50" / "stale.txt").write_text("old\n", encoding="utf-8")
    code = main(["compete", "--configs", "two-50", "--start", "11:00", "--end", "11:03",
                 "--out", str(compete_copy), "--quiet", "--certificate", "fast",
                 "--methods", "gauss-seidel"])
    assert code == 0
    assert validate_compete_run(compete_copy) == []
    assert sorted(p.name for p in (compete_copy / "two-50").iterdir()) == ["gauss-seidel"]
    assert sorted(p.name for p in compete_copy.parent.iterdir()) == ["copy"]  # no .tmp / .old


def test_write_text_atomic_keeps_the_old_file_on_failure(tmp_path: Path,
                                                         monkeypatch: pytest.MonkeyPatch) -> None:
    target = tmp_path / "t.csv"
    write_text_atomic(target, "old\n")
    assert target.read_text(encoding="utf-8") == "old\n"

    def broken(src: str, dst: str) -> None:
        raise OSError("disk full")

    monkeypatch.setattr(os, "replace", broken)
    with pytest.raises(OSError, match="disk full"):
        write_csv_atomic(target, pd.DataFrame({"a": [1]}))
    assert target.read_text(encoding="utf-8") == "old\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["t.csv"]  # temporary file removed


def test_a_day_without_joint_slots_counts_zero() -> None:
    from ridecharge.compete.command import _slot_counts

    counts = _slot_counts(pd.DataFrame())
    documented = [f["name"] for f in column_schema("compete")["fields"]]
    start, stop = documented.index("joint_slots"), documented.index("cycles") + 1
    assert counts == dict.fromkeys(documented[start:stop], 0)


def test_columns_of_an_unknown_operator_are_reported(compete_copy: Path) -> None:
    path = compete_copy / "two-50" / "jacobi" / "seed0" / "compete_slots.csv"
    slots = pd.read_csv(path).rename(columns={"used_A_3": "used_Z_3"})
    slots.to_csv(path, index=False)
    assert validate_compete_run(compete_copy) == [
        "two-50/jacobi/seed0/compete_slots.csv: columns of operators ['Z'] that compete.csv "
        "does not list for this run"]


def test_verdict_enums_are_gnep_s() -> None:
    import importlib

    verify = importlib.import_module("gnep.verify")  # the module, not the function gnep.verify
    prices = importlib.import_module("gnep.prices")
    fields = {f["name"]: f for f in column_schema("compete_slots")["fields"]}
    for name in ("verdict", "verdict_operators"):
        assert tuple(fields[name]["enum"]) == verify.VERDICTS
    for name in ("variational", "variational_operators"):
        assert tuple(fields[name]["enum"]) == verify.VARIATIONAL
    assert tuple(fields["prices_equal_verify"]["enum"]) == prices.EQUAL_PRICES
