"""Statistics of the comparison: per-scheme slot tables, the paper's claim, whole days."""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from typing import Any

import numpy as np
import pandas as pd

from ridecharge.analysis.schemes.definitions import DAY_CONFIGS, REFERENCE, SCHEMES, Scheme
from ridecharge.analysis.stats import mean_ci
from ridecharge.analysis.table import TableConfig

__all__ = ["paper_claim", "summarize_days", "summarize_slots"]

_QUANTILES = (0.5, 0.9, 0.99)


def summarize_slots(rows: pd.DataFrame, *, by: Sequence[str] = ("config", "scheme"),
                    schemes: Sequence[Scheme] = SCHEMES) -> pd.DataFrame:
    """Per-scheme statistics of per-slot rows (:func:`compare_instance` columns).

    Parameters
    ----------
    rows : DataFrame
        One row per slot and scheme.
    by : sequence of str
        Grouping columns (each group one table row), in order; schemes in
        the order of ``schemes``.
    schemes : sequence of Scheme
        Sets the order of the scheme rows.

    Returns
    -------
    DataFrame
        Columns ``by`` then ``slots``, ``nit_mean``, ``nit_max``,
        ``converged_pct``, ``cycle_pct``, ``maxiter_pct``, ``n_cycle``,
        ``n_maxiter`` (counts), ``certified_pct``,
        ``not_certified`` (count), ``gap_p50``, ``gap_p90``, ``gap_p99``,
        ``gap_max`` [cost units], ``merit_n`` (slots with the merit),
        ``merit_max``, ``merit_nonzero`` (a block's merit above its own tolerance),
        ``same_dispatch_pct``, ``cycles_len2`` (cycles of period 2),
        ``jacobi_artefact`` (Jacobi cycles classified ``"artefact"``),
        ``negative_loss_pct`` (slots with some ``L_s < 0``), ``moved_pct``
        (dispatched assignment differs from ``x(0)``). Percentages in [%].
    """
    order = {s.name: i for i, s in enumerate(schemes)}
    out = []
    by = list(by)
    for key, group in rows.groupby(by, sort=False):
        key = key if isinstance(key, tuple) else (key,)
        n = len(group)
        gap = group["ni_gap"].to_numpy(dtype=float)
        quant = np.quantile(gap, _QUANTILES) if n else [math.nan] * len(_QUANTILES)
        merit_rows = group[group["merit"].notna()] if "merit" in group else group.iloc[:0]
        out.append({
            **dict(zip(by, key, strict=True)),
            "slots": n,
            "nit_mean": float(group["nit"].mean()),
            "nit_max": int(group["nit"].max()),
            "converged_pct": 100.0 * float((group["status"] == "converged").mean()),
            "cycle_pct": 100.0 * float((group["status"] == "cycle").mean()),
            "maxiter_pct": 100.0 * float((group["status"] == "maxiter").mean()),
            "n_cycle": int((group["status"] == "cycle").sum()),
            "n_maxiter": int((group["status"] == "maxiter").sum()),
            "certified_pct": 100.0 * float(group["certified"].mean()),
            "not_certified": int((~group["certified"].astype(bool)).sum()),
            "gap_p50": float(quant[0]), "gap_p90": float(quant[1]), "gap_p99": float(quant[2]),
            "gap_max": float(gap.max()) if n else math.nan,
            "merit_n": len(merit_rows),
            "merit_max": float(merit_rows["merit"].max()) if len(merit_rows) else math.nan,
            "merit_nonzero": int((~merit_rows["merit_zero"].astype(bool)).sum()),
            "same_dispatch_pct": 100.0 * float(group["same_dispatch"].mean()),
            "cycles_len2": int((group["cycle_length"] == 2).sum()),
            "jacobi_artefact": int((group["cycle_kind"] == "artefact").sum()),
            "negative_loss_pct": 100.0 * float(group["negative_loss"].mean()),
            "moved_pct": 100.0 * float(group["moved_from_start"].mean())
            if "moved_from_start" in group else math.nan,
        })  # fmt: skip
    table = pd.DataFrame(out)
    if "scheme" in by and len(table):
        others = [c for c in by if c != "scheme"]
        # groups in order of first appearance, schemes in the order of `schemes`
        group_rank = table.groupby(others, sort=False).ngroup() if others else 0
        scheme_rank = table["scheme"].map(lambda s: order.get(s, len(order)))
        table = table.assign(_a=group_rank, _b=scheme_rank)
        table = table.sort_values(["_a", "_b"], kind="stable").drop(columns=["_a", "_b"])
    return table.reset_index(drop=True)


