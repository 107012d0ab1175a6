"""ridecharge.analysis.stats: the Student-t interval, its clipping to a physical range, the few-seeds warning.

Ground truth: the t quantiles are hand values from a printed t table
(t_{0.975, 2} = 4.303, t_{0.975, 4} = 2.776, t_{0.95, 3} = 2.353), not scipy.
"""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from hypothesis import given
from hypothesis import strategies as st

from ridecharge.analysis.figures import average_series, metric_bounds, series_bounds, summarize_runs
from ridecharge.analysis.stats import (
    MIN_SEEDS,
    FewSeedsWarning,
    clip_interval,
    few_seeds_as_messages,
    format_interval,
    mean_ci,
    t_half_width,
    warn_few_seeds,
)
from ridecharge.analysis.table import build_table


def test_half_width_matches_the_printed_t_table() -> None:
    # n = 3, s = 1: 4.303 / sqrt(3); n = 5, s = 2: 2.776 * 2 / sqrt(5); 90 %, n = 4: 2.353 / 2
    got = t_half_width([1.0, 2.0, 1.0], [3, 5, 4], 0.95)
    assert got[:2] == pytest.approx([4.303 / math.sqrt(3), 2.776 * 2 / math.sqrt(5)], abs=1e-3)
    assert float(t_half_width(1.0, 4, 0.90)) == pytest.approx(2.353 / 2, abs=1e-3)
    assert np.isnan(t_half_width(1.0, 1)) and np.isnan(t_half_width(1.0, 0))


def test_mean_ci_on_hand_values() -> None:
    ci = mean_ci([1.0, 2.0, 3.0, 4.0, 5.0])  # mean 3, s = sqrt(2.5)
    assert ci.mean == 3.0 and ci.n == 5
    assert ci.half_width == pytest.approx(2.776 * math.sqrt(2.5) / math.sqrt(5), abs=1e-3)
    assert (ci.low, ci.high) == pytest.approx((3 - ci.half_width, 3 + ci.half_width))
    assert not ci.clipped


def test_interval_is_clipped_to_the_physical_range_and_flagged() -> None:
    # QoS of 5 seeds near 100 %: the t interval passes 100, the clipped one stops there
    values = [100.0, 100.0, 100.0, 100.0, 97.0]
    free = mean_ci(values)
    assert free.high > 100.0
    ci = mean_ci(values, bounds=(0.0, 100.0))
    assert ci.high == 100.0 and ci.low == pytest.approx(free.low) and ci.clipped
    assert ci.half_width == free.half_width  # the t half-width itself is not changed
    low = mean_ci([0.0, 0.0, 0.0, 0.0, 3.0], bounds=(0.0, 100.0))
    assert low.low == 0.0 and low.high == pytest.approx(free.high - 98.8, abs=1e-9)  # mirror


def test_clip_interval_keeps_nan_and_checks_bounds() -> None:
    lo, hi = clip_interval([-1.0, np.nan, 5.0], [3.0, np.nan, 150.0], (0.0, 100.0))
    assert lo[0] == 0.0 and np.isnan(lo[1]) and lo[2] == 5.0
    assert hi[0] == 3.0 and np.isnan(hi[1]) and hi[2] == 100.0
    with pytest.raises(ValueError, match="bounds"):
        clip_interval(0.0, 1.0, (1.0, 0.0))
    with pytest.raises(ValueError, match="confidence"):
        mean_ci([1.0, 2.0], confidence=1.0)


@pytest.mark.parametrize("n", [1, 2, MIN_SEEDS - 1])
def test_few_seeds_warn(n: int) -> None:
    with pytest.warns(FewSeedsWarning, match=f"QoS: .* from {n} seed"):
        mean_ci(np.arange(n, dtype=float), what="QoS")


def test_enough_seeds_or_none_do_not_warn() -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        mean_ci(np.arange(MIN_SEEDS, dtype=float))
        mean_ci([])  # nothing ran: no interval, nothing to warn about
        warn_few_seeds(0)


def test_build_table_clips_and_warns_once() -> None:
    rows = pd.DataFrame({"case": ["case2"] * 2, "weather": ["sunny"] * 2,
                         "willingness": [1.0, 1.0], "qos": [1.0, 0.99], "pl_total": [0.4, 0.5]})
    with pytest.warns(FewSeedsWarning) as record:
        table = build_table(rows)
    assert len([w for w in record if issubclass(w.category, FewSeedsWarning)]) == 1
    row = table[table["config"] == "case 2, sunny, 100 %"].iloc[0]
    assert row["qos_mean"] + row["qos_half_width"] > 100.0  # the unclipped t interval passes 100
    assert row["qos_high"] == 100.0


