"""Tests of ridecharge.analysis.table: CI math, the 17 configurations, published values, outputs, command."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy import stats

from ridecharge.analysis.stats import FewSeedsWarning
from ridecharge.analysis.sweep import derive_seed
from ridecharge.analysis.table import (
    PUBLISHED,
    PUBLISHED_LABEL,
    TABLE2_CONFIGS,
    TableConfig,
    build_table,
    main_table,
    mean_ci,
    plot_table,
    table_grid,
    to_csv,
    to_markdown,
)


# ------------------------------------------------------------------ mean_ci
def test_mean_ci_on_known_values() -> None:
    ci = mean_ci([1.0, 2.0, 3.0])
    half = stats.t.ppf(0.975, 2) * 1.0 / math.sqrt(3)
    assert ci.mean == 2.0 and ci.std == 1.0 and ci.n == 3
    assert ci.half_width == pytest.approx(half, rel=1e-12)
    assert ci.half_width == pytest.approx(2.4841377, abs=1e-6)  # t_{0.975,2} = 4.302653
    assert (ci.low, ci.high) == pytest.approx((2.0 - half, 2.0 + half))
    ci90 = mean_ci([10.0, 12.0, 14.0, 16.0], confidence=0.9)
    s = np.std([10.0, 12.0, 14.0, 16.0], ddof=1)
    assert ci90.half_width == pytest.approx(stats.t.ppf(0.95, 3) * s / 2.0)


def test_mean_ci_edge_cases() -> None:
    assert mean_ci([5.0, 5.0, 5.0]).half_width == 0.0
    one = mean_ci([4.0])
    assert one.mean == 4.0 and one.n == 1 and math.isnan(one.half_width)
    empty = mean_ci([])
    assert empty.n == 0 and math.isnan(empty.mean)
    assert mean_ci([1.0, float("nan"), 3.0, float("inf")]).n == 2
    for bad in (0.0, 1.0, 95):
        with pytest.raises(ValueError, match="confidence"):
            mean_ci([1.0, 2.0], confidence=bad)


@given(st.lists(st.floats(-1e3, 1e3), min_size=2, max_size=30),
       st.floats(0.5, 0.99), st.floats(0.0, 0.4))
def test_mean_ci_properties(values: list[float], level: float, step: float) -> None:
    narrow = mean_ci(values, level)
    wide = mean_ci(values, min(level + step, 0.999))
    assert narrow.low <= narrow.mean <= narrow.high
    assert wide.half_width >= narrow.half_width - 1e-9
    assert narrow.mean == pytest.approx(float(np.mean(values)), abs=1e-9)


def test_mean_ci_covers_the_true_mean_at_the_nominal_rate() -> None:
    rng = np.random.default_rng(7)
    samples = rng.normal(3.0, 2.0, size=(2000, 8))
    covered = [mean_ci(row).low <= 3.0 <= mean_ci(row).high for row in samples]
    assert abs(np.mean(covered) - 0.95) < 0.02


# ------------------------------------------------------------------ configurations
def test_configurations_and_published_values() -> None:
    assert len(TABLE2_CONFIGS) == 17
    keys = [c.key for c in TABLE2_CONFIGS]
    assert len(set(keys)) == 17 and set(keys) == set(PUBLISHED)
    assert [c.case for c in TABLE2_CONFIGS].count("case2") == 12
    # SPEC "The case study" headline numbers.
    assert PUBLISHED[("bau", "sunny", 0.0)][0] == 94.5
    assert PUBLISHED[("fossil", "sunny", 0.0)][0] == 99.8
    assert PUBLISHED[("case1", "sunny", 0.0)] == (94.8, 36.7)
    assert PUBLISHED[("case2", "sunny", 1.0)] == (99.9, 45.0)
    # The paper: QoS and PL rise with willingness (sunny day).
    sunny = [PUBLISHED[("case2", "sunny", w)] for w in (0.25, 0.5, 0.75, 1.0)]
    assert sunny == sorted(sunny)
    assert TableConfig("case2", "cloudy_pm", 0.75).label == "case 2, cloudy afternoon, 75 %"


def test_table_grid() -> None:
    specs = table_grid(3)
    assert len(specs) == 17 * 3 and len({s.run_id for s in specs}) == 51
    assert {s.seed for s in specs if s.replicate == 1} == {derive_seed(0, 1)}
    assert {(s.case, s.weather, s.willingness) for s in specs} == {c.key for c in TABLE2_CONFIGS}
    assert {s.n_evs for s in table_grid(1, fleet_size=135)} == {135}
    with pytest.raises(ValueError, match="n_seeds"):
        table_grid(0)


# ------------------------------------------------------------------ table
def fake_results(n_seeds: int, skip: TableConfig | None = None) -> pd.DataFrame:
    rows = []
    for spec in table_grid(n_seeds):
        if skip is not None and (spec.case, spec.weather, spec.willingness) == skip.key:
            continue
        r = spec.replicate
        rows.append({**spec.to_row(), "qos": 0.90 + 0.01 * r, "pl_total": 0.30 + 0.02 * r})
    return pd.DataFrame(rows)


def test_build_table_statistics_in_percent() -> None:
    missing = TABLE2_CONFIGS[7]
    table = build_table(fake_results(3, skip=missing))
    assert len(table) == 17 and list(table["config"]) == [c.label for c in TABLE2_CONFIGS]
    row = table.iloc[2]  # case 1, sunny: QoS 90, 91, 92 %; PL 30, 32, 34 %
    assert row["n_seeds"] == 3
    assert row["qos_mean"] == pytest.approx(91.0)
    assert row["qos_half_width"] == pytest.approx(stats.t.ppf(0.975, 2) / math.sqrt(3))
    assert row["pl_mean"] == pytest.approx(32.0)
    assert row["pl_half_width"] == pytest.approx(2 * stats.t.ppf(0.975, 2) / math.sqrt(3))
    assert (row["qos_published"], row["pl_published"]) == (94.8, 36.7)
    assert math.isnan(table.iloc[0]["pl_published"])  # BAU: QoS only
    gap = table.iloc[7]
    assert gap["n_seeds"] == 0 and math.isnan(gap["qos_mean"])
    with pytest.raises(KeyError, match="pl_total"):
        build_table(pd.DataFrame({"case": [], "weather": [], "willingness": [], "qos": []}))


def test_markdown_and_csv(tmp_path: Path) -> None:
    table = build_table(fake_results(2, skip=TABLE2_CONFIGS[4]))
    md = to_markdown(table, notes=["Command: `x`."])
    assert md.count(PUBLISHED_LABEL) >= 3
    assert "| case 1, sunny | 90.50 ± 6.35 |" in md and "| 94.8 |" in md and "| 36.7 |" in md
    assert "not run" in md and "Command: `x`." in md
    body = [line for line in md.splitlines() if line.startswith("| ") and "±" in line]
    assert len(body) == 16
    path = to_csv(table, tmp_path / "table.csv")
    back = pd.read_csv(path)
    assert list(back.columns) == list(table.columns)
    np.testing.assert_allclose(back["qos_mean"], table["qos_mean"], rtol=1e-5)
    assert back.loc[3, "qos_published"] == 93.6


# ------------------------------------------------------------------ command
def test_table_command_end_to_end_and_resume(tmp_path: Path,
                                             capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "t2"
    argv = ["--seeds", "1", "--fleet", "30", "--out", str(out), "--workers", "2",
            "--set", "end_minute=390", "--quiet"]
    assert main_table(argv) == 0
    first = pd.read_csv(out / "table.csv")
    assert len(first) == 17 and (first["n_seeds"] == 1).all()
    assert first["qos_mean"].between(0, 100).all()
    md = (out / "table.md").read_text()
    assert "synthetic day" in md and '{"end_minute": 390}' in md and "--fleet 30" in md
    assert (out / "table.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not list(out.glob(".*.partial"))
    assert main_table(argv) == 0  # resumes: nothing to run
    assert "ran 0 runs, skipped 17" in capsys.readouterr().err
    pd.testing.assert_frame_equal(pd.read_csv(out / "table.csv"), first)


@pytest.mark.parametrize(
    ("argv", "option"),
    [(["--seeds", "0"], "--seeds"), (["--set", "novalue"], "--set"),
     (["--set", "no_such_field=1"], "--set"), (["--confidence", "2"], "--confidence"),
     (["--fleet", "-3"], "--fleet"), (["--workers", "0"], "--workers"),
     (["--demand", "no/such/file.csv"], "--demand")],
)
def test_table_command_bad_input(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                 argv: list[str], option: str) -> None:
    assert main_table([*argv, "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"ridecharge table: error: {option}") and len(err.splitlines()) == 1


def test_plot_table_draws_ours_with_clipped_bars_and_published() -> None:
    rows = pd.DataFrame({"case": ["case2"] * 3, "weather": ["sunny"] * 3,
                         "willingness": [1.0] * 3, "qos": [1.0, 0.99, 1.0],
                         "pl_total": [0.4, 0.5, 0.45]})
    with pytest.warns(FewSeedsWarning):
        table = build_table(rows, configs=[TABLE2_CONFIGS[5], TABLE2_CONFIGS[0]])
    fig = plot_table(table)
    qos_ax = fig.axes[0]
    # errorbar's vertical bar segments: the top of the case-2 bar is the clipped 100 %
    (bars,) = qos_ax.collections
    segment = bars.get_segments()[0]  # the case-2 bar (BAU has no runs: no bar)
    assert segment[:, 1].max() == pytest.approx(100.0)
    assert segment[:, 1].min() == pytest.approx(table.loc[0, "qos_low"])
    published = next(ln for ln in qos_ax.get_lines() if ln.get_marker() == "D")
    assert published.get_ydata()[0] == 99.9 and published.get_ydata()[1] == 94.5
    with pytest.raises(KeyError, match="qos_low"):
        plot_table(table.drop(columns="qos_low"))
