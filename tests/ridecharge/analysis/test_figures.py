"""Tests of ridecharge.analysis.figures: averaging math, figure specs, every drawing, the command."""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy import stats

from ridecharge.analysis.figures import (
    FIGURES,
    FigureConfig,
    FigureOutput,
    FigureSpec,
    add_derived_columns,
    add_figures_arguments,
    average_series,
    build_report,
    draw_figure,
    figure_grid,
    figures_command,
    main_figures,
    plot_day_panels,
    plot_fast_charging,
    plot_match,
    plot_stations,
    plot_versus_willingness,
    save_png,
    select_figures,
    summarize_runs,
)
from ridecharge.analysis.report import to_html, to_markdown

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
STATIONS = ("3", "5", "8", "9")


def _is_png(path: Path) -> bool:
    data = Path(path).read_bytes()
    return data[:8] == PNG_SIGNATURE and len(data) > 1000 and data[12:16] == b"IHDR"


def _synthetic_series(rng: np.random.Generator, start: int = 360, n: int = 60) -> pd.DataFrame:
    """A run's series with every contract column (values plausible, not simulated)."""
    minute = np.arange(start, start + n)
    riding = rng.integers(0, 60, n)
    charging = rng.integers(0, 20, n)
    pv = {s: 100.0 * np.clip(np.sin(np.linspace(0, np.pi, n)), 0, None) for s in STATIONS}
    draw = {s: rng.uniform(0, 80, n) for s in STATIONS}
    ride_inc = rng.uniform(-0.5, 0.5, n)
    ride_inc[rng.random(n) < 0.3] = np.nan
    frame = pd.DataFrame({
        "minute": minute, "clock": [f"{(m // 60) % 24:02d}:{m % 60:02d}" for m in minute],
        "n_idle": 100 - riding - charging, "n_riding": riding, "n_charging": charging,
        "soc_low": rng.integers(0, 10, n), "soc_mid": rng.integers(30, 50, n),
        "soc_high": rng.integers(40, 60, n), "mean_soc_kwh": rng.uniform(20, 40, n),
        "ride_requests": rng.integers(0, 5, n), "rides_served": rng.integers(0, 5, n),
        "rides_missed": rng.integers(0, 2, n), "charge_requests": rng.integers(0, 3, n),
        "charges_assigned": rng.integers(0, 3, n), "mean_ride_incentive": ride_inc,
        "mean_charge_incentive": np.where(rng.random(n) < 0.5, rng.uniform(0, 1, n), np.nan),
        "pv_kw_total": sum(pv.values()), "draw_kw_pv_stations": sum(draw.values()),
        "pv_used_kw": sum(np.minimum(pv[s], draw[s]) for s in STATIONS),
        "grid_kw_total": rng.uniform(0, 30, n),
    })  # fmt: skip
    for s in STATIONS:
        frame[f"pv_kw_{s}"] = pv[s]
        frame[f"draw_kw_{s}"] = draw[s]
    return frame


# ------------------------------------------------------------------ averaging
def test_average_series_mean_and_student_t_band_on_known_values() -> None:
    runs = [pd.DataFrame({"minute": [0, 1], "n_idle": [v, 2 * v]}) for v in (1.0, 2.0, 3.0)]
    avg = average_series(runs, columns=["n_idle"])
    half = stats.t.ppf(0.975, 2) * 1.0 / math.sqrt(3)  # s = 1 at minute 0, 2 at minute 1
    assert avg.mean["n_idle"].tolist() == [2.0, 4.0]
    assert avg.low["n_idle"].to_numpy() == pytest.approx([2.0 - half, 4.0 - 2 * half])
    assert avg.high["n_idle"].to_numpy() == pytest.approx([2.0 + half, 4.0 + 2 * half])
    assert avg.count["n_idle"].tolist() == [3, 3] and avg.n_runs == 3
    assert avg.minute.tolist() == [0, 1] and avg.band == "ci"
    wide = average_series(runs, columns=["n_idle"], confidence=0.99)
    assert wide.high["n_idle"].iloc[0] > avg.high["n_idle"].iloc[0]


