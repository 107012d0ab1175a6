"""``ridecharge compete``: outputs in the single-run schema, compete tables, errors."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import pytest

from ridecharge.cli import main
from ridecharge.outputs import check_table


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


def test_compete_command_bad_scenario(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text("[[operators]]\nname = 'A'\nn_evs = 3\nshare = 0.2\n", encoding="utf-8")
    code = main(["compete", "--scenario", str(bad), "--out", str(tmp_path / "o"), "--quiet"])
    assert code == 2
    assert "--scenario" in capsys.readouterr().err
