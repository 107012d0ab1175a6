"""The findings page ``schemes.md``: the claim in words, the slot, day and stress tables."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import pandas as pd

from ridecharge.analysis.schemes.definitions import REFERENCE
from ridecharge.analysis.schemes.interleaving import CYCLE_KINDS
from ridecharge.analysis.stats import format_interval

__all__ = ["claim_sentence", "to_markdown"]


def _num(value: float | None, digits: int = 2) -> str:
    if value is None or not math.isfinite(value):
        return "—"
    return f"{value:.{digits}f}"


def _sci(value: float | None) -> str:
    if value is None or not math.isfinite(value):
        return "—"
    return "0" if value == 0 else f"{value:.1e}"


def _slot_table_lines(table: pd.DataFrame, first: str) -> list[str]:
    lines = [
        f"| {first} | scheme | slots | mean sweeps | max | converged % | cycle % (n) "
        "| maxiter % (n) "
        "| certified % | NI gap p50 | p99 | max | merit (n, max, > tol) | same dispatch % "
        "| x ≠ x(0) % | L_s < 0 % |",
        "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|---:|---:|---:|",
    ]
    for row in table.to_dict("records"):
        merit = (f"{row['merit_n']}, {_sci(row['merit_max'])}, {row['merit_nonzero']}"
                 if row["merit_n"] else "—")  # fmt: skip
        lines.append(
            f"| {row[first]} | {row['scheme']} | {row['slots']} | {row['nit_mean']:.2f} "
            f"| {row['nit_max']} | {row['converged_pct']:.2f} | {row['cycle_pct']:.2f} "
            f"({row['n_cycle']}) | {row['maxiter_pct']:.2f} ({row['n_maxiter']}) "
            f"| {row['certified_pct']:.2f} | {_sci(row['gap_p50'])} "
            f"| {_sci(row['gap_p99'])} | {_sci(row['gap_max'])} | {merit} "
            f"| {row['same_dispatch_pct']:.1f} | {_num(row['moved_pct'], 1)} "
            f"| {row['negative_loss_pct']:.1f} |"
        )
    return lines


def claim_sentence(claim: Mapping[str, Any], where: str) -> str:
    """The plain statement of :func:`paper_claim` (one paragraph of Markdown)."""
    n, ok = claim["slots"], claim["certified"]
    share = 100.0 * ok / n if n else math.nan
    text = (f"**{where}: the point dispatched by the paper's scheme ({claim['scheme']}) is a "
            f"Nash equilibrium (each player's gain and the violation <= 1e-8 x that player's "
            f"own scale) in {ok} of {n} slots "
            f"({share:.2f} %).**"
            + (f" {claim['with_puc']} of the slots have a feasible charge pair (the PUC plays; in "
               "the others the game reduces to the RSP's assignment)." if claim.get("with_puc", -1)
               >= 0 else "")
            + f" Status: {claim['converged']} converged, {claim['cycle']} "
            f"cycled, {claim['maxiter']} hit maxiter; largest NI gap {_sci(claim['gap_max'])}.")
    if claim["holds"]:
        text += " The claim holds in every slot."
    else:
        bad = claim["failures"]
        by_status: dict[str, int] = {}
        for rec in bad:
            by_status[rec.get("status", "?")] = by_status.get(rec.get("status", "?"), 0) + 1
        parts = ", ".join(f"{v} {k}" for k, v in sorted(by_status.items()))
        text += f" It fails in {len(bad)} slots ({parts})"
        if bad and "negative_loss" in bad[0]:
            neg = sum(bool(r["negative_loss"]) for r in bad)
            text += f"; {neg} of them have a station with L_s < 0"
        text += "."
    return text


def to_markdown(
    slot_table: pd.DataFrame,
    claim: Mapping[str, Any],
    day_table: pd.DataFrame | None = None,
    stress_table: pd.DataFrame | None = None,
    stress_claim: Mapping[str, Any] | None = None,
    *,
    interleaving: Mapping[str, int] | None = None,
    notes: Sequence[str] = (),
) -> str:
    """The findings page: the claim, per-slot, whole-day and stress tables.

    Parameters
    ----------
    slot_table : DataFrame
        :func:`summarize_slots` of the day runs (by config and scheme).
    claim : mapping
        :func:`paper_claim` of the day runs.
    day_table : DataFrame, optional
        :func:`summarize_days`.
    stress_table : DataFrame, optional
        :func:`summarize_slots` of the stress set (by scheme).
    stress_claim : mapping, optional
        :func:`paper_claim` of the stress set.
    interleaving : mapping of str to int, optional
        Counts of the stress set's Jacobi cycle kinds
        (``"spec <kind>"`` and ``"crossed <kind>"`` keys).
    notes : sequence of str
        Extra bullet points (command, seeds, demand).

    Returns
    -------
    str
    """
    lines = ["# Best-response schemes: is every slot a Nash equilibrium?", ""]
    lines += [f"- {note}" for note in notes]
    lines += ["", "## The paper's claim", "", claim_sentence(claim, "Our day runs"), ""]
    if stress_claim is not None:
        lines += [claim_sentence(stress_claim, "Random stress slots with L_s of both signs"), ""]
    lines += [
        "A Gauss–Seidel fixed point of this game is an equilibrium by construction (the EVs' "
        "response does not depend on the assignment, assignments are integral), so a zero NI "
        "gap at convergence checks the code; the informative slots are those that cycle or hit "
        "maxiter, and those are where the claim can fail.",
        "",
        "## Per slot, identical instances",
        "",
        "Every slot of each day run was re-solved with every scheme. *certified*: NI gap and "
        "station-bound violation <= 1e-8 x (1 + |RSP cost| + EV cost + PUC cost). *merit*: "
        "Fukushima's regularized gap (H = I) on the sampled slots, with the number above its "
        "tolerance (values of order -1e-13 are round-off). *same dispatch*: same assignment "
        "as Gauss–Seidel. *x ≠ x(0)*: the dispatched assignment differs from the RSP's answer "
        "to the EVs' incentives alone, i.e. the charge incentives changed it. *L_s < 0*: some "
        "station with a charge request has a negative loss target.",
        "",
        *_slot_table_lines(slot_table, "config"),
        "",
        "![sweeps per slot](nit_hist.png)",
        "",
        "![NI gap per slot](gap_hist.png)",
        "",
    ]
    if day_table is not None and len(day_table):
        level = 95
        lines += [
            "## Whole day: effect on QoS and PL",
            "",
            f"Mean ± {level} % Student-t half-width over seeds; Δ is the paired difference to "
            "Gauss–Seidel over the same seeds (common random numbers) [percentage points]. "
            "Slot counts are summed over seeds.",
            "",
            "| config | scheme | seeds | QoS [%] | ΔQoS | PL [%] | ΔPL | slots | certified "
            "| cycled | maxiter |",
            "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
        ]
        for row in day_table.to_dict("records"):
            lines.append(
                f"| {row['config']} | {row['scheme']} | {row['n_seeds']} "
                f"| {format_interval(row['qos_mean'], row['qos_half_width'])} "
                f"| {format_interval(row['dqos_mean'], row['dqos_half_width'], 3)} "
                f"| {format_interval(row['pl_mean'], row['pl_half_width'])} "
                f"| {format_interval(row['dpl_mean'], row['dpl_half_width'], 3)} "
                f"| {row['slots_total']} "
                f"| {row['slots_certified']} | {row['slots_cycled']} | {row['slots_maxiter']} |"
            )
        lines.append("")
    if stress_table is not None and len(stress_table):
        lines += [
            "## Off the paper's data: random slots with L_s of both signs",
            "",
            "Random slots (`ridecharge.analysis.schemes.stress_instances`: 30 EVs, 6 rides, 6 charge "
            "requests, continuous costs, L_s ~ U(-2, 2)). With L_s < 0 the PUC deters the EV "
            "the RSP assigns at its station; the RSP moves it, the canonical PUC response (0 on "
            "unassigned pairs) drops the deterrent, the RSP moves back: Algorithm 1 cycles and "
            "dispatches a point that is not an equilibrium.",
            "",
            *_slot_table_lines(stress_table.assign(set="stress"), "set"),
            "",
        ]
        prox = stress_table[stress_table["scheme"] != REFERENCE]
        if len(prox):
            # the first row with the highest share (a stable sort keeps the scheme order)
            best = prox.sort_values("certified_pct", ascending=False, kind="stable").iloc[0]
            lines += [
                f"Equilibria exist in these slots all the same: *{best['scheme']}* dispatches a "
                f"certified point in {best['certified_pct']:.1f} % of them. The PUC may keep a "
                "negative incentive on a pair it does not want assigned at no cost to itself "
                "(its minimisers are not unique); a proximal step leaves incentives on "
                "unassigned pairs where they were and so reaches these threat equilibria, "
                "which the canonical response of Algorithm 1 throws away.",
                "",
            ]
    if interleaving:
        spec = {k[5:]: v for k, v in interleaving.items() if k.startswith("spec ")}
        crossed = {k[8:]: v for k, v in interleaving.items() if k.startswith("crossed ")}
        lines += [
            "## Jacobi cycles and the two interleaved Gauss–Seidel runs",
            "",
            "Undamped Jacobi splits into Gauss–Seidel with the PUC first from x(0) and "
            "Gauss–Seidel with the RSP first from y(0) (`ridecharge.analysis.schemes.interleaving_check` "
            "verifies the identity on every Jacobi iterate). *artefact*: both runs converge and "
            "Jacobi cycles between points mixing their blocks; *inherited*: the Jacobi cycle is "
            "a Gauss–Seidel cycle, run twice as slowly.",
            "",
            "| start | " + " | ".join(CYCLE_KINDS) + " |",
            "|---|" + "---:|" * len(CYCLE_KINDS),
            "| SPEC start x(0) = RSP(y(0)) | " + " | ".join(str(spec.get(k, 0))
                                                         for k in CYCLE_KINDS) + " |",
            "| crossed start (x(0) answers y_C = l_max) | " + " | ".join(
                str(crossed.get(k, 0)) for k in CYCLE_KINDS) + " |",
            "",
        ]
    return "\n".join(lines) + "\n"