def test_average_series_leaves_out_nan_cell_by_cell() -> None:
    runs = [pd.DataFrame({"minute": [5, 6, 7], "mean_ride_incentive": col})
            for col in ([1.0, np.nan, np.nan], [3.0, 4.0, np.nan], [5.0, np.nan, np.nan])]
    avg = average_series(runs)
    mean, low, high = avg.get("mean_ride_incentive")
    assert mean[0] == 3.0 and mean[1] == 4.0 and np.isnan(mean[2])
    assert avg.count["mean_ride_incentive"].tolist() == [3, 1, 0]
    assert np.isfinite(low[0]) and np.isnan(low[1]) and np.isnan(high[2])  # n < 2: no band


def test_average_series_quantile_band_and_derived_columns() -> None:
    runs = [pd.DataFrame({"minute": [0, 1, 2], "rides_missed": [k, 0, 1],
                          "pv_used_kw": [1.0, 2.0, 3.0], "grid_kw_total": [0.5, 0.0, float(k)]})
            for k in range(5)]  # fmt: skip
    avg = average_series(runs, band="quantile", confidence=0.5)
    cum = avg.get("rides_missed_cum")
    assert cum[0].tolist() == [2.0, 2.0, 3.0]  # cumulative per run, then averaged
    assert cum[1][0] == pytest.approx(np.quantile(np.arange(5), 0.25))
    assert cum[2][0] == pytest.approx(np.quantile(np.arange(5), 0.75))
    assert avg.get("charging_kw_total")[0].tolist() == [1.5, 2.0, 5.0]
    assert "clock" not in avg.mean.columns


@given(st.lists(st.lists(st.floats(-100, 100), min_size=4, max_size=4), min_size=2,
                max_size=8))
def test_average_series_matches_numpy(values: list[list[float]]) -> None:
    runs = [pd.DataFrame({"minute": np.arange(4), "x": row}) for row in values]
    avg = average_series(runs, columns=["x"])
    cube = np.asarray(values)
    assert avg.mean["x"].to_numpy() == pytest.approx(cube.mean(axis=0), abs=1e-9)
    half = stats.t.ppf(0.975, len(values) - 1) * cube.std(axis=0, ddof=1) / math.sqrt(len(values))
    assert (avg.high["x"] - avg.mean["x"]).to_numpy() == pytest.approx(half, abs=1e-7)
    assert np.all(avg.low["x"].to_numpy() <= avg.mean["x"].to_numpy() + 1e-12)


def test_average_series_errors() -> None:
    a = pd.DataFrame({"minute": [0, 1], "x": [1.0, 2.0]})
    b = pd.DataFrame({"minute": [0, 2], "x": [1.0, 2.0]})
    with pytest.raises(ValueError, match="other minutes"):
        average_series([a, b])
    with pytest.raises(ValueError, match="band"):
        average_series([a], band="sd")
    with pytest.raises(ValueError, match="confidence"):
        average_series([a], confidence=1.0)
    with pytest.raises(ValueError, match="empty"):
        average_series([])
    with pytest.raises(KeyError, match="lacks"):
        average_series([a, a.rename(columns={"x": "y"})], columns=["x"])
    with pytest.raises(KeyError, match="not in the averaged"):
        average_series([a]).get("nope")


def test_add_derived_columns_sorts_and_accumulates() -> None:
    frame = pd.DataFrame({"minute": [2, 0, 1], "rides_missed": [1, 2, np.nan]})
    out = add_derived_columns(frame)
    assert out["minute"].tolist() == [0, 1, 2]
    assert out["rides_missed_cum"].tolist() == [2.0, 2.0, 3.0]
    assert "charging_kw_total" not in out and "rides_missed_cum" not in frame


def test_summarize_runs_on_known_values() -> None:
    results = pd.DataFrame({"run_id": ["a", "b", "c", "d"], "qos": [0.9, 0.95, 1.0, 0.5],
                            "rides_missed": [10, 5, 0, 50]})  # fmt: skip
    summary = summarize_runs(results, {"two": ["a", "b"], "one": ["c"], "none": ["zz"]},
                             metrics=(("qos", "QoS", 100.0), ("rides_missed", "m", 1.0),
                                      ("pl_total", "PL", 100.0)))  # fmt: skip
    assert summary["label"].tolist() == ["two", "one", "none"]
    assert summary["n_seeds"].tolist() == [2, 1, 0]
    assert summary.loc[0, "qos_mean"] == pytest.approx(92.5)
    assert summary.loc[0, "qos_half_width"] == pytest.approx(
        stats.t.ppf(0.975, 1) * np.std([90.0, 95.0], ddof=1) / math.sqrt(2))
    assert summary.loc[1, "rides_missed_mean"] == 0.0
    assert math.isnan(summary.loc[1, "rides_missed_half_width"])
    assert math.isnan(summary.loc[2, "qos_mean"]) and math.isnan(summary.loc[0, "pl_total_mean"])


