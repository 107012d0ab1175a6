"""Import cost of a few modules in two source trees, measured back to back.

CPU time (user + system) of a fresh ``python -c "<statement>"`` minus that of
``python -c pass``, the fastest of ``--repeat`` processes, the trees taken in
turn so that both see the same machine load::

    git archive main | (mkdir -p /tmp/main_src && tar -x -C /tmp/main_src)
    python benchmarks/bench_imports.py --tree main=/tmp/main_src --tree branch=.
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys


def cpu_seconds(statement: str, tree: str) -> float:
    """CPU time [s] of one fresh interpreter running ``statement`` with ``tree`` on the path."""
    env = {**os.environ, "PYTHONPATH": os.path.abspath(tree)}
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    subprocess.run([sys.executable, "-c", statement], env=env, check=True, cwd="/")
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tree", action="append", required=True, metavar="NAME=PATH")
    parser.add_argument("--statement", action="append",
                        default=None, help="default: import ridecharge.scenario / .demand")
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args(argv)
    trees = dict(t.split("=", 1) for t in args.tree)
    statements = args.statement or ["import ridecharge.scenario", "import ridecharge.demand"]
    best = {(n, s): float("inf") for n in trees for s in [*statements, "pass"]}
    for _ in range(args.repeat):
        for s in [*statements, "pass"]:
            for name, path in trees.items():
                best[(name, s)] = min(best[(name, s)], cpu_seconds(s, path))
    names = list(trees)
    print("| statement | " + " | ".join(f"{n} [ms]" for n in names) + " | ratio |")
    print("|---|" + "---:|" * (len(names) + 1))
    for s in statements:
        ms = [1e3 * (best[(n, s)] - best[(n, "pass")]) for n in names]
        print(f"| `{s}` | " + " | ".join(f"{v:.0f}" for v in ms) + f" | {ms[-1] / ms[0]:.2f} |")


if __name__ == "__main__":
    main()
