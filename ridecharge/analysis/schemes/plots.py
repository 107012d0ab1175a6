"""Histograms of the comparison: sweeps per slot and the NI gap, one bar set per scheme."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from ridecharge.analysis.commands import save_png
from ridecharge.analysis.schemes.definitions import SCHEMES, Scheme

__all__ = ["plot_histograms"]


def plot_histograms(rows: pd.DataFrame, outdir: str | Path, *,
                    stress: pd.DataFrame | None = None,
                    schemes: Sequence[Scheme] = SCHEMES) -> list[Path]:
    """Histograms of sweeps per slot and of the NI gap, one bar set per scheme.

    Parameters
    ----------
    rows : DataFrame
        Per-slot rows (``scheme``, ``nit``, ``ni_gap``).
    outdir : str or Path
        Folder of ``nit_hist.png`` and ``gap_hist.png``.
    stress : DataFrame, optional
        Per-slot rows of the stress set, drawn beside the day runs in the
        gap histogram (one panel per scheme).
    schemes : sequence of Scheme
        Order of the bars.

    Returns
    -------
    list of Path
        The two PNG files.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    outdir = Path(outdir)
    names = [s.name for s in schemes if (rows["scheme"] == s.name).any()]
    paths = []

    fig = Figure(figsize=(8.0, 3.6), layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    top = int(rows["nit"].max()) if len(rows) else 1
    edges = np.arange(0.5, top + 1.5)
    width = 0.8 / max(len(names), 1)
    for i, name in enumerate(names):
        counts, _ = np.histogram(rows.loc[rows["scheme"] == name, "nit"], bins=edges)
        share = 100.0 * counts / max(counts.sum(), 1)
        ax.bar(np.arange(1, top + 1) - 0.4 + width * (i + 0.5), share, width=width, label=name)
    ax.set_ylim(0.01, 150)
    ax.set_yscale("log")
    ax.set_xlabel("sweeps per slot")
    ax.set_ylabel("share of slots [%]")
    ax.set_title("Best-response sweeps per slot (identical instances)")
    ax.legend(fontsize="small")
    paths.append(outdir / "nit_hist.png")
    save_png(fig, paths[-1], dpi=120)

    floor = 1e-20
    sets = [("day runs", rows)] + ([("stress slots", stress)] if stress is not None
                                   and len(stress) else [])  # fmt: skip
    logs = {label: np.log10(np.maximum(frame["ni_gap"].to_numpy(dtype=float), floor))
            for label, frame in sets}  # fmt: skip
    high = max([1.0, *(float(v.max(initial=0.0)) for v in logs.values())])
    bins = np.linspace(math.log10(floor) - 0.25, high + 0.25, 46)
    fig = Figure(figsize=(8.0, 1.9 * max(len(names), 1) + 0.6), layout="constrained")
    FigureCanvasAgg(fig)
    axes = np.atleast_1d(fig.subplots(max(len(names), 1), 1, sharex=True))
    for ax, name in zip(axes, names, strict=False):
        for label, frame in sets:
            values = logs[label][(frame["scheme"] == name).to_numpy()]
            ax.hist(values, bins=bins, histtype="step", linewidth=1.5, label=label,
                    weights=np.full(values.size, 100.0 / max(values.size, 1)))  # fmt: skip
        ax.set_ylim(0.01, 150)  # one slot in 10 000 still shows
        ax.set_yscale("log")
        ax.set_ylabel("slots [%]")
        ax.set_title(name, fontsize="medium", loc="left")
    axes[0].legend(fontsize="small", loc="upper center")
    axes[-1].set_xlabel(f"log10 NI gap of the dispatched point (gap 0 drawn at {floor:g})")
    fig.suptitle("Nikaido–Isoda gap per slot")
    paths.append(outdir / "gap_hist.png")
    save_png(fig, paths[-1], dpi=120)
    return paths