# ------------------------------------------------------------------ specs
def test_catalogue_covers_the_papers_figures_and_findings() -> None:
    names = [f.name for f in FIGURES]
    assert names == ["fossil", "bau", "case1", "case1_stations", "case2_75",
                     "case2_75_stations", "willingness", "long_case1", "long_case2_75",
                     "fast_charging", "fleet_size", "willingness_match"]  # fmt: skip
    by = {f.name: f for f in FIGURES}
    assert [c.weather for c in by["case1"].configs] == ["sunny", "cloudy_am", "cloudy_pm"]
    assert {c.willingness for c in by["case2_75"].configs} == {0.75}
    assert dict(by["bau"].configs[1].overrides) == {"fleet__initial_soc": "full"}
    assert dict(by["fast_charging"].configs[1].overrides) == {"charging__fast_charging": True}
    long = by["long_case1"].configs
    assert all(dict(c.overrides)["end_minute"] == 2880 for c in long)
    assert [dict(c.overrides).get("charging__night_grid_charging", False) for c in long] == [
        False, True, False]
    sizes = sorted(c.n_evs for c in by["fleet_size"].configs if c.case == "case1")
    assert sizes == list(range(100, 151, 5))
    shares = sorted(c.willingness for c in by["willingness_match"].configs if c.case == "case2")
    assert shares == pytest.approx([k / 10 for k in range(11)])
    assert any(c.reference and c.case == "fossil" for c in by["fleet_size"].configs)
    assert all(f.published or f.kind == "stations" for f in FIGURES)


def test_figure_grid_shares_runs_between_figures() -> None:
    chosen = select_figures("case2_75,willingness")
    specs, groups = figure_grid(chosen, 2, fixed={"end_minute": 400})
    n_configs = sum(len(f.configs) for f in chosen)
    assert len(groups) == n_configs and all(len(v) == 2 for v in groups.values())
    # case 2 at 75 % appears in both figures: 3 weathers x 2 seeds run once.
    assert len(specs) == 2 * (n_configs - 3) == len({s.run_id for s in specs})
    assert groups[("case2_75", "sunny")] == groups[("willingness", "sunny, 75 %")]
    assert all(dict(s.overrides)["end_minute"] == 400 for s in specs)
    # Caller overrides win over the figure's own.
    long, _ = figure_grid(select_figures("long_case1"), 1, fixed={"end_minute": 420})
    assert {dict(s.overrides)["end_minute"] for s in long} == {420}
    with pytest.raises(ValueError, match="n_seeds"):
        figure_grid(chosen, 0)


def test_spec_validation_and_selection() -> None:
    config = FigureConfig("a", "case1")
    with pytest.raises(ValueError, match="kind"):
        FigureSpec("x", "X", "c", "r", "pie", (config,))
    with pytest.raises(ValueError, match="duplicate"):
        FigureSpec("x", "X", "c", "r", "stations", (config, config))
    with pytest.raises(ValueError, match="needs rows"):
        FigureSpec("x", "X", "c", "r", "day", (config,))
    with pytest.raises(ValueError, match="unknown rows"):
        FigureSpec("x", "X", "c", "r", "day", (config,), rows=("pie",))
    with pytest.raises(ValueError, match="'n_evs' or 'willingness'"):
        FigureSpec("x", "X", "c", "r", "match", (config,))
    with pytest.raises(ValueError, match="willingness"):
        FigureConfig("a", "case2", willingness=1.5)
    with pytest.raises(ValueError, match="unknown figure"):
        select_figures("case1,nope")
    assert [f.name for f in select_figures(["bau", "fossil"])] == ["fossil", "bau"]


