"""Figures and tables of ``docs/compete.md`` from a ``ridecharge compete`` run.

Usage (from the repository root)::

    ridecharge compete --seeds 0 1 2 --out runs/compete
    ridecharge compete --seeds 0 1 2 --chargers unlimited --methods gauss-seidel \\
        --certificate fast --out runs/compete-unlimited
    ridecharge compete --configs two-50 two-100 --order B A --methods gauss-seidel \\
        --seeds 0 1 2 --out runs/compete-b-first
    ridecharge compete --configs two-50 two-100 --methods gauss-seidel --seeds 0 1 2 \\
        --shared-prices --out runs/compete-prices
    python docs/compete_figures.py --runs runs/compete --unlimited runs/compete-unlimited \\
        --reversed runs/compete-b-first --prices runs/compete-prices

Writes ``docs/compete_figures/*.png`` (committed: ``docs/figures/`` is
regenerated whole by ``docs/gen_figures.py`` at every site build) and prints
the Markdown tables the page quotes, every number computed here from the
run's ``compete.csv`` and ``compete_slots.csv`` files.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

import numpy as np
import pandas as pd

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "docs" / "compete_figures"
CONFIGS = ("one-100", "two-50", "two-100")
METHODS = ("gauss-seidel", "jacobi")


def _save(fig: object, name: str) -> None:
    path = OUT / name
    tmp = path.with_name(f".{path.stem}.tmp.png")
    fig.savefig(tmp, dpi=110)  # type: ignore[attr-defined]
    os.replace(tmp, path)


def _slots(runs: Path) -> pd.DataFrame:
    frames = []
    for path in sorted(runs.glob("*/*/seed*/compete_slots.csv")):
        seed = int(path.parent.name.removeprefix("seed"))
        frame = pd.read_csv(path)
        frame["config"], frame["method"], frame["seed"] = path.parts[-4], path.parts[-3], seed
        frames.append(frame)
    return pd.concat(frames, ignore_index=True)


def _charger_shares(slots: pd.DataFrame) -> pd.DataFrame:
    """Chargers each operator got over the day, at the point and at the VE."""
    rows = []
    for (config, method, seed), g in slots.groupby(["config", "method", "seed"]):
        for op in ("A", "B"):
            used = [c for c in g.columns if c.startswith(f"used_{op}_")]
            ve = [c for c in g.columns if c.startswith(f"ve_used_{op}_")]
            if not used:
                continue
            rows.append({"config": config, "method": method, "seed": seed, "operator": op,
                         "chargers": float(g[used].fillna(0).to_numpy().sum()),
                         "ve_chargers": float(g[ve].fillna(0).to_numpy().sum())})
    return pd.DataFrame(rows)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", default="runs/compete", help="a 'ridecharge compete' folder")
    parser.add_argument("--reversed", help="optional: a 'ridecharge compete --order B A "
                                           "--methods gauss-seidel' folder (B moves first)")
    parser.add_argument("--prices", help="optional: a 'ridecharge compete --shared-prices' "
                                         "folder, for the equal-prices table")
    parser.add_argument("--unlimited", help="optional: a 'ridecharge compete --chargers "
                                            "unlimited' folder, for the reference table")
    args = parser.parse_args(argv)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    runs = Path(args.runs)
    table = pd.read_csv(runs / "compete.csv")
    slots = _slots(runs)
    OUT.mkdir(parents=True, exist_ok=True)
    seeds = sorted(table["seed"].unique())

    # -- Q1: QoS, PL, served rides per operator --------------------------------------
    allrows = table[table["operator"] == "all"]
    fig, axes = plt.subplots(1, 3, figsize=(13, 3.8))
    x = np.arange(len(CONFIGS))
    for j, method in enumerate(METHODS):
        sub = allrows[allrows["method"] == method]
        for ax, col, label in ((axes[0], "qos_percent", "QoS [%] (all operators)"),
                               (axes[1], "pl_percent", "PL [%] (combined draw)")):
            means = [sub[sub["config"] == c][col].mean() for c in CONFIGS]
            ax.bar(x + (j - 0.5) * 0.38, means, 0.36, label=method)
            for i, c in enumerate(CONFIGS):
                pts = sub[sub["config"] == c][col]
                ax.plot(np.full(len(pts), x[i] + (j - 0.5) * 0.38), pts, "k.", ms=4)
            ax.set_xticks(x, CONFIGS)
            ax.set_title(label, fontsize=10)
    lo = allrows["qos_percent"].min()
    axes[0].set_ylim(max(0.0, lo - 5.0), 100.5)
    axes[0].legend(fontsize=8)
    ops = table[(table["operator"] != "all") & (table["method"] == "gauss-seidel")]
    bottom = np.zeros(len(CONFIGS))
    for op in ("A", "B"):
        vals = np.array([ops[(ops["config"] == c) & (ops["operator"] == op)]["rides_served"].mean()
                         if ((ops["config"] == c) & (ops["operator"] == op)).any() else 0.0
                         for c in CONFIGS])
        axes[2].bar(x, vals, 0.5, bottom=bottom, label=f"operator {op}")
        bottom += vals
    axes[2].set_xticks(x, CONFIGS)
    axes[2].set_title("rides served per operator (Gauss–Seidel)", fontsize=10)
    axes[2].legend(fontsize=8)
    fig.suptitle(f"case 1, sunny, built-in day, paper's chargers; seeds {[int(v) for v in seeds]}",
                 fontsize=10)
    fig.tight_layout()
    _save(fig, "qos_pl.png")

    # -- Q2: variational or not, and who gets the chargers ----------------------------
    joint = slots[slots["n_operators"] > 1]
    shares = _charger_shares(slots)
    fig, axes = plt.subplots(1, 2, figsize=(11, 3.8))
    labels, yes, no = [], [], []
    for c in ("two-50", "two-100"):
        for method in METHODS:
            g = joint[(joint["config"] == c) & (joint["method"] == method)]
            labels.append(f"{c}\n{method}")
            yes.append((g["variational_operators"] == "yes").mean() * 100 if len(g) else 0)
            no.append((g["variational_operators"] == "no").mean() * 100 if len(g) else 0)
    xx = np.arange(len(labels))
    axes[0].bar(xx, yes, 0.6, label="variational (VE of the operators' sub-game)")
    axes[0].bar(xx, no, 0.6, bottom=yes, label="GNE, not variational")
    axes[0].set_xticks(xx, labels, fontsize=8)
    axes[0].set_ylabel("% of slots with both operators")
    axes[0].legend(fontsize=8, loc="lower right")
    width = 0.2
    for i, c in enumerate(("two-50", "two-100")):
        g = shares[(shares["config"] == c) & (shares["method"] == "gauss-seidel")]
        for j, (col, what) in enumerate((("chargers", "dispatched"), ("ve_chargers", "VE"))):
            tot = g.groupby("seed")[col].sum()
            a = g[g["operator"] == "A"].set_index("seed")[col] / tot * 100
            axes[1].bar(1.5 * i + (j - 1) * 2 * width, a.mean(), 2 * width * 0.9,
                        color=("tab:blue", "tab:orange")[j], label=what if i == 0 else None)
            axes[1].plot(np.full(len(a), 1.5 * i + (j - 1) * 2 * width), a, "k.", ms=4)
    rev_slots = _slots(Path(args.reversed)) if args.reversed else None
    if rev_slots is not None:
        rev_shares = _charger_shares(rev_slots)
        for i, c in enumerate(("two-50", "two-100")):
            g = rev_shares[rev_shares["config"] == c]
            tot = g.groupby("seed")["chargers"].sum()
            a = g[g["operator"] == "A"].set_index("seed")["chargers"] / tot * 100
            axes[1].bar(1.5 * i + 2 * width, a.mean(), 2 * width * 0.9, color="tab:green",
                        label="dispatched, B moves first" if i == 0 else None)
            axes[1].plot(np.full(len(a), 1.5 * i + 2 * width), a, "k.", ms=4)
    axes[1].axhline(50, color="gray", lw=0.8, ls="--")
    axes[1].set_xticks([0, 1.5], ["two-50", "two-100"])
    axes[1].set_ylabel("operator A's share of the chargers [%]")
    axes[1].set_title("chargers over the day: Gauss–Seidel (A first) vs the VE", fontsize=10)
    axes[1].legend(fontsize=8)
    fig.tight_layout()
    _save(fig, "variational.png")

    # -- Q3: Gauss–Seidel vs Jacobi -------------------------------------------------------
    fig, axes = plt.subplots(1, 2, figsize=(11, 3.8))
    agree = []
    for c in CONFIGS:
        g = slots[(slots["config"] == c) & (slots["method"] == "gauss-seidel")]
        agree.append(100 * (g["schemes_agree"] == True).mean())  # noqa: E712
    axes[0].bar(np.arange(len(CONFIGS)), agree, 0.5)
    axes[0].set_xticks(np.arange(len(CONFIGS)), CONFIGS)
    axes[0].set_ylabel("% of slots: both schemes, same point")
    axes[0].set_ylim(min(agree) - 5 if agree else 0, 100.5)
    for c in CONFIGS:
        gs = allrows[(allrows["config"] == c) & (allrows["method"] == "gauss-seidel")]
        ja = allrows[(allrows["config"] == c) & (allrows["method"] == "jacobi")]
        m = gs.merge(ja, on="seed", suffixes=("_gs", "_ja"))
        axes[1].plot(m["qos_percent_gs"], m["qos_percent_ja"], "o", label=c)
    lims = [allrows["qos_percent"].min() - 0.5, allrows["qos_percent"].max() + 0.5]
    axes[1].plot(lims, lims, "k--", lw=0.8)
    axes[1].set_xlabel("day QoS [%], Gauss–Seidel dispatched")
    axes[1].set_ylabel("day QoS [%], Jacobi dispatched")
    axes[1].legend(fontsize=8)
    fig.tight_layout()
    _save(fig, "schemes.png")

    # -- tables ----------------------------------------------------------------------------
    n_seeds = len(seeds)
    per = table[table["operator"] != "all"]

    def served(c: str, method: str, op: str) -> str:
        g = per[(per["config"] == c) & (per["method"] == method) & (per["operator"] == op)]
        return f"{g['rides_served'].mean():.0f} ({g['qos_percent'].mean():.1f} %)" if len(g) else "–"

    print("Q1. Means over the seeds (QoS and PL of all operators together; served rides and "
          "the operator's own QoS):\n")
    print("| config | scheme | QoS [%] | PL [%] | served by A | served by B |")
    print("|---|---|---:|---:|---:|---:|")
    for c in CONFIGS:
        for method in METHODS:
            a = allrows[(allrows["config"] == c) & (allrows["method"] == method)]
            print(f"| {c} | {method} | {a['qos_percent'].mean():.1f} | "
                  f"{a['pl_percent'].mean():.1f} | {served(c, method, 'A')} | "
                  f"{served(c, method, 'B')} |")
    if args.unlimited:
        unl = pd.read_csv(Path(args.unlimited) / "compete.csv")
        ua = unl[unl["operator"] == "all"]
        print("\nThe same with unlimited chargers (Gauss–Seidel):\n")
        print("| config | QoS [%] | PL [%] |")
        print("|---|---:|---:|")
        for c in CONFIGS:
            g = ua[ua["config"] == c]
            print(f"| {c} | {g['qos_percent'].mean():.1f} | {g['pl_percent'].mean():.1f} |")

    print("\nQ2. Slots with both operators in the game (per day, means over the seeds):\n")
    print("| config | scheme | slots | not variational | of which A holds more chargers "
          "than at the VE | fewer | chargers A : B dispatched | at the VE | median VE gap "
          "[cost units] | VE gap > M/2 | unequal prices, VE slots | unequal prices, non-VE "
          "slots |")
    print("|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for c in ("two-50", "two-100"):
        for method in METHODS:
            g = joint[(joint["config"] == c) & (joint["method"] == method)]
            labs = [col[len("free_"):] for col in g.columns if col.startswith("free_")]

            def tot(frame: pd.DataFrame, op: str, pre: str,
                    labs: list[str] = labs) -> pd.Series:
                return frame[[f"{pre}_{op}_{lab}" for lab in labs]].fillna(0).sum(axis=1)

            non = g[g["variational_operators"] == "no"]
            ve = g[g["variational_operators"] == "yes"]
            more = (tot(non, "A", "used") > tot(non, "A", "ve_used")).mean() * 100
            fewer = (tot(non, "A", "used") < tot(non, "A", "ve_used")).mean() * 100
            sh = shares[(shares["config"] == c) & (shares["method"] == method)]
            vals = [sh[sh["operator"] == op][col].sum() / n_seeds
                    for col in ("chargers", "ve_chargers") for op in ("A", "B")]
            print(f"| {c} | {method} | {len(g) / n_seeds:.0f} | "
                  f"{len(non) / n_seeds:.1f} ({100 * len(non) / len(g):.1f} %) | "
                  f"{more:.0f} % | {fewer:.0f} % | {vals[0]:.0f} : {vals[1]:.0f} | "
                  f"{vals[2]:.0f} : {vals[3]:.0f} | {non['ve_gap'].median():.2f} | "
                  f"{int((non['ve_gap'] > non['big_m'] / 2).sum())} | "
                  f"{100 * (~ve['prices_equal'].astype(bool)).mean():.0f} % | "
                  f"{100 * (~non['prices_equal'].astype(bool)).mean():.0f} % |")

    if rev_slots is not None:
        rev = pd.read_csv(Path(args.reversed) / "compete.csv")
        rev_shares = _charger_shares(rev_slots)
        print("\nGauss–Seidel with B moving first (means over the seeds):\n")
        print("| config | served by A | served by B | chargers A : B | not variational | "
              "of which B holds more chargers than at the VE | fewer | VE gap > M/2 |")
        print("|---|---:|---:|---:|---:|---:|---:|---:|")
        for c in ("two-50", "two-100"):
            r = rev[rev["config"] == c]
            g = rev_slots[(rev_slots["config"] == c) & (rev_slots["n_operators"] > 1)]
            labs = [col[len("free_"):] for col in g.columns if col.startswith("free_")]
            non = g[g["variational_operators"] == "no"]
            b_now = non[[f"used_B_{lab}" for lab in labs]].sum(axis=1)
            b_ve = non[[f"ve_used_B_{lab}" for lab in labs]].sum(axis=1)
            sh = rev_shares[rev_shares["config"] == c]
            ca, cb = (sh[sh["operator"] == op]["chargers"].sum() / n_seeds for op in ("A", "B"))

            def cell(op: str, r: pd.DataFrame = r) -> str:
                q = r[r["operator"] == op]
                return f"{q['rides_served'].mean():.0f} ({q['qos_percent'].mean():.1f} %)"

            print(f"| {c} | {cell('A')} | {cell('B')} | {ca:.0f} : {cb:.0f} | "
                  f"{len(non) / n_seeds:.1f} ({100 * len(non) / len(g):.1f} %) | "
                  f"{100 * (b_now > b_ve).mean():.0f} % | {100 * (b_now < b_ve).mean():.0f} % | "
                  f"{int((non['ve_gap'] > non['big_m'] / 2).sum())} |")

    if args.prices:
        ps = _slots(Path(args.prices))
        pj = ps[ps["n_operators"] > 1]
        print("\nEqual prices by gnep.verify (ranges of multipliers) on the slots with both "
              "operators (totals over the seeds):\n")
        print("| config | slots | no row involves both operators | verify: common "
              "prices fit | do not fit | inconclusive | agrees with the VI answer | HiGHS "
              "prices unequal where common prices fit |")
        print("|---|---:|---:|---:|---:|---:|---:|---:|")
        for c in ("two-50", "two-100"):
            g = pj[pj["config"] == c]
            eq = g["prices_equal_verify"]
            decided = g[eq.isin(["yes", "no"])]
            agree = ((decided["prices_equal_verify"] == "yes")
                     == (decided["variational_operators"] == "yes")).sum()
            fit = g[eq == "yes"]
            print(f"| {c} | {len(g)} | {int((eq == 'not applicable').sum())} | "
                  f"{int((eq == 'yes').sum())} | {int((eq == 'no').sum())} | "
                  f"{int((eq == 'inconclusive').sum())} | {int(agree)} of {len(decided)} | "
                  f"{int((~fit['prices_equal'].astype(bool)).sum())} of {len(fit)} |")

    if args.prices:
        again = pd.read_csv(Path(args.prices) / "compete.csv")
        ref = table[table["method"] == "gauss-seidel"]
        m = again.merge(ref, on=["config", "seed", "operator"], suffixes=("_p", "_r"))
        same = bool((m["rides_served_p"] == m["rides_served_r"]).all()
                    and (m["pl_percent_p"] - m["pl_percent_r"]).abs().max() == 0.0)
        print(f"\nthe --shared-prices days equal the Gauss–Seidel days (served rides, PL): {same}")

    print("\nQ3. Both schemes on every slot of the days dispatched by Gauss–Seidel, and the "
          "days dispatched by each (totals over the seeds):\n")
    print("| config | slots | same point | Jacobi cycled | Jacobi conflicts | certified (GS "
          "day) | certified (Jacobi day) | largest day QoS difference [points] | largest day "
          "PL difference [points] |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|")
    for c in CONFIGS:
        g = slots[(slots["config"] == c) & (slots["method"] == "gauss-seidel")]
        gj = slots[(slots["config"] == c) & (slots["method"] == "jacobi")]
        gs_day = allrows[(allrows["config"] == c) & (allrows["method"] == "gauss-seidel")]
        ja_day = allrows[(allrows["config"] == c) & (allrows["method"] == "jacobi")]
        m = gs_day.merge(ja_day, on="seed", suffixes=("_gs", "_ja"))
        dq = (m["qos_percent_gs"] - m["qos_percent_ja"]).abs().max()
        dp = (m["pl_percent_gs"] - m["pl_percent_ja"]).abs().max()
        print(f"| {c} | {len(g)} | {int((g['schemes_agree'] == True).sum())} | "  # noqa: E712
              f"{int((g['status_jacobi'] == 'cycle').sum())} | "
              f"{int((g['status_jacobi'] == 'conflict').sum())} | "
              f"{100 * g['certified'].mean():.2f} % | {100 * gj['certified'].mean():.2f} % | "
              f"{dq:.2f} | {dp:.2f} |")
    every = slots if rev_slots is None else pd.concat([slots, rev_slots], ignore_index=True)
    yes_gap = every[every["variational_operators"] == "yes"]["ve_gap"].abs().max()
    no_gap = every[every["variational_operators"] == "no"]["ve_gap"].min()
    print(f"\nVE gap over every run: at most {yes_gap:.3g} on the variational slots, at least "
          f"{no_gap:.3g} on the others")
    print(f"\nseeds: {[int(v) for v in seeds]}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
