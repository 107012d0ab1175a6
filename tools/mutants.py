"""Mutation check of the simulation rules: every listed single-line bug must fail a test.

Each mutant replaces one line of the source by a wrong version (a rule of
SPEC "The case study" changed or dropped). For each mutant the script copies
the tree to a temporary folder (the working tree is never modified),
applies the change there, runs the targeted tests and reports whether they
caught it (some test failed) or let it escape.

Usage::

    python tools/mutants.py            # all mutants
    python tools/mutants.py --list     # print the mutants and the test command
    python tools/mutants.py -k alpha   # mutants whose name contains "alpha"

Exit status 0 when every mutant is caught, 1 otherwise, 2 when a mutant
no longer applies (its original line is not found exactly once: update the
list together with the code).
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

#: Tests run against each mutant (deterministic hypothesis profile).
TEST_COMMAND: tuple[str, ...] = (
    sys.executable, "-m", "pytest", "-q", "-x", "-p", "no:cacheprovider",
    "tests/ridecharge/test_simulation_rules.py",
    "tests/ridecharge/test_simulation.py",
    "tests/ridecharge/test_fleet.py",
    "tests/ridecharge/test_assignment.py",
)  # fmt: skip


@dataclass(frozen=True)
class Mutant:
    """One single-line bug: ``original`` (stripped, found once in ``path``) -> ``mutated``."""

    name: str
    path: str
    original: str
    mutated: str


MUTANTS: tuple[Mutant, ...] = (
    # the four mutants of issue 12 and its big-M mutant
    Mutant("ride SOC without the 5 fixed minutes", "ridecharge/slot_builder.py",
           "need = drive * (edge * (h[:, :, None] + h[None, :, :]) + fp.trip_fixed_minutes)",
           "need = drive * (edge * (h[:, :, None] + h[None, :, :]))"),
    Mutant("2/3 SOC cap on charge requests dropped", "ridecharge/slot_builder.py",
           "c_feas &= soc_c <= tables.charge_cap",
           "pass"),
    Mutant("sign of alpha in w_ij flipped", "ridecharge/simulation.py",
           "w = (self.ride_bid[rides] - self.alpha[r] * (hops + self._ride_trip[rides]))[",
           "w = (self.ride_bid[rides] + self.alpha[r] * (hops + self._ride_trip[rides]))["),
    Mutant("sign of alpha in w_ij flipped (sharing rows)", "ridecharge/simulation.py",
           "w = self.ride_bid[rides] - self.alpha[r] * (c_ride + self._ride_trip[rides])",
           "w = self.ride_bid[rides] + self.alpha[r] * (c_ride + self._ride_trip[rides])"),
    Mutant("charge requests with ceil instead of floor", "ridecharge/simulation.py",
           "count = np.floor(np.maximum(surplus, 0.0) / unit + _EPS).astype(np.int64)",
           "count = np.ceil(np.maximum(surplus, 0.0) / unit + _EPS).astype(np.int64)"),
    Mutant("big-M = hi + 1 (not lexicographic)", "ridecharge/assignment.py",
           "return float(upper + max_matched * (upper - lower) + 1.0)",
           "return float(upper + 1.0)"),
    # energy conservation
    Mutant("sharing energy test on a bound of the detour", "ridecharge/slot_builder.py",
           "need = fleet.drive * (ride_minutes_left(tables, fleet, busy)[:, None] + detour) - _EPS",
           "need = fleet.drive * (ride_minutes_left(tables, fleet, busy)[:, None]"
           " + np.minimum(detour, tables.max_detour_minutes)) - _EPS"),
    Mutant("negative SOC clipped to 0", "ridecharge/fleet.py",
           "self.driven_kwh += drive",
           "self.driven_kwh += drive; np.maximum(soc, 0.0, out=soc)"),
    Mutant("charge request energy without the fixed minutes", "ridecharge/slot_builder.py",
           "reach = (drive * (edge * d + fp.charge_trip_fixed_minutes) - _EPS if sc.uses_energy",
           "reach = (drive * (edge * d) - _EPS if sc.uses_energy"),
    # the other rules
    Mutant("charge request cap at full capacity", "ridecharge/slot_builder.py",
           "charge_cap = fp.charge_request_max_soc_fraction * fp.battery_kwh + _EPS",
           "charge_cap = fp.battery_kwh + _EPS"),
    Mutant("station radius 2 hops", "ridecharge/slot_builder.py",
           "station_soc = np.where(d <= fp.station_radius_hops, reach, np.inf)",
           "station_soc = np.where(d <= fp.station_radius_hops + 1, reach, np.inf)"),
    Mutant("pickup radius 3 hops", "ridecharge/slot_builder.py",
           "ride_soc = np.where((h <= fp.pickup_radius_hops)[:, :, None], need - _EPS,"
           " np.inf)",
           "ride_soc = np.where((h <= fp.pickup_radius_hops + 1)[:, :, None],"
           " need - _EPS, np.inf)"),
    Mutant("low threshold not required for rides", "ridecharge/slot_builder.py",
           "need = np.maximum(need, fp.low_soc_kwh) if sc.uses_energy"
           " else np.full_like(need, -np.inf)",
           "need = need if sc.uses_energy else np.full_like(need, -np.inf)"),
    Mutant("finishing window ignored in the surplus rule", "ridecharge/simulation.py",
           "finishing = charging & (fleet.soc >= self._finishing_soc)",
           "finishing = charging & (fleet.soc > fleet.capacity)"),
    Mutant("Bernoulli gate inverted", "ridecharge/simulation.py",
           "self.gate = gate_draw < self.pv if sc.bernoulli_gate"
           " else np.ones(n_min, dtype=bool)",
           "self.gate = gate_draw > self.pv if sc.bernoulli_gate"
           " else np.ones(n_min, dtype=bool)"),
    Mutant("L_s adds the charging power", "ridecharge/simulation.py",
           "return self.c_rer[r] * (self.p_ref[r] - v_ch * self.scenario.charging.power_kw)",
           "return self.c_rer[r] * (self.p_ref[r] + v_ch * self.scenario.charging.power_kw)"),
    Mutant("sign of beta in w_ij flipped", "ridecharge/simulation.py",
           "w += (self.beta[r] * arrays.occupied)[:, None]",
           "w -= (self.beta[r] * arrays.occupied)[:, None]"),
    Mutant("one seat too many for sharing", "ridecharge/slot_builder.py",
           "ok = fleet.all_willing & (fleet.occupied < tables.seats)",
           "ok = fleet.all_willing & (fleet.occupied <= tables.seats)"),
    Mutant("detour bound strict", "ridecharge/fleet.py",
           "feasible = same_dest & (ahead | (back & (detour <= max_detour_minutes)))",
           "feasible = same_dest & (ahead | (back & (detour < max_detour_minutes)))"),
    Mutant("declined rides re-offered every minute", "ridecharge/simulation.py",
           "again = declined[self.declines[declined] == 1]",
           "again = declined"),
    Mutant("night charging at the high threshold too", "ridecharge/simulation.py",
           "night = idle & (fleet.soc < self._high - _EPS)",
           "night = idle & (fleet.soc <= self._high)"),
    Mutant("charging stops 1 kWh before full", "ridecharge/fleet.py",
           "full = (soc >= self.capacity - _EPS) & charging",
           "full = (soc >= self.capacity - 1.0) & charging"),
    Mutant("no fixed minutes at the station", "ridecharge/fleet.py",
           "if self.charge_fixed_minutes:",
           "if False:"),
    Mutant("rides kept in file order", "ridecharge/simulation_inputs.py",
           "order = np.lexsort((dest[keep], origin[keep], minute[keep]))",
           "order = np.arange(int(np.count_nonzero(keep)))"),
)


def _copy_tree(dest: Path) -> None:
    ignore = shutil.ignore_patterns(".git", "__pycache__", ".hypothesis", "runs", "site",
                                    "*.egg-info", ".pytest_cache")
    for name in ("gnep", "ridecharge", "tests"):
        shutil.copytree(ROOT / name, dest / name, ignore=ignore)
    shutil.copy2(ROOT / "pyproject.toml", dest / "pyproject.toml")


def _apply(tree: Path, mutant: Mutant) -> None:
    path = tree / mutant.path
    lines = path.read_text(encoding="utf-8").splitlines(keepends=True)
    hits = [i for i, line in enumerate(lines) if line.strip() == mutant.original]
    if len(hits) != 1:
        raise LookupError(f"{mutant.name}: the original line occurs {len(hits)} times in "
                          f"{mutant.path} (need exactly once): {mutant.original!r}")
    i = hits[0]
    indent = lines[i][: len(lines[i]) - len(lines[i].lstrip())]
    lines[i] = indent + mutant.mutated + "\n"
    path.write_text("".join(lines), encoding="utf-8")


def check_all_apply() -> list[str]:
    """Names of the mutants whose original line is not found exactly once."""
    bad = []
    for m in MUTANTS:
        text = (ROOT / m.path).read_text(encoding="utf-8").splitlines()
        if sum(line.strip() == m.original for line in text) != 1:
            bad.append(m.name)
    return bad


def run_mutant(mutant: Mutant, timeout: float) -> tuple[str, float, str]:
    """Apply ``mutant`` in a temporary copy and run the tests: (verdict, seconds, tail)."""
    with tempfile.TemporaryDirectory(prefix="mutant-") as tmp:
        tree = Path(tmp)
        _copy_tree(tree)
        _apply(tree, mutant)
        env = {**os.environ, "PYTHONPATH": str(tree), "HYPOTHESIS_PROFILE": "ci"}
        start = time.perf_counter()
        try:
            proc = subprocess.run(TEST_COMMAND, cwd=tree, env=env, capture_output=True,
                                  text=True, timeout=timeout, check=False)
        except subprocess.TimeoutExpired:
            return "caught (timeout)", time.perf_counter() - start, ""
        seconds = time.perf_counter() - start
        tail = (proc.stdout.strip().splitlines() or [""])[-1]
        return ("escaped" if proc.returncode == 0 else "caught"), seconds, tail


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--list", action="store_true", help="list the mutants and exit")
    parser.add_argument("-k", default="", help="only mutants whose name contains this")
    parser.add_argument("--timeout", type=float, default=300.0,
                        help="seconds per mutant before it counts as caught (default 300)")
    args = parser.parse_args(argv)
    chosen = [m for m in MUTANTS if args.k.lower() in m.name.lower()]
    if args.list:
        for m in chosen:
            print(f"{m.name}\n  {m.path}\n  - {m.original}\n  + {m.mutated}")
        print("test command:", " ".join(TEST_COMMAND[1:]))
        return 0
    bad = check_all_apply()
    if bad:
        print("mutants that no longer apply:", "; ".join(bad), file=sys.stderr)
        return 2
    caught = 0
    for m in chosen:
        verdict, seconds, tail = run_mutant(m, args.timeout)
        caught += verdict.startswith("caught")
        print(f"{verdict:>16}  {seconds:6.1f} s  {m.name}  [{tail}]", flush=True)
    print(f"score: {caught}/{len(chosen)} caught")
    return 0 if caught == len(chosen) else 1


if __name__ == "__main__":
    raise SystemExit(main())