# ------------------------------------------------------------------ drawing
def _synthetic_inputs(spec: FigureSpec, n_runs: int = 3) -> tuple[dict, pd.DataFrame]:
    rng = np.random.default_rng(5)
    averaged = {c.label: average_series([_synthetic_series(rng) for _ in range(n_runs)])
                for c in spec.configs}  # fmt: skip
    rows, groups = [], {}
    for k, c in enumerate(spec.configs):
        ids = [f"{k}-{r}" for r in range(n_runs)]
        groups[c.label] = ids
        for i in ids:
            rows.append({"run_id": i, "qos": rng.uniform(0.9, 1.0),
                         "pl_total": rng.uniform(0.2, 0.5), "rides_missed": rng.integers(0, 90),
                         "final_soc_low": rng.integers(0, 20),
                         "final_soc_high": rng.integers(20, 80),
                         "energy_pv_kwh": rng.uniform(0, 900),
                         "energy_grid_kwh": rng.uniform(0, 200)})  # fmt: skip
    return averaged, summarize_runs(pd.DataFrame(rows), groups)


@pytest.mark.parametrize("spec", FIGURES, ids=lambda f: f.name)
def test_every_figure_draws_a_png_from_synthetic_data(spec: FigureSpec, tmp_path: Path) -> None:
    averaged, summary = _synthetic_inputs(spec)
    path = draw_figure(spec, tmp_path / f"{spec.name}.png", averaged=averaged, summary=summary,
                       dpi=40)
    assert path == tmp_path / f"{spec.name}.png" and _is_png(path)


def test_plot_functions_write_pngs(tmp_path: Path) -> None:
    rng = np.random.default_rng(1)
    avg = {name: average_series([_synthetic_series(rng) for _ in range(4)])
           for name in ("left", "right")}  # fmt: skip
    fig = plot_day_panels(avg, ("availability", "soc", "power", "incentives", "missed"),
                          title="t")  # fmt: skip
    assert len(fig.axes) >= 10  # 5 rows x 2 columns (+ right axes of the power row)
    assert _is_png(save_png(fig, tmp_path / "sub" / "day.png", dpi=40))
    fig = plot_stations(avg)
    assert len(fig.axes) == 8
    assert _is_png(save_png(fig, tmp_path / "stations.png", dpi=40))
    summary = pd.DataFrame({
        "label": ["a", "b", "c", "d"], "weather": ["sunny", "sunny", "cloudy_am", "cloudy_am"],
        "willingness": [0.0, 1.0, 0.0, 1.0], "rides_missed_mean": [100, 2, 120, 5],
        "rides_missed_half_width": [5, 1, np.nan, 2], "final_soc_low_mean": [10, 2, 12, 3],
        "final_soc_low_half_width": [1, 1, 1, 1], "final_soc_high_mean": [30, 60, 25, 55],
        "final_soc_high_half_width": [2, 2, 2, 2]})  # fmt: skip
    assert _is_png(save_png(plot_versus_willingness(summary), tmp_path / "will.png", dpi=40))
    bars = pd.DataFrame({"label": ["left", "right"], "qos_mean": [94.8, 99.8],
                         "qos_half_width": [0.2, np.nan], "pl_total_mean": [36.7, 37.4],
                         "pl_total_half_width": [0.5, 0.4]})  # fmt: skip
    assert _is_png(save_png(plot_fast_charging(avg, bars), tmp_path / "fast.png", dpi=40))
    match = pd.DataFrame({"label": ["bau 100", "bau 110", "fossil fleet"],
                          "case": ["bau", "bau", "fossil"], "x": [100, 110, 100],
                          "reference": [False, False, True], "qos_mean": [94.5, 97.0, 99.8],
                          "qos_half_width": [0.3, 0.3, 0.1]})  # fmt: skip
    assert _is_png(save_png(plot_match(match, "n_evs"), tmp_path / "match.png", dpi=40))
    with pytest.raises(ValueError, match="empty"):
        plot_day_panels({}, ("soc",))
    with pytest.raises(KeyError, match="lacks"):
        plot_match(match.drop(columns="x"), "n_evs")
    with pytest.raises(ValueError, match="station columns"):
        plot_stations({"a": average_series([pd.DataFrame({"minute": [0], "x": [1.0]})])})


