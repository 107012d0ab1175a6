"""Time :func:`gnep.verify` on ridecharge's slot game at Algorithm 1's output.

Usage::

    python benchmarks/bench_verify_slot.py [--repeats 5]

``random_slot_instance(0, n_evs=100, n_rides=15, n_charges=10)`` (n = 1346), the
point from ``solve_slot(inst, maxiter=50)``; prints the median wall time of
``--repeats`` verify calls after one warm-up, and the verdict. Run it with an
old checkout first on ``PYTHONPATH`` and then with the current one, back to
back, for a before/after ratio (the slot game's RSP set is a polyhedron with
rows, where verify's cost range takes two LPs: see RESULTS.md).
"""

from __future__ import annotations

import argparse
import statistics
import time
import warnings

import numpy as np

from gnep import verify
from ridecharge.slot import random_slot_instance, slot_game, slot_vector, solve_slot


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    inst = random_slot_instance(0, n_evs=100, n_rides=15, n_charges=10)
    res = solve_slot(inst, maxiter=50)
    z = slot_vector(inst, np.concatenate([res.ride_ev, res.charge_ev]),
                    res.y[:, : inst.n_rides], res.y[:, inst.n_rides:])
    game = slot_game(inst)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        report = verify(game, z)
        times = []
        for _ in range(args.repeats):
            start = time.perf_counter()
            verify(game, z)
            times.append(time.perf_counter() - start)
    print(f"n={game.n} verdict={report.verdict} "
          f"median {statistics.median(times) * 1e3:.1f} ms over {args.repeats}")


if __name__ == "__main__":
    main()
