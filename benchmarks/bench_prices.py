"""What the shared-row prices cost inside :func:`gnep.verify`: the same call with and without.

Usage::

    python benchmarks/bench_prices.py [--repeats 7] [--write]

For each game (the catalogue's games with a shared constraint at their
variational equilibrium and at a non-variational GNE, and seeded random
strongly monotone LQ games at their exact VE from :func:`gnep.solve_lq`) the
script times ``verify(game, z, prices=False)`` and ``verify(game, z,
prices=True)`` alternately in one process (median of ``--repeats`` runs of
each after one warm-up), so the ratio is measured back to back on the same
load. With ``--write`` the "## gnep.verify: shared-row prices" section of
``benchmarks/RESULTS.md`` is replaced.
"""

from __future__ import annotations

import argparse
import statistics
import time
import warnings
from typing import Any

import numpy as np
import scipy
from _common import command_block, machine, write_section

from gnep import Game, Player, Polyhedron, examples, solve_lq, verify
from gnep.lq import random_lq_game

SECTION = "## gnep.verify: shared-row prices"


def capacity_game(stations: int = 10, per: int = 20, seed: int = 0) -> tuple[Game, np.ndarray]:
    """Two operators with linear costs sharing station capacities (2 per station), at the GNE
    where operator 0 took every charger: degenerate multipliers (rows and bounds active),
    the case where the price ranges' LPs run."""
    rng = np.random.default_rng(seed)
    n = 2 * per
    A = np.zeros((stations, n))
    for k in range(2):
        for j in range(per):
            A[j % stations, k * per + j] = 1.0
    cap = np.full(stations, 2.0)
    players = []
    for k in range(2):
        sl = slice(k * per, (k + 1) * per)
        c = rng.uniform(-2.0, -1.0, per)

        def rhs(z: np.ndarray, sl: slice = sl) -> np.ndarray:
            others = z.copy()
            others[sl] = 0.0
            return cap - A @ others

        players.append(Player(f"op{k}", per, lambda z, sl=sl, c=c: float(c @ z[sl]),
                              Polyhedron(A[:, sl], rhs, lower=0.0, upper=1.0, dim=per),
                              grad=lambda z, c=c: c.copy(), convex=True))
    game = Game(players, shared_constraint=Polyhedron(A, cap, lower=0.0, upper=1.0))
    return game, np.concatenate([np.ones(per), np.zeros(per)])


def cases() -> list[tuple[str, Any, np.ndarray]]:
    """(label, game, point) for every timed case."""
    out: list[tuple[str, Any, np.ndarray]] = []
    harker = examples.harker()
    out.append(("harker, VE (5, 9)", harker.game, np.array([5.0, 9.0])))
    out.append(("harker, GNE (10, 5)", harker.game, np.array([10.0, 5.0])))
    river = examples.river_basin()
    out.append(("river basin, VE", river.game, np.asarray(river.variational_equilibrium)))
    game, z = capacity_game()
    out.append(("2 operators x 20 assignments, 10 capacity rows, GNE (one took all)", game, z))
    for n_players, size, rows in ((4, 5, 3), (8, 10, 5), (20, 10, 10)):
        lq = random_lq_game(n_players, size, rng=1, shared_rows=rows)
        res = solve_lq(lq)
        if res.converged:
            out.append((f"random LQ, {n_players} x {size}, {rows} rows, VE", lq.game(), res.z))
    return out


def measure(repeats: int) -> list[dict[str, Any]]:
    rows = []
    for label, game, z in cases():
        times: dict[bool, list[float]] = {False: [], True: []}
        for flag in (False, True):
            verify(game, z, prices=flag)  # warm-up: caches, first cvxpy compilations
        for _ in range(repeats):
            for flag in (False, True):
                t0 = time.perf_counter()
                report = verify(game, z, prices=flag)
                times[flag].append(time.perf_counter() - t0)
        off, on = (statistics.median(times[f]) * 1e3 for f in (False, True))
        prices = report.prices
        rows.append({
            "label": label, "n": game.n, "off": off, "on": on, "ratio": on / off,
            "equal": prices.equal if prices is not None else "-",
            "variational": report.variational, "verdict": report.verdict,
        })
    return rows


def render(rows: list[dict[str, Any]], repeats: int) -> str:
    lines = command_block(SECTION, f"python benchmarks/bench_prices.py --repeats {repeats} --write")
    lines += [
        f"Machine: {machine(('scipy', scipy.__version__))}. Median of {repeats} runs of each "
        "variant, alternating, after one warm-up, in one process: the ratio is back to back.",
        "",
        "| game, point | n | verify, prices=False [ms] | prices=True [ms] | ratio | equal "
        "prices | variational | verdict |",
        "|---|---:|---:|---:|---:|---|---|---|",
    ]
    for r in rows:
        lines.append(f"| {r['label']} | {r['n']} | {r['off']:.2f} | {r['on']:.2f} | "
                     f"{r['ratio']:.2f} | {r['equal']} | {r['variational']} | {r['verdict']} |")
    lines += [
        "",
        "Reading: the estimate is one small NNLS (or BVLS) and one SVD per player; where the "
        "multipliers are not unique (Harker's (10, 5): a row and a bound active together; the "
        "capacity game: every variable at a bound) two LPs per shared row give the price "
        "ranges (one HiGHS model per player, re-solved from its basis), and one joint LP "
        "settles whether common prices fit. `prices=False` skips all of it.",
        "",
    ]
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--repeats", type=int, default=7, help="timed runs per variant (median)")
    parser.add_argument("--write", action="store_true", help="update benchmarks/RESULTS.md")
    args = parser.parse_args()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        rows = measure(args.repeats)
    text = render(rows, args.repeats)
    print(text)
    if args.write:
        write_section(SECTION, text)


if __name__ == "__main__":
    main()