def test_report_lists_every_figure_and_the_command(tmp_path: Path) -> None:
    outputs = []
    for spec in FIGURES:
        summary = pd.DataFrame({"label": [c.label for c in spec.configs], "n_seeds": 2})
        path = tmp_path / f"{spec.name}.png"
        outputs.append(FigureOutput(spec, path, summary, summary[["label", "n_seeds"]], ()))
    report = build_report(outputs, command="ridecharge figures --seeds 2", n_seeds=2,
                          confidence=0.95, band="ci", demand=None, demand_date=None, fixed={},
                          skipped=(), n_failed=0, results_dir=tmp_path)  # fmt: skip
    md, page = to_markdown(report), to_html(report)
    for spec in FIGURES:
        assert f"![{spec.title}]({spec.name}.png)" in md
        assert f'src="{spec.name}.png"' in page
        assert spec.caption[:60] in md
    assert "ridecharge figures --seeds 2" in md and "ridecharge figures --seeds 2" in page
    assert "synthetic" in md and "published (real TLC data)" in md


# ------------------------------------------------------------------ command
def test_figures_command_end_to_end_and_resume(tmp_path: Path) -> None:
    out = tmp_path / "figs"
    argv = ["--only", "fast_charging,fossil", "--seeds", "2", "--out", str(out),
            "--set", "end_minute=400", "--workers", "1", "--quiet"]  # fmt: skip
    assert main_figures(argv) == 0
    for name in ("fossil", "fast_charging"):
        assert _is_png(out / f"{name}.png")
    assert not (out / "case1.png").exists()
    md = (out / "report.md").read_text(encoding="utf-8")
    assert ("ridecharge figures --seeds 2 --only fossil,fast_charging "
            "--set end_minute=400") in md  # catalogue order
    assert md.count("\n## ") == 2 and "synthetic" in md
    assert md.index("## Fossil") < md.index("## Fast charging")
    assert (out / "report.html").is_file()
    runs = sorted((out / "results" / "runs").glob("*.parquet"))
    series = sorted((out / "results" / "series").glob("*.parquet"))
    assert len(runs) == len(series) == 2 * 3  # fossil, case 1 level 2 and fast
    before = {p.name: p.stat().st_mtime_ns for p in runs}
    # Resume: nothing is rerun.
    parser = add_figures_arguments(argparse.ArgumentParser())
    assert figures_command(parser.parse_args(argv)) == 0
    assert {p.name: p.stat().st_mtime_ns for p in runs} == before


def test_figures_command_rejects_bad_input(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    assert main_figures(["--only", "nope", "--out", str(tmp_path)]) == 2
    assert "--only" in capsys.readouterr().err
    assert main_figures(["--seeds", "0", "--out", str(tmp_path)]) == 2
    assert "--seeds" in capsys.readouterr().err
    assert main_figures(["--set", "no_such_field=1", "--only", "fossil",
                         "--out", str(tmp_path)]) == 2  # fmt: skip
    assert "--set" in capsys.readouterr().err
    assert main_figures(["--demand", str(tmp_path / "missing.csv")]) == 2


def test_match_notes_name_the_smallest_matching_fleet_and_willingness() -> None:
    from ridecharge.analysis.figures import _match_notes

    by = {f.name: f for f in FIGURES}
    fleet = by["fleet_size"]
    qos = {c.label: (99.0 if c.case == "fossil" else
                     90.0 + (c.n_evs - 100) * (0.3 if c.case == "bau" else 0.4))
           for c in fleet.configs}  # fmt: skip
    summary = pd.DataFrame({"label": list(qos), "qos_mean": list(qos.values()),
                            "qos_half_width": 0.1})  # fmt: skip
    notes = _match_notes(fleet, summary)
    assert notes[0] == "Fossil fleet (100 vehicles): mean QoS 99.00 %."
    assert any(n.startswith("BAU: 130 EVs (+30)") for n in notes)  # 90 + 30 * 0.3 = 99
    assert any(n.startswith("Case 1: 125 EVs (+25)") for n in notes)
    share = by["willingness_match"]
    qos = {c.label: 99.0 if c.case == "fossil" else 94.0 + 4.0 * c.willingness
           for c in share.configs}  # fmt: skip
    summary = pd.DataFrame({"label": list(qos), "qos_mean": list(qos.values()),
                            "qos_half_width": 0.1})  # fmt: skip
    assert "Case 2: no willingness in the grid reaches it." in _match_notes(share, summary)
    qos = {k: (v + 2.0 if k.startswith("case 2") else v) for k, v in qos.items()}
    summary["qos_mean"] = list(qos.values())
    assert any(n.startswith("Case 2: 80 %") for n in _match_notes(share, summary))
