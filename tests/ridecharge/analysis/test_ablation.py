"""The ablation sweep: grid, slot statistics, table, command."""

from __future__ import annotations

import json
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest

from ridecharge.analysis.ablation import (
    ABLATION_CASES,
    CASE_VARIANTS,
    SLOT_STAT_COLUMNS,
    VARIANTS,
    SlotStats,
    ablation_grid,
    ablation_run,
    build_ablation,
    main_ablation,
    to_markdown,
)
from ridecharge.analysis.sweep import RunSpec
from ridecharge.scenario import AUTHORS_CODE


def test_variants_are_paper_each_switch_and_all():
    assert VARIANTS["paper"] == {}
    assert VARIANTS["authors_code"] == AUTHORS_CODE
    singles = [v for k, v in VARIANTS.items() if k not in ("paper", "authors_code")]
    assert len(singles) == len(AUTHORS_CODE) and all(len(v) == 1 for v in singles)
    assert {k for v in singles for k in v} == set(AUTHORS_CODE)


def test_grid_uses_common_random_numbers():
    specs = ablation_grid(3)
    cells = sum(len(CASE_VARIANTS.get(case, VARIANTS)) for case, _ in ABLATION_CASES)
    assert len(specs) == cells * 3
    assert len({s.run_id for s in specs}) == len(specs)
    seeds = {}
    for s in specs:
        seeds.setdefault(s.replicate, set()).add(s.seed)
    assert all(len(v) == 1 for v in seeds.values())  # same seed for every cell
    # make_grid records willingness 0 where it does not matter (case 1)
    assert {(s.case, s.willingness) for s in specs} == {
        ("bau", 0.0), ("case1", 0.0), ("case2", 0.75)}
    # BAU runs only the RSP's switches (and all of them together)
    assert {json.loads(s.overrides_json).get("tie_break") for s in specs
            if s.case == "bau"} == {None, "random"}
    with pytest.raises(ValueError, match="n_seeds"):
        ablation_grid(0)


def test_fixed_overrides_lose_to_the_variant():
    specs = ablation_grid(1, fixed={"fixed_passes": 5, "end_minute": 400})
    passes = {json.loads(s.overrides_json).get("fixed_passes") for s in specs}
    assert passes == {5, 2}
    assert all(json.loads(s.overrides_json)["end_minute"] == 400 for s in specs)


def _result(status, certified, played, gap, nit):
    return SimpleNamespace(status=status, certified=certified, played_certified=played,
                           ni_gap=gap, played_ni_gap=0.0, nit=nit)


def test_slot_stats_counts():
    stats = SlotStats()
    for r in (_result("converged", True, True, 0.0, 2), _result("cycle", False, True, 0.5, 3),
              _result("maxiter", False, False, 1.0, 2), _result("maxiter", True, True, 0.1, 2)):
        stats(600, None, r)
    d = stats.to_dict()
    assert set(d) == set(SLOT_STAT_COLUMNS)
    assert (d["stat_slots"], d["stat_certified"], d["stat_played_certified"]) == (4, 2, 3)
    assert (d["stat_converged"], d["stat_cycle"], d["stat_maxiter"]) == (1, 1, 2)
    assert d["stat_ni_gap_mean"] == pytest.approx(0.4) and d["stat_ni_gap_max"] == 1.0
    assert d["stat_nit_mean"] == pytest.approx(2.25)
    empty = SlotStats().to_dict()
    assert empty["stat_slots"] == 0 and np.isnan(empty["stat_ni_gap_mean"])


def test_ablation_run_on_a_short_window():
    spec = RunSpec("case1", overrides={"end_minute": 420, **AUTHORS_CODE})
    row = ablation_run(spec)
    assert row["stat_slots"] == row["slots_total"] > 0
    assert row["stat_played_certified"] == row["stat_slots"]
    assert row["stat_nit_mean"] == 2.0
    assert row["stat_certified"] == row["slots_certified"]


def _frame():
    rows = []
    for name in ("paper", "authors_code"):
        overrides = json.dumps(VARIANTS[name], sort_keys=True, separators=(",", ":"))
        for r in range(4):
            rows.append({
                "case": "case1", "willingness": 1.0, "replicate": r, "overrides": overrides,
                "qos": 0.9 + 0.01 * r + (0.02 if name == "authors_code" else 0.0),
                "pl_total": 0.4 - 0.01 * r,
                "stat_slots": 10, "stat_certified": 10 if name == "paper" else 8,
                "stat_played_certified": 10, "stat_cycle": 0,
                "stat_maxiter": 0 if name == "paper" else 3,
                "stat_ni_gap_mean": 0.0 if name == "paper" else 0.2, "stat_nit_mean": 2.0,
            })  # fmt: skip
    return pd.DataFrame(rows)


def test_build_ablation_paired_differences_and_shares():
    table = build_ablation(_frame())
    assert list(table["variant"]) == ["paper", "authors_code"]
    paper, authors = table.iloc[0], table.iloc[1]
    assert paper["dqos"] == 0.0 and paper["dqos_ci"] == 0.0
    assert authors["dqos"] == pytest.approx(0.02) and authors["dqos_ci"] == pytest.approx(0.0)
    assert authors["qos_ci"] > 0.0  # levels vary over seeds, the paired difference does not
    assert (authors["certified"], authors["played_certified"]) == (0.8, 1.0)
    assert authors["maxiter"] == pytest.approx(0.3) and authors["n"] == 4
    md = to_markdown(table, notes=["hello"])
    assert "| case1 | authors_code | 4 |" in md and "80.0" in md and "- hello" in md


def test_command_end_to_end_and_resume(tmp_path: Path):
    out = tmp_path / "abl"
    argv = ["--seeds", "1", "--fleet", "30", "--out", str(out), "--workers", "2",
            "--set", "end_minute=400", "--quiet"]
    assert main_ablation(argv) == 0
    md = (out / "ablation.md").read_text()
    table = pd.read_csv(out / "ablation.csv")
    cells = sum(len(CASE_VARIANTS.get(case, VARIANTS)) for case, _ in ABLATION_CASES)
    assert len(table) == cells
    assert "tie_break=random" in set(table["variant"])
    assert "ridecharge ablation --seeds 1" in md and "authors_code" in md
    assert main_ablation(argv) == 0  # resumes: nothing left to run


@pytest.mark.parametrize(("argv", "option"), [
    (["--seeds", "0"], "--seeds"), (["--fleet", "0"], "--fleet"),
    (["--workers", "0"], "--workers"), (["--confidence", "1.5"], "--confidence"),
    (["--set", "no_such_field=1"], "--set"), (["--set", "novalue"], "--set"),
])
def test_command_bad_input(tmp_path: Path, capsys: pytest.CaptureFixture[str], argv, option):
    assert main_ablation([*argv, "--out", str(tmp_path / "o")]) == 2
    assert option in capsys.readouterr().err


def test_cli_has_the_subcommand():
    from ridecharge.cli import build_parser

    args = build_parser().parse_args(["ablation", "--seeds", "3"])
    assert args.seeds == 3 and args.handler.__name__ == "ablation_command"