def test_average_series_bands_stay_within_the_fleet() -> None:
    # 2 runs, 100 EVs: idle counts 0 and 100 give a t band of about -585..685
    runs = [pd.DataFrame({"minute": [0], "n_idle": [v], "mean_ride_incentive": [v]})
            for v in (0.0, 100.0)]
    with pytest.warns(FewSeedsWarning):
        avg = average_series(runs, bounds=series_bounds(["n_idle"], 100))
    mean, low, high = avg.get("n_idle")
    assert (low[0], mean[0], high[0]) == (0.0, 50.0, 100.0)
    _, raw_low, _ = avg.get("mean_ride_incentive")  # no range known: not clipped
    assert raw_low[0] < -500


def test_series_and_metric_bounds() -> None:
    bounds = series_bounds(["n_idle", "soc_high", "pv_kw_3", "rides_missed_cum",
                            "mean_charge_incentive"], 40)
    assert bounds["n_idle"] == (0.0, 40.0) and bounds["soc_high"] == (0.0, 40.0)
    assert bounds["pv_kw_3"] == (0.0, math.inf) and bounds["rides_missed_cum"][0] == 0.0
    assert "mean_charge_incentive" not in bounds
    assert metric_bounds("qos", 100) == (0.0, 100.0)
    assert metric_bounds("final_soc_low", 100) == (0.0, 100.0)
    assert metric_bounds("rides_missed", 100) == (0.0, math.inf)


def test_summarize_runs_clips_counts_to_the_fleet() -> None:
    results = pd.DataFrame({"run_id": ["a", "b"], "n_evs": [10, 10],
                            "final_soc_low": [0.0, 10.0], "qos": [0.5, 1.0]})
    with pytest.warns(FewSeedsWarning):
        summary = summarize_runs(results, {"x": ["a", "b"]},
                                 metrics=(("final_soc_low", "low", 1.0), ("qos", "QoS", 100.0)))
    row = summary.iloc[0]
    assert (row["final_soc_low_low"], row["final_soc_low_high"]) == (0.0, 10.0)
    assert row["qos_high"] == 100.0 and row["qos_low"] == 0.0


@given(st.lists(st.floats(0, 100), min_size=2, max_size=30), st.floats(0.5, 0.99))
def test_clipped_interval_is_inside_the_range_and_contains_the_mean(values: list[float],
                                                                     level: float) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FewSeedsWarning)
        ci = mean_ci(values, level, bounds=(0.0, 100.0))
    assert 0.0 <= ci.low <= ci.mean + 1e-9 and ci.mean - 1e-9 <= ci.high <= 100.0


def test_few_seeds_become_one_line_messages(capsys: pytest.CaptureFixture[str]) -> None:
    with few_seeds_as_messages("ridecharge table"):
        mean_ci([1.0, 2.0], what="QoS")
        mean_ci([1.0, 3.0], what="QoS")  # the same text: printed once
    err = capsys.readouterr().err.splitlines()
    assert err == ["ridecharge table: warning: QoS: a Student-t interval from 2 seed(s) says "
                   "little (fewer than 5); run more seeds (--seeds 5 or more)."]


def test_other_warnings_pass_through() -> None:
    with pytest.warns(UserWarning, match="something else"), few_seeds_as_messages("x"):
        warnings.warn("something else", UserWarning, stacklevel=1)


def test_table_command_prints_the_few_seeds_message(tmp_path: Path,
                                                   capsys: pytest.CaptureFixture[str]) -> None:
    from ridecharge.analysis.table import main_table

    argv = ["--seeds", "2", "--fleet", "10", "--out", str(tmp_path / "t"), "--workers", "1",
            "--set", "end_minute=370", "--quiet"]
    with warnings.catch_warnings():
        warnings.simplefilter("error", FewSeedsWarning)  # it must not escape as a warning
        assert main_table(argv) == 0
    assert "ridecharge table: warning: Table 2 (fewest seeds of a row): a Student-t interval " \
           "from 2 seed(s)" in capsys.readouterr().err


def test_format_interval_cells() -> None:
    assert format_interval(95.1234, 1.2345) == "95.12 ± 1.23"
    # scale multiplies both numbers (a fraction printed in %)
    assert format_interval(0.9512, 0.0123, 1, scale=100.0) == "95.1 ± 1.2"
    assert format_interval(0.25, 0.001, 3) == "0.250 ± 0.001"
    # one seed: no half-width, the mean alone; no run: the missing text
    assert format_interval(95.1234, math.nan) == "95.12"
    assert format_interval(0.5, math.inf, 1, scale=100.0) == "50.0"
    assert format_interval(math.nan, 1.0) == "not run"
    assert format_interval(math.nan, math.nan, missing="n/a") == "n/a"

