"""The ``ridecharge compete`` subcommand (the command-line part of :mod:`ridecharge.compete`).

Without ``--scenario`` it runs the questions of the docs page
(``docs/compete.md``) on the built-in day: case 1, sunny, the paper's
chargers, three configurations -- ``one-100`` (one operator, 100 EVs),
``two-50`` (two operators of 50 EVs, equal shares) and ``two-100`` (two of
100) -- each dispatched by Gauss–Seidel and by Jacobi, for every seed of
``--seeds``. Outputs under ``--out`` (written whole into a temporary folder,
then renamed into place)::

    OUT/compete.csv                 one row per run and operator (and "all")
    OUT/<config>/<method>/seed<k>/compete_slots.csv    one row per joint slot
    OUT/<config>/<method>/seed<k>/<operator>/{series.parquet, series.csv,
        slots.csv, rides.csv, scenario.toml, summary.json[, plots/]}

The per-operator folders have the schema of ``ridecharge run``'s case
folders (``ridecharge.outputs``).
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import pandas as pd

from ridecharge.compete.scenario import CompeteScenario, OperatorParams
from ridecharge.outputs import COMPETE_MARKER

__all__ = ["QUESTION_CONFIGS", "add_compete_arguments", "chargers_label", "compete_command",
           "question_scenarios", "write_csv_atomic", "write_text_atomic"]

#: The docs page's configurations: name -> (fleet sizes, shares).
QUESTION_CONFIGS: dict[str, tuple[tuple[int, ...], tuple[float, ...]]] = {
    "one-100": ((100,), (1.0,)),
    "two-50": ((50, 50), (0.5, 0.5)),
    "two-100": ((100, 100), (0.5, 0.5)),
}

#: The schemes dispatched.
SCHEMES: tuple[str, ...] = ("gauss-seidel", "jacobi")

_MARKER = COMPETE_MARKER


def chargers_label(chargers: str | tuple[int, ...]) -> str:
    """The ``chargers`` cell of ``compete.csv``: a preset word or the counts, space separated.

    Parameters
    ----------
    chargers : str or tuple of int
        :attr:`CompeteScenario.chargers` (``"stations"``, ``"unlimited"`` or
        one count per station [chargers]).

    Returns
    -------
    str
        ``"stations"``, ``"unlimited"`` or e.g. ``"12 19 6 2"`` (never quoted).
    """
    if isinstance(chargers, str):
        return chargers
    return " ".join(str(int(c)) for c in chargers)


def write_csv_atomic(path: Path, frame: pd.DataFrame) -> Path:
    """Write ``frame`` as CSV (no index) atomically (:func:`write_text_atomic`).

    Parameters
    ----------
    path : Path
        Target file; its folder must exist.
    frame : DataFrame
        The table (full float precision; missing values as empty cells).

    Returns
    -------
    Path
        ``path``.
    """
    return write_text_atomic(path, frame.to_csv(index=False))


def write_text_atomic(path: Path, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` via a temporary file in its folder and ``os.replace``.

    A reader sees the old file or the whole new one, never a partial file.

    Parameters
    ----------
    path : Path
        Target file; its folder must exist.
    text : str
        The content.

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    OSError
        If the folder is not writable (the temporary file is removed).
    """
    fd, name = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w", encoding="utf-8", newline="") as handle:
            handle.write(text)
        os.replace(name, path)
    except BaseException:
        Path(name).unlink(missing_ok=True)
        raise
    return path


def question_scenarios(seed: int, start_minute: int, end_minute: int,
                       chargers: str = "stations") -> dict[str, CompeteScenario]:
    """The docs page's configurations for one seed (case 1, sunny).

    Parameters
    ----------
    seed : int
        Base scenario seed (operators' seeds spawned from it for ``K >= 2``).
    start_minute, end_minute : int
        Window [min].
    chargers : str
        :attr:`CompeteScenario.chargers`.

    Returns
    -------
    dict of str to CompeteScenario
    """
    from ridecharge.scenario import paper_scenario

    base = paper_scenario("case1", "sunny", seed=seed, start_minute=start_minute,
                          end_minute=end_minute)
    out = {}
    for name, (sizes, shares) in QUESTION_CONFIGS.items():
        ops = tuple(OperatorParams(chr(ord("A") + k), n, s)
                    for k, (n, s) in enumerate(zip(sizes, shares, strict=True)))
        out[name] = CompeteScenario(base, ops, chargers)
    return out


