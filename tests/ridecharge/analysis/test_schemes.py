"""Tests of ridecharge.analysis.schemes: scheme comparison, interleaving check, tables, command."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from hypothesis import given
from hypothesis import strategies as st

from ridecharge.analysis.schemes import (
    REFERENCE,
    SCHEMES,
    Scheme,
    SlotComparisonRun,
    claim_sentence,
    compare_instance,
    comparison_grid,
    crossed_start,
    day_grid,
    interleaving_check,
    main_schemes,
    paper_claim,
    summarize_days,
    summarize_slots,
)
from ridecharge.slot import SlotInstance, random_slot_instance, solve_slot


def one_ev_slot(charge_cost: float, loss: float) -> SlotInstance:
    """One EV, one ride (cost 1, bid 0.5), one charge request at one station.

    With ``charge_cost=1, loss=1`` the slot has two pure equilibria (ride with
    y_C = 0; charge with y_C = 1). With ``charge_cost=0.25, loss=-1`` the RSP
    prefers the charge without incentive and the PUC deters it (y_C = -1);
    the only equilibria are "threats": ride, with y_C < -0.25 left on the
    unassigned charge pair, which the canonical PUC response (0 there) never
    keeps.
    """
    return SlotInstance(
        ride_cost=[[1.0]], charge_cost=[[charge_cost]], ride_feasible=[[True]],
        charge_feasible=[[True]], ride_fixed_incentive=[[0.5]], charge_station=np.array([0]),
        loss_target=[loss], rho_min=[-5.0], rho_max=[5.0],
    )  # fmt: skip


# ------------------------------------------------------------------ interleaving
def test_jacobi_two_cycle_is_an_artefact_of_two_gauss_seidel_runs():
    inst = one_ev_slot(1.0, 1.0)
    # from the SPEC start both orders are one run: Jacobi converges
    assert interleaving_check(inst).kind == "none"
    z0 = crossed_start(inst)
    np.testing.assert_array_equal(z0, [0.0, 1.0, 0.5, 0.0])  # x = charge, y = (clip(w), 0)
    check = interleaving_check(inst, z0)
    assert check.jacobi_status == "cycle"
    assert check.jacobi_cycle_length == 2
    assert check.interleaved
    assert check.puc_first_status == check.rsp_first_status == "converged"
    assert check.distinct_limits
    assert check.kind == "artefact"


def test_deterrent_slot_cycles_under_algorithm1_but_has_a_threat_equilibrium():
    inst = one_ev_slot(0.25, -1.0)
    gs = solve_slot(inst)
    assert gs.status == "cycle" and gs.cycle_length == 2
    assert not gs.certified and gs.ni_gap > 0.5
    assert gs.ni_gains["puc"] > 0.5
    prox = solve_slot(inst, proximal=0.5, certificate="merit")
    assert prox.status == "converged" and prox.certified
    assert prox.ride_ev[0] == 0 and prox.charge_ev[0] == -1
    assert prox.y[0, 1] < -0.25  # the deterrent the PUC keeps on the unassigned pair
    assert prox.merit <= prox.merit_tol
    check = interleaving_check(inst)
    assert check.kind == "inherited" and check.jacobi_cycle_length == 4
    rows = pd.DataFrame(compare_instance(inst))
    rows["config"], rows["seed"], rows["minute"] = "toy", 0, 600
    claim = paper_claim(rows)
    assert not claim["holds"]
    assert claim["cycle"] == 1 and claim["certified"] == 0
    assert claim["failures"][0]["status"] == "cycle"
    assert claim["failures"][0]["negative_loss"]
    assert "fails in 1 slots (1 cycle)" in claim_sentence(claim, "toy")


def test_damped_jacobi_is_not_an_interleaving():
    check = interleaving_check(one_ev_slot(0.25, -1.0), damping=0.5)
    assert not check.interleaved
    assert check.kind == "not-interleaved"


@given(seed=st.integers(0, 2**32 - 1), loss_low=st.sampled_from([-2.0, 0.0]))
def test_undamped_jacobi_from_spec_start_is_interleaved_never_an_artefact(seed, loss_low):
    inst = random_slot_instance(seed, n_evs=8, n_rides=3, n_charges=3, integer_costs=False,
                                charge_density=0.5, loss_range=(loss_low, 2.0))  # fmt: skip
    if not inst.feasible.any():
        return
    check = interleaving_check(inst)
    assert check.interleaved
    assert check.kind != "artefact"
    gs, jac = solve_slot(inst), solve_slot(inst, method="jacobi")
    assert jac.status == gs.status
    if gs.status == "cycle":
        assert jac.cycle_length == 2 * gs.cycle_length
    else:
        np.testing.assert_array_equal(jac.ride_ev, gs.ride_ev)
        np.testing.assert_array_equal(jac.charge_ev, gs.charge_ev)


# ------------------------------------------------------------------ per slot
def test_compare_instance_rows():
    inst = random_slot_instance(3, n_evs=15, n_rides=3, n_charges=3, charge_density=0.4)
    rows = compare_instance(inst, merit=True)
    assert [r["scheme"] for r in rows] == [s.name for s in SCHEMES]
    assert rows[0]["same_dispatch"]
    for row in rows:
        # per player, each gain against its own scale: implies the summed test
        assert not row["certified"] or row["ni_gap"] <= 1e-8 * row["scale"]
        assert math.isclose(row["ni_gap"], row["gain_rsp"] + row["gain_evs"] + row["gain_puc"],
                            abs_tol=1e-12)  # fmt: skip
        assert math.isfinite(row["merit"])
        assert not row["merit_zero"] or row["merit"] <= row["merit_tol"]  # blocks: implies sum
        assert row["cycle_kind"] == ("" if row["scheme"].startswith("gauss") else "none")
        assert isinstance(row["moved_from_start"], bool)
    without = compare_instance(inst)
    assert all(math.isnan(r["merit"]) and not r["merit_zero"] for r in without)


def _rows(**columns):
    n = len(next(iter(columns.values())))
    base = {
        "config": ["c"] * n, "scheme": [REFERENCE] * n, "nit": [1] * n,
        "status": ["converged"] * n, "cycle_length": [0] * n, "ni_gap": [0.0] * n,
        "certified": [True] * n, "merit": [math.nan] * n, "merit_tol": [math.nan] * n,
        "merit_zero": [False] * n,
        "same_dispatch": [True] * n, "cycle_kind": [""] * n, "negative_loss": [False] * n,
        "moved_from_start": [False] * n,
    }  # fmt: skip
    base.update(columns)
    return pd.DataFrame(base)


def test_summarize_slots_math():
    rows = _rows(
        scheme=["jacobi", "jacobi", "jacobi", "jacobi", REFERENCE],
        nit=[1, 2, 4, 5, 2],
        status=["converged", "converged", "cycle", "maxiter", "converged"],
        cycle_length=[0, 0, 2, 0, 0],
        ni_gap=[0.0, 0.0, 1.0, 3.0, 0.0],
        certified=[True, True, False, False, True],
        # row 0: below the summed tolerance, yet one block above its own: nonzero
        merit=[5e-7, math.nan, 2.0, math.nan, math.nan],
        merit_tol=[1e-6, math.nan, 1e-6, math.nan, math.nan],
        merit_zero=[False, False, False, False, False],
        same_dispatch=[True, False, False, True, True],
        cycle_kind=["none", "none", "artefact", "none", ""],
        negative_loss=[False, False, True, True, False],
        moved_from_start=[True, False, False, False, False],
    )
    table = summarize_slots(rows)
    assert list(table["scheme"]) == [REFERENCE, "jacobi"]  # the schemes' order, not the rows'
    jac = table.iloc[1]
    assert jac["slots"] == 4 and jac["nit_mean"] == 3.0 and jac["nit_max"] == 5
    assert jac["converged_pct"] == 50.0 and jac["cycle_pct"] == 25.0
    assert jac["maxiter_pct"] == 25.0 and jac["certified_pct"] == 50.0
    assert jac["n_cycle"] == 1 and jac["n_maxiter"] == 1
    assert jac["not_certified"] == 2
    assert jac["gap_p50"] == 0.5 and jac["gap_max"] == 3.0
    assert math.isclose(jac["gap_p90"], np.quantile([0, 0, 1, 3], 0.9))
    assert jac["merit_n"] == 2 and jac["merit_max"] == 2.0 and jac["merit_nonzero"] == 2
    assert jac["same_dispatch_pct"] == 50.0
    assert jac["cycles_len2"] == 1 and jac["jacobi_artefact"] == 1
    assert jac["negative_loss_pct"] == 50.0 and jac["moved_pct"] == 25.0
    claim = paper_claim(rows)
    assert claim["holds"] and claim["slots"] == 1 and claim["certified"] == 1


def test_summarize_slots_orders_groups_by_appearance_and_schemes_by_list():
    rows = _rows(config=["b", "b", "a", "a"], scheme=["jacobi", REFERENCE, "jacobi", REFERENCE])
    table = summarize_slots(rows)
    assert list(zip(table["config"], table["scheme"], strict=True)) == [
        ("b", REFERENCE), ("b", "jacobi"), ("a", REFERENCE), ("a", "jacobi")]
    assert (table["slots"] == 1).all()


def test_summarize_days_paired_differences():
    gs = SCHEMES[0].overrides()
    prox = SCHEMES[2].overrides()
    import json

    frame = pd.DataFrame({
        "case": ["case1"] * 6, "weather": ["sunny"] * 6, "willingness": [0.0] * 6,
        "replicate": [0, 1, 2, 0, 1, 2],
        "overrides": [json.dumps(gs)] * 3 + [json.dumps(prox)] * 3,
        "qos": [0.90, 0.92, 0.94, 0.91, 0.93, 0.95],
        "pl_total": [0.30, 0.40, 0.50, 0.30, 0.40, 0.53],
        "slots_total": [10] * 6, "slots_certified": [10] * 6,
        "slots_cycled": [0] * 6, "slots_maxiter": [0] * 6,
    })  # fmt: skip
    table = summarize_days(frame)
    case1 = table[table["config"] == "case 1, sunny"].set_index("scheme")
    assert case1.loc[REFERENCE, "n_seeds"] == 3
    assert math.isclose(case1.loc[REFERENCE, "qos_mean"], 92.0)
    assert case1.loc[REFERENCE, "dqos_mean"] == 0.0
    row = case1.loc[SCHEMES[2].name]
    assert math.isclose(row["dqos_mean"], 1.0)  # +1 point in every seed: zero spread
    assert math.isclose(row["dqos_half_width"], 0.0, abs_tol=1e-9)
    assert math.isclose(row["dpl_mean"], 1.0)  # (0 + 0 + 3) / 3
    assert row["dpl_half_width"] > 0
    assert row["slots_total"] == 30
    assert case1.loc["jacobi", "n_seeds"] == 0  # not run: no rows, nan statistics
    assert math.isnan(case1.loc["jacobi", "qos_mean"])


# ------------------------------------------------------------------ grids
def test_scheme_validation_and_overrides():
    with pytest.raises(ValueError, match="method"):
        Scheme("x", "newton")
    with pytest.raises(ValueError, match="damping"):
        Scheme("x", "jacobi", damping=0.0)
    with pytest.raises(ValueError, match="proximal"):
        Scheme("x", "jacobi", proximal=-1.0)
    assert SCHEMES[3].overrides() == {"slot_method": "jacobi", "slot_proximal": 0.0,
                                      "slot_damping": 0.5}  # fmt: skip
    specs = day_grid(2, fixed={"end_minute": 400})
    assert len(specs) == len(SCHEMES) * 2 * 2
    assert {s.seed for s in specs} == {s.seed for s in comparison_grid(2)}  # common seeds
    with pytest.raises(ValueError, match="slot_method"):
        day_grid(1, fixed={"slot_method": "jacobi"})


def test_comparison_run_reproduces_the_simulation():
    spec = comparison_grid(1, fixed={"end_minute": 400})[0]
    metrics, rows = SlotComparisonRun(merit_slots=3)(spec)
    assert metrics["slots_compared"] > 0
    assert metrics["reference_reproduced"] == metrics["slots_compared"]
    assert len(rows) == metrics["slots_compared"] * len(SCHEMES)
    assert rows["merit_sampled"].sum() == 3 * len(SCHEMES)
    assert rows.loc[rows["merit_sampled"], "merit"].notna().all()
    assert rows["minute"].between(360, 399).all()


# ------------------------------------------------------------------ command
def test_command_end_to_end(tmp_path, capsys):
    out = tmp_path / "schemes"
    argv = ["--seeds", "1", "--out", str(out), "--workers", "1", "--quiet", "--merit-slots",
            "2", "--stress", "4", "--set", "end_minute=390"]  # fmt: skip
    assert main_schemes(argv) == 0
    for name in ("schemes.md", "schemes.csv", "slots.csv", "days.csv", "stress.csv",
                 "nit_hist.png", "gap_hist.png"):  # fmt: skip
        assert (out / name).is_file(), name
    page = (out / "schemes.md").read_text()
    assert "Our day runs: the point dispatched by the paper's scheme" in page
    assert "ridecharge schemes --seeds 1" in page
    assert "Random stress slots" in page
    days = pd.read_csv(out / "days.csv")
    assert set(days["scheme"]) == {s.name for s in SCHEMES}
    assert (days["n_seeds"] == 1).all()
    # resume: a second call runs nothing new
    assert main_schemes(argv) == 0
    assert "ran 0, skipped" in capsys.readouterr().err


def test_command_usage_errors(tmp_path, capsys):
    assert main_schemes(["--seeds", "0", "--out", str(tmp_path)]) == 2
    assert "--seeds" in capsys.readouterr().err
    assert main_schemes(["--set", "nonsense", "--out", str(tmp_path)]) == 2
    assert main_schemes(["--set", "no_such_field=1", "--out", str(tmp_path)]) == 2