def paper_claim(rows: pd.DataFrame, *, scheme: str = REFERENCE) -> dict[str, Any]:
    """How often the paper's scheme dispatches a Nash equilibrium, and where not.

    Parameters
    ----------
    rows : DataFrame
        Per-slot rows (:func:`compare_instance` columns, with ``config``,
        ``seed`` and ``minute`` where available).
    scheme : str
        The scheme whose dispatched points are judged.

    Returns
    -------
    dict
        ``slots``, ``with_puc`` (slots with a feasible charge pair, where the
        PUC has a variable; -1 if unknown), ``certified`` (NI gap and
        violation ``<= 1e-8 scale``),
        ``converged``, ``cycle``, ``maxiter``, ``gap_max``, ``holds``
        (every dispatched point certified) and ``failures``: a list of dicts
        (``config``, ``seed``, ``minute``, ``status``, ``ni_gap``, gains) for
        the slots that are not certified.
    """
    sub = rows[rows["scheme"] == scheme]
    bad = sub[~sub["certified"].astype(bool)]
    cols = [c for c in ("config", "seed", "minute", "status", "nit", "ni_gap", "gain_rsp",
                        "gain_evs", "gain_puc", "negative_loss") if c in sub]  # fmt: skip
    failures = [{k: (v.item() if isinstance(v, np.generic) else v) for k, v in rec.items()}
                for rec in bad[cols].to_dict("records")]  # fmt: skip
    return {
        "scheme": scheme,
        "slots": len(sub),
        "with_puc": int((sub["n_charge_pairs"] > 0).sum()) if "n_charge_pairs" in sub else -1,
        "certified": int(sub["certified"].astype(bool).sum()),
        "converged": int((sub["status"] == "converged").sum()),
        "cycle": int((sub["status"] == "cycle").sum()),
        "maxiter": int((sub["status"] == "maxiter").sum()),
        "gap_max": float(sub["ni_gap"].max()) if len(sub) else math.nan,
        "holds": bool(len(sub) and bad.empty),
        "failures": failures,
    }


def _scheme_of(overrides: str, schemes: Sequence[Scheme]) -> str:
    values = json.loads(overrides or "{}")
    for scheme in schemes:
        if all(values.get(k) == v for k, v in scheme.overrides().items()):
            return scheme.name
    return "other"


def summarize_days(results: pd.DataFrame, *, schemes: Sequence[Scheme] = SCHEMES,
                   configs: Sequence[TableConfig] = DAY_CONFIGS,
                   confidence: float = 0.95) -> pd.DataFrame:
    """QoS and PL per configuration and scheme, with paired differences.

    Parameters
    ----------
    results : DataFrame
        Rows of :func:`ridecharge.analysis.sweep.load_results` for :func:`day_grid`.
    schemes, configs : sequences
        Row order; the first scheme is the reference of the differences.
    confidence : float
        Level of the Student-t intervals.

    Returns
    -------
    DataFrame
        One row per (configuration, scheme): ``config``, ``scheme``,
        ``n_seeds``, ``qos_mean``, ``qos_half_width``, ``pl_mean``,
        ``pl_half_width`` [%], ``dqos_mean``, ``dqos_half_width``,
        ``dpl_mean``, ``dpl_half_width`` (paired difference to the reference
        over common replicates) [percentage points], and the day's slot
        counts summed over seeds: ``slots_total``, ``slots_certified``,
        ``slots_cycled``, ``slots_maxiter``.
    """
    frame = results.copy()
    frame["scheme"] = [_scheme_of(o, schemes) for o in frame["overrides"]]
    frame["_key"] = list(zip(frame["case"], frame["weather"],
                             np.round(frame["willingness"].astype(float), 9), strict=True))
    rows = []
    for config in configs:
        sub = frame[frame["_key"] == config.key]
        ref = sub[sub["scheme"] == schemes[0].name].set_index("replicate")
        for scheme in schemes:
            own = sub[sub["scheme"] == scheme.name].set_index("replicate")
            qos = mean_ci(100.0 * own["qos"].astype(float), confidence)
            pl = mean_ci(100.0 * own["pl_total"].astype(float), confidence)
            common = own.index.intersection(ref.index)
            dq = mean_ci(100.0 * (own.loc[common, "qos"] - ref.loc[common, "qos"]), confidence)
            dp = mean_ci(100.0 * (own.loc[common, "pl_total"] - ref.loc[common, "pl_total"]),
                         confidence)  # fmt: skip
            counts = {c: int(own[c].sum()) if c in own else 0
                      for c in ("slots_total", "slots_certified", "slots_cycled", "slots_maxiter")}
            rows.append({
                "config": config.label, "scheme": scheme.name, "n_seeds": len(own),
                "qos_mean": qos.mean, "qos_half_width": qos.half_width,
                "pl_mean": pl.mean, "pl_half_width": pl.half_width,
                "dqos_mean": dq.mean, "dqos_half_width": dq.half_width,
                "dpl_mean": dp.mean, "dpl_half_width": dp.half_width, **counts,
            })  # fmt: skip
    return pd.DataFrame(rows)