def add_compete_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``ridecharge compete``."""
    parser.add_argument("--scenario", metavar="FILE.toml",
                        help="a CompeteScenario file (base scenario + [[operators]]); default: "
                             "the docs page's three configurations")
    parser.add_argument("--configs", nargs="+", choices=tuple(QUESTION_CONFIGS),
                        default=list(QUESTION_CONFIGS),
                        help="which of the default configurations to run (default: all)")
    parser.add_argument("--order", nargs="+", metavar="NAME",
                        help="operators' order in Gauss-Seidel sweeps and in the start, by name "
                             "(default: as listed, A first); names not in a run are skipped")
    parser.add_argument("--seeds", type=int, nargs="+", default=[0], metavar="SEED",
                        help="base scenario seeds (default: 0)")
    parser.add_argument("--methods", nargs="+", choices=SCHEMES, default=list(SCHEMES),
                        help="schemes to dispatch, one day each (default: both)")
    parser.add_argument("--certificate", choices=("verify", "fast"), default="verify",
                        help="per-slot certificate: gnep.verify on both games (default) or the "
                             "exact best-response gains only")
    parser.add_argument("--shared-prices", action="store_true",
                        help="also let gnep.verify estimate each operator's price ranges of the "
                             "shared rows and whether common prices fit (slower)")
    parser.add_argument("--chargers", choices=("stations", "unlimited"), default="stations",
                        help="chargers per station for the default configurations (default: "
                             "the paper's station counts 12, 19, 6, 2)")
    parser.add_argument("--start", default="06:00", help="window start HH:MM (default 06:00)")
    parser.add_argument("--end", default="24:15", help="window end HH:MM (default 24:15)")
    parser.add_argument("--out", default="runs/compete", metavar="DIR",
                        help="output folder (default: runs/compete), replaced whole")
    parser.add_argument("--plots", action="store_true",
                        help="also write each operator's per-run plots")
    parser.add_argument("--quiet", action="store_true", help="no progress bars")


def _runs(args: argparse.Namespace, start: int, end: int) -> list[tuple[str, int, Any]]:
    from gnep.exceptions import InvalidInputError
    from ridecharge.cli import CLIError

    if args.scenario is not None:
        try:
            cs = CompeteScenario.from_toml(args.scenario)
        except (OSError, InvalidInputError) as error:
            raise CLIError("--scenario", str(error)) from None
        name = Path(args.scenario).stem
        return [(name, seed, CompeteScenario(cs.base.replace(seed=seed), cs.operators,
                                             cs.chargers, cs.split_seed))
                for seed in args.seeds]
    out = []
    for seed in args.seeds:
        for name, cs in question_scenarios(seed, start, end, args.chargers).items():
            if name in args.configs:
                out.append((name, seed, cs))
    return out


_COUNTS = ("joint_slots", "certified_slots", "verdict_equilibrium", "variational_yes",
           "variational_no", "prices_unequal", "schemes_disagree", "jacobi_conflicts",
           "fallbacks", "cycles")


def _slot_counts(slots: pd.DataFrame) -> dict[str, Any]:
    """The run's joint-slot counts of ``compete.csv`` (all 0 for a day without a slot)."""
    if not len(slots):
        return dict.fromkeys(_COUNTS, 0)
    contested = slots[slots["n_operators"] > 1]
    return {
        "joint_slots": len(slots),
        "certified_slots": int(slots["certified"].sum()),
        "verdict_equilibrium": int((slots["verdict"] == "equilibrium").sum()),
        "variational_yes": int((slots["variational_operators"] == "yes").sum()),
        "variational_no": int((slots["variational_operators"] == "no").sum()),
        "prices_unequal": int((~contested["prices_equal"].astype(bool)).sum()),
        "schemes_disagree": int((slots["schemes_agree"] == False).sum()),  # noqa: E712
        "jacobi_conflicts": int((slots["status_jacobi"] == "conflict").sum()),
        "fallbacks": int(slots["fallback"].sum()),
        "cycles": int((slots["status"] == "cycle").sum()),
    }


def compete_command(args: argparse.Namespace) -> int:
    """Run ``ridecharge compete`` (module docstring)."""
    import shutil

    from ridecharge import cli

    start = cli.parse_clock(args.start, "--start")
    end = cli.parse_clock(args.end, "--end")
    runs = _runs(args, start, end)
    outdir = Path(args.out).absolute()
    if outdir.is_dir() and any(outdir.iterdir()) and not (outdir / _MARKER).exists():
        raise cli.CLIError("--out", f"{str(outdir)!r} holds other files; give a new or empty "
                                    "folder or an earlier 'ridecharge compete' folder")
    outdir.parent.mkdir(parents=True, exist_ok=True)
    tmp = outdir.with_name(f".{outdir.name}.tmp")
    shutil.rmtree(tmp, ignore_errors=True)
    # a crash between the two renames of cli._move_into_place leaves this behind
    shutil.rmtree(outdir.with_name(f".{outdir.name}.old"), ignore_errors=True)
    tmp.mkdir()
    rows = []
    try:
        write_text_atomic(tmp / _MARKER, "written by ridecharge compete\n")
        for name, seed, cs in runs:
            for method in args.methods:
                label = f"{name} {method} seed {seed}"
                t0 = time.perf_counter()
                day = _run_day(cs, method, args.certificate, label, args.quiet,
                               _order(cs, args.order), args.shared_prices)
                elapsed = time.perf_counter() - t0
                folder = tmp / name / method / f"seed{seed}"
                folder.mkdir(parents=True, exist_ok=True)
                write_csv_atomic(folder / "compete_slots.csv", day.slots)
                inputs = cli._Inputs(None, {"source": "built-in synthetic day"}, None,
                                     {"source": f"preset {cs.base.weather}"})
                for op, res in zip(cs.names, day.results, strict=True):
                    cli._write_case(res, folder / op, inputs, elapsed, args.plots)
                counts = _slot_counts(day.slots)
                for r in day.summary().to_dict("records"):
                    rows.append({"config": name, "method": method, "seed": seed,
                                 "order": " ".join(cs.names[k] for k in (
                                     _order(cs, args.order) or range(len(cs.names)))),
                                 "chargers": chargers_label(cs.chargers), **r, **counts,
                                 "runtime_seconds": round(elapsed, 2)})
                if not args.quiet:
                    print(f"{label}: {elapsed:.1f} s", file=sys.stderr)
        table = pd.DataFrame(rows)
        write_csv_atomic(tmp / "compete.csv", table)
        cli._move_into_place(tmp, outdir)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    show = table[["config", "method", "seed", "operator", "n_evs", "qos_percent",
                  "pl_percent", "rides_served"]]
    print(show.to_string(index=False, float_format=lambda v: f"{v:.1f}"))
    return cli.EXIT_OK


def _order(cs: CompeteScenario, names: list[str] | None) -> list[int] | None:
    """Operator indices in the order of ``names`` (unknown names skipped), the rest after."""
    if not names:
        return None
    first = [cs.names.index(n) for n in names if n in cs.names]
    return first + [k for k in range(len(cs.names)) if k not in first]


def _run_day(cs: CompeteScenario, method: str, certificate: str, label: str,
             quiet: bool, order: list[int] | None = None, shared_prices: bool = False) -> Any:
    from ridecharge.compete.day import simulate_compete

    if quiet:
        return simulate_compete(cs, method=method, certificate=certificate, order=order,
                                shared_prices=shared_prices)
    from tqdm import tqdm

    with tqdm(total=cs.base.n_minutes, desc=label, unit="min", file=sys.stderr,
              dynamic_ncols=True) as bar:
        return simulate_compete(cs, method=method, certificate=certificate, order=order,
                                shared_prices=shared_prices,
                                progress=lambda done: bar.update(1))
