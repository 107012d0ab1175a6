"""The ``ridecharge`` command: run the paper's case study and write its outputs.

Subcommands
-----------
``ridecharge run``
    Simulate one or more cases (default ``bau,case1``: business as usual
    against the paper's case 1) on the embedded synthetic day, a demand CSV
    or a TLC parquet file, and write per case into ``OUT/<case>/``:
    ``series.parquet``, ``series.csv``, ``slots.csv``, ``rides.csv``,
    ``summary.json``, ``scenario.toml`` and ``plots/*.png``; with several
    cases also ``OUT/comparison.csv`` and ``OUT/plots/compare_*.png``.
    Prints a short table (QoS, PL, missed rides, certified slots).
``ridecharge scenario``
    Write a preset scenario as TOML (or print it) to edit and pass back with
    ``ridecharge run --scenario FILE.toml``.

Bad input (an unknown case, a malformed time, a missing file, an invalid
scenario value, a demand file with requests outside the window or fewer than
5 requests without ``--allow-empty``, a window over 31 days, an ``--out``
that cannot be written) prints one line naming the option to stderr and
returns exit code 2, without a traceback, before anything is simulated or
written. ``run`` writes its outputs into a temporary folder beside ``--out``
and renames it into place, so the folder holds one complete run or none (a
rerun replaces it whole; a failed or interrupted one leaves it as it was),
and prints the demand loader's drop report (kept, dropped per reason,
sampled out). Per the architecture, this module and
``ridecharge.analysis`` are the only writers of files; the plots come from
:mod:`ridecharge.plots`.

Examples
--------
.. code-block:: console

    $ ridecharge run                       # bau + case1, sunny, 06:00-24:15
    $ ridecharge run --case case2 --willingness 0.75 --weather cloudy_am
    $ ridecharge run --end 48:00 --case bau   # the paper's 42-hour run (to day 2, 00:00)
    $ ridecharge scenario --case case1 --out my.toml && ridecharge run --scenario my.toml
"""

from __future__ import annotations

import argparse
import datetime as _dt
import json
import math
import os
import re
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass
from importlib import import_module
from pathlib import Path
from typing import Any, TextIO

import numpy as np
import pandas as pd

__all__ = ["CLIError", "build_parser", "main", "parse_cases", "parse_clock"]

CASES: tuple[str, ...] = ("bau", "fossil", "case1", "case2")
WEATHERS: tuple[str, ...] = ("sunny", "cloudy_am", "cloudy_pm")
CERTIFICATES: tuple[str, ...] = ("ni", "merit", "none")
#: Scenario presets of --preset: the paper's, or with every choice of the authors' code.
PRESETS: tuple[str, ...] = ("paper", "authors_code")
DEFAULT_CASES = "bau,case1"
SCENARIO_DEFAULT_CASE = "case1"
#: A window reaching this many minutes past the demand's last request (or
#: starting this long before its first) gets a warning: the demand does not
#: cover it. The default window ends 15 minutes after the built-in day.
WINDOW_SLACK_MINUTES = 60
DEFAULT_OUT = "runs/default"
EXIT_OK = 0
EXIT_USAGE = 2
EXIT_INTERRUPTED = 130

_CLOCK = re.compile(r"^\s*(\d{1,3}):([0-5]\d)\s*$")


class CLIError(Exception):
    """Bad command-line input; the message names the option.

    Parameters
    ----------
    option : str
        The option at fault, e.g. ``"--start"``.
    message : str
        What is wrong and how to fix it.
    """

    def __init__(self, option: str, message: str) -> None:
        super().__init__(f"{option}: {message}")
        self.option = option


# ---------------------------------------------------------------------------
# argument parsing
# ---------------------------------------------------------------------------


def parse_clock(text: str, option: str = "--start") -> int:
    """Parse ``HH:MM`` into absolute minutes since 00:00 of day 0.

    Hours may exceed 23 for multi-day windows (``24:15`` is 00:15 of day 1,
    ``42:00`` is 18:00 of day 1).

    Parameters
    ----------
    text : str
        Clock time ``H:MM`` or ``HH:MM`` (up to 3 hour digits).
    option : str, default "--start"
        Option name for the error message.

    Returns
    -------
    int
        Minutes [min].

    Raises
    ------
    CLIError
        If ``text`` is not of the form ``HH:MM`` with minutes 00..59.

    Examples
    --------
    >>> parse_clock("06:00"), parse_clock("24:15"), parse_clock("42:00")
    (360, 1455, 2520)
    """
    match = _CLOCK.match(text)
    if match is None:
        raise CLIError(
            option,
            f"bad time {text!r}; use HH:MM with minutes 00-59 (e.g. 06:00, 24:15, 48:00)",
        )
    return int(match.group(1)) * 60 + int(match.group(2))


def parse_cases(values: Sequence[str] | None, default: str = DEFAULT_CASES) -> list[str]:
    """Cases from repeated and/or comma-separated ``--case`` values, in order, unique.

    Parameters
    ----------
    values : sequence of str or None
        Raw ``--case`` values (``None``: use ``default``).
    default : str
        Comma list used when ``values`` is ``None``.

    Returns
    -------
    list of str

    Raises
    ------
    CLIError
        If a case is unknown or the list is empty.

    Examples
    --------
    >>> parse_cases(["bau,case1", "case2", "bau"])
    ['bau', 'case1', 'case2']
    """
    raw = [default] if values is None else list(values)
    cases: list[str] = []
    for item in raw:
        for name in item.split(","):
            name = name.strip().lower()
            if not name:
                continue
            if name not in CASES:
                raise CLIError(
                    "--case", f"unknown case {name!r}; choose from {', '.join(CASES)}"
                )
            if name not in cases:
                cases.append(name)
    if not cases:
        raise CLIError("--case", f"no case given; choose from {', '.join(CASES)}")
    return cases


def _add_scenario_options(parser: argparse.ArgumentParser, *, several_cases: bool) -> None:
    """Options shared by ``run`` and ``scenario`` (defaults resolved later).

    ``several_cases``: ``run`` takes several cases, ``scenario`` writes one.
    """
    group = parser.add_argument_group("scenario")
    if several_cases:
        case_help = (f"case(s) to run: {', '.join(CASES)}; repeat or comma-separate "
                     f"(default: {DEFAULT_CASES}; with --scenario: the file's case)")
    else:
        case_help = (f"the case to write, one of {', '.join(CASES)} "
                     f"(default: {SCENARIO_DEFAULT_CASE}; with --scenario: the file's case)")
    group.add_argument("--case", action="append", metavar="CASE", help=case_help)
    group.add_argument("--weather", choices=WEATHERS,
                       help="PV weather preset (default: sunny)")
    group.add_argument("--willingness", type=float, metavar="P",
                       help="probability a rider is willing to share, 0..1 (default: 1.0)")
    group.add_argument("--fleet", type=int, metavar="N", help="number of EVs (default: 100)")
    group.add_argument("--seed", type=int, metavar="S", help="random seed (default: 0)")
    group.add_argument("--start", metavar="HH:MM",
                       help="window start, clock time of day 0 (default: 06:00)")
    group.add_argument("--end", metavar="HH:MM",
                       help="window end; may exceed 24:00 for several days, e.g. 24:15 or "
                            "48:00 for the paper's 42-hour run (default: 24:15)")
    group.add_argument("--certificate", choices=CERTIFICATES,
                       help="per-slot equilibrium certificate (default: ni)")
    group.add_argument("--scenario", metavar="FILE.toml",
                       help="load a scenario file; the options above override its fields")
    group.add_argument("--preset", choices=PRESETS,
                       help="'paper' (default) or 'authors_code': every implementation "
                            "choice of the authors' code on (ridecharge.scenario.AUTHORS_CODE), "
                            "also on top of --scenario")
    data = parser.add_argument_group("inputs (recorded in scenario.toml)")
    data.add_argument("--demand", metavar="SOURCE",
                      help="'builtin' (embedded synthetic day, default), a demand CSV "
                           "(minute, origin, destination; area labels 1..n) or a TLC "
                           "yellow-taxi .parquet file (needs --date)")
    data.add_argument("--minute-origin", metavar="HH:MM",
                      help="clock time of minute 0 of the demand CSV (default: its "
                           "minute_origin column, else 00:00 of day 0)")
    data.add_argument("--date", metavar="YYYY-MM-DD",
                      help="day 0 of a TLC parquet demand (e.g. 2022-03-01); also the date of "
                           "--pv pvlib (default 2022-03-01)")
    data.add_argument("--pv", metavar="SOURCE",
                      help="'preset' (paper's fitted profile for --weather, default), "
                           "'pvlib' (clear sky for New York on --date with the weather's "
                           "clouds) or a CSV file with a normalized profile")
    data.add_argument("--pv-column", metavar="NAME",
                      help="column of the --pv CSV (default: pv)")
    data.add_argument("--pv-normalize", action="store_true", default=None,
                      help="rescale the --pv CSV column to peak 1 (else it must lie in [0, 1])")


_ANALYSIS_COMMANDS = (
    ("table", "reproduce the paper's Table 2 over N seeds",
     "Run (or resume) the Monte Carlo sweep behind the paper's Table 2 and "
     "write OUT/table.md and OUT/table.csv, published values alongside."),
    ("figures", "reproduce the paper's figures averaged over N seeds, with a report page",
     "Run (or resume) the sweeps behind the paper's figures and extra findings "
     "and write OUT/<name>.png, OUT/report.md and OUT/report.html."),
    ("schemes", "compare best-response schemes slot by slot and over whole days",
     "Gauss-Seidel vs Jacobi (and proximal / damped variants) on every slot of "
     "simulated days and on whole-day QoS/PL; writes OUT/schemes.md/.csv and "
     "histograms."),
    ("ablation", "switch the authors' implementation choices on one at a time",
     "Run case 1 and case 2 (75 %) with the paper's preset, each of the "
     "authors' implementation choices alone and all of them, over N seeds; "
     "write OUT/ablation.md and OUT/ablation.csv."),
)
"""(name, help, description) of the subcommands implemented in :mod:`ridecharge.analysis`."""


def build_parser() -> argparse.ArgumentParser:
    """The ``ridecharge`` argument parser.

    ``run`` and ``scenario`` live here; ``table``, ``figures``, ``schemes`` and
    ``ablation`` are implemented in the experiment layer (``ridecharge.analysis.<name>``,
    each providing ``add_<name>_arguments`` and ``<name>_command``): the
    command line is the one place where the layers meet.

    Returns
    -------
    argparse.ArgumentParser
    """
    parser = argparse.ArgumentParser(
        prog="ridecharge",
        description="Renewable-based EV charging in ride-sharing: simulate the paper's "
                    "case study and write series, summaries and plots.",
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {_version()}")
    sub = parser.add_subparsers(dest="command", metavar="{run,scenario,table,figures,schemes,ablation,compete}")
    sub.required = True

    run = sub.add_parser(
        "run", help="simulate cases and write outputs",
        description="Simulate one or more cases and write OUT/<case>/{series.parquet, "
                    "series.csv, slots.csv, rides.csv, summary.json, scenario.toml, plots/}.",
    )
    _add_scenario_options(run, several_cases=True)
    sampling = run.add_argument_group("TLC sampling and checks")
    sampling.add_argument("--sample-fraction", type=float, metavar="F",
                          help="share of the TLC parquet trips kept, in (0, 1] "
                               "(default: the paper's 0.125 = 1/8)")
    sampling.add_argument("--sampling", choices=("bernoulli", "paper-rounding"),
                          help="TLC sub-sampling: 'bernoulli' keeps each trip with probability F "
                               "(unbiased, default); 'paper-rounding' keeps round(n*F) of the n "
                               "trips of each minute, as the authors did (biased on sparse data)")
    sampling.add_argument("--allow-empty", action="store_true",
                          help="accept a demand file with fewer than 5 requests in the window "
                               "(else an error)")
    output = run.add_argument_group("outputs")
    output.add_argument("--out", default=DEFAULT_OUT, metavar="DIR",
                        help=f"output folder (default: {DEFAULT_OUT}); written whole into a "
                             "temporary folder beside it, then renamed into place, replacing "
                             "an earlier run's folder")
    output.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    output.add_argument("--quiet", action="store_true",
                        help="no progress bar or progress messages (the table is still printed)")
    run.set_defaults(handler=_cmd_run)

    scen = sub.add_parser(
        "scenario", help="write a preset scenario as TOML",
        description="Write the paper's preset scenario (with the given overrides) as TOML, "
                    "to edit and pass to 'ridecharge run --scenario'.",
    )
    _add_scenario_options(scen, several_cases=False)
    scen.add_argument("--out", metavar="FILE.toml",
                      help="file to write (default: print to stdout)")
    scen.set_defaults(handler=_cmd_scenario)

    from ridecharge.compete import command as compete

    rival = sub.add_parser(
        "compete", help="competing operators sharing the stations' chargers (a GNEP per slot)",
        description="Simulate K operators sharing the PV stations' chargers (default: one "
                    "operator of 100 EVs, two of 50, two of 100; Gauss-Seidel and Jacobi), "
                    "certify every joint slot with gnep.verify and write OUT/compete.csv and "
                    "per-operator run folders.")
    compete.add_compete_arguments(rival)
    rival.set_defaults(handler=compete.compete_command)

    for name, help_, description in _ANALYSIS_COMMANDS:
        module = import_module(f"ridecharge.analysis.{name}")
        command = sub.add_parser(name, help=help_, description=description)
        getattr(module, f"add_{name}_arguments")(command)
        command.set_defaults(handler=getattr(module, f"{name}_command"))
    return parser


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("ridecharge")
    except PackageNotFoundError:
        return "unknown"


# ---------------------------------------------------------------------------
# scenario assembly
# ---------------------------------------------------------------------------


def _overrides(args: argparse.Namespace) -> dict[str, Any]:
    """Scenario fields given explicitly on the command line, checked."""
    out: dict[str, Any] = {}
    if args.weather is not None:
        out["weather"] = args.weather
    if args.willingness is not None:
        if not (math.isfinite(args.willingness) and 0.0 <= args.willingness <= 1.0):
            raise CLIError("--willingness",
                           f"{args.willingness!r} is not a probability; use a value in 0..1")
        out["willingness"] = args.willingness
    if args.fleet is not None:
        if args.fleet < 0:
            raise CLIError("--fleet", f"{args.fleet} EVs; the fleet size must be >= 0")
        out["fleet__n_evs"] = args.fleet
    if args.seed is not None:
        if args.seed < 0:
            raise CLIError("--seed", f"{args.seed}; seeds must be >= 0")
        out["seed"] = args.seed
    if args.start is not None:
        out["start_minute"] = parse_clock(args.start, "--start")
    if args.end is not None:
        out["end_minute"] = parse_clock(args.end, "--end")
    if args.certificate is not None:
        out["certificate"] = args.certificate
    return out


def _inputs(args: argparse.Namespace, base: Any) -> Any:
    """The scenario's input sources: the command line's, else the base scenario's."""
    import dataclasses

    def path_or_keyword(value: str, keywords: tuple[str, ...]) -> str:
        # files are recorded by absolute path, so the scenario file works from anywhere
        return value if value in keywords else str(Path(value).resolve())

    inputs = base.inputs
    changes: dict[str, Any] = {}
    if args.demand is not None:
        changes["demand"] = path_or_keyword(args.demand, ("builtin",))
        if changes["demand"] != inputs.demand:
            # another demand source: a scenario file's TLC sampling does not carry over
            changes["sample_fraction"] = changes["sampling"] = None
    fraction = getattr(args, "sample_fraction", None)
    if fraction is not None:
        if not (math.isfinite(fraction) and 0.0 < fraction <= 1.0):
            raise CLIError("--sample-fraction", f"{fraction!r} is not a share in (0, 1]; the "
                                                "paper keeps 0.125 (1/8)")
        changes["sample_fraction"] = fraction
    if getattr(args, "sampling", None) is not None:
        changes["sampling"] = args.sampling
    if args.minute_origin is not None:
        changes["minute_origin"] = parse_clock(args.minute_origin, "--minute-origin")
    if args.date is not None:
        changes["date"] = _parse_date(args.date)
    if args.pv is not None:
        changes["pv"] = path_or_keyword(args.pv, ("preset", "pvlib"))
    if args.pv_column is not None:
        changes["pv_column"] = args.pv_column
    if args.pv_normalize is not None:
        changes["pv_normalize"] = True
    return dataclasses.replace(inputs, **changes)


def _scenarios(args: argparse.Namespace, default_cases: str) -> list[Any]:
    """One Scenario per requested case: file or preset, then the overrides."""
    from gnep.exceptions import InvalidInputError
    from ridecharge.scenario import AUTHORS_CODE, Scenario

    overrides = _overrides(args)
    if args.preset == "authors_code":
        overrides = {**AUTHORS_CODE, **overrides}
    if args.scenario is not None:
        path = Path(args.scenario)
        if not path.is_file():
            raise CLIError("--scenario", f"no such file {str(path)!r}")
        try:
            base = Scenario.from_toml(path)
        except (InvalidInputError, OSError, UnicodeDecodeError) as error:
            raise CLIError("--scenario", f"cannot load {str(path)!r}: {error}") from None
        cases = parse_cases(args.case, default=base.case)
    else:
        base = Scenario()
        cases = parse_cases(args.case, default=default_cases)
    overrides["inputs"] = _inputs(args, base)
    start = overrides.get("start_minute", base.start_minute)
    end = overrides.get("end_minute", base.end_minute)
    if end <= start:
        option = "--end" if "end_minute" in overrides else "--start"
        raise CLIError(option, f"the window end {_clock(end)} must be after its start "
                               f"{_clock(start)}")
    scenarios = []
    for case in cases:
        try:
            scenarios.append(base.replace(case=case, **overrides))
        except InvalidInputError as error:
            raise CLIError("--scenario" if args.scenario else "--case",
                           f"invalid scenario: {error}") from None
    return scenarios


def _clock(minute: int) -> str:
    return f"{minute // 60:02d}:{minute % 60:02d}"


# ---------------------------------------------------------------------------
# inputs
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class _Inputs:
    demand: Any
    demand_info: dict[str, Any]
    pv: np.ndarray | None
    pv_info: dict[str, Any]


def _parse_date(text: str | None, option: str = "--date") -> str | None:
    if text is None:
        return None
    try:
        return _dt.date.fromisoformat(text).isoformat()
    except ValueError:
        raise CLIError(option, f"bad date {text!r}; use YYYY-MM-DD (e.g. 2022-03-01)") from None


def _load_demand(args: argparse.Namespace, scenario: Any) -> tuple[Any, dict[str, Any]]:
    """Read and check ``--demand`` (same loader and checks as the sweeps)."""
    from gnep.exceptions import InvalidInputError
    from ridecharge import inputs

    source = scenario.inputs.demand
    date = scenario.inputs.date
    # the command line's sampling options, else the scenario file's (recorded so a rerun
    # from scenario.toml draws the same day)
    fraction = scenario.inputs.sample_fraction
    sampling = scenario.inputs.sampling
    if source == "builtin":
        if fraction is not None or sampling is not None:
            option = "--sample-fraction" if fraction is not None else "--sampling"
            raise CLIError(option, "applies to a TLC parquet --demand only; the builtin "
                                   "synthetic day is generated at the paper's 1/8 scale")
        return None, {"source": "builtin synthetic day", "demand_seed": scenario.demand_seed}
    path = Path(source)
    if not path.is_file():
        raise CLIError("--demand", f"no such file {source!r}; pass 'builtin', a demand CSV "
                                   "or a TLC .parquet file")
    parquet = inputs.is_parquet(path)
    if parquet and date is None:
        raise CLIError("--date", f"a TLC parquet demand ({source!r}) needs "
                                 "--date YYYY-MM-DD (day 0 of the window)")
    if not parquet and (fraction is not None or sampling is not None):
        option = "--sample-fraction" if fraction is not None else "--sampling"
        raise CLIError(option, f"applies to a TLC parquet --demand only; {source!r} is a "
                               "demand CSV (its rows are the requests)")
    seed = scenario.demand_seed if scenario.demand_seed is not None else scenario.seed
    start, end = scenario.demand_window
    try:
        demand, info = inputs.load_demand_file(
            path, start_minute=start, end_minute=end, n_areas=scenario.n_areas, date=date,
            seed=seed, sample_fraction=fraction, sampling=sampling,
            minute_origin=scenario.inputs.minute_origin,
        )  # fmt: skip
        inputs.check_demand(demand, scenario.start_minute, scenario.end_minute,
                            allow_empty=args.allow_empty, source=repr(source),
                            drops=info.get("drops"))  # fmt: skip
    except (InvalidInputError, OSError) as error:
        raise CLIError("--demand", str(error)) from None
    return demand, info


def _print_drops(info: dict[str, Any], stream: TextIO) -> None:
    """One line: what the demand loader kept, dropped per reason and sampled out."""
    drops = info.get("drops")
    if drops is None:
        if "requests" in info:
            print(f"demand: {info['requests']} requests from {info['source']}", file=stream)
        return
    reasons = ", ".join(f"{k.replace('_', ' ')} {drops[k]}" for k in
                        ("bad_timestamp", "outside_window", "unknown_zone", "outside_areas"))
    print(f"demand: {drops['input_rows']} trips in {info['source']}: kept {drops['kept']}, "
          f"dropped {reasons}, sampled out {drops['subsampled']} "
          f"({info['sampling']}, fraction {info['sample_fraction']:g}, seed "
          f"{info['sample_seed']})", file=stream)


def _load_pv(args: argparse.Namespace, scenario: Any) -> tuple[np.ndarray | None, dict[str, Any]]:
    from gnep.exceptions import InvalidInputError
    from ridecharge import pv as pv_mod

    source = scenario.inputs.pv
    column = scenario.inputs.pv_column
    if source == "preset":
        return None, {"source": f"preset:{scenario.weather}"}
    if source == "pvlib":
        date = scenario.inputs.date or "2022-03-01"
        try:
            profile = pv_mod.pvlib_profile(date=date, weather=scenario.weather)
        except InvalidInputError as error:
            raise CLIError("--pv", f"pvlib profile failed: {error}") from None
        return profile, {"source": f"pvlib:{date}:{scenario.weather}"}
    path = Path(source)
    if not path.is_file():
        raise CLIError("--pv", f"no such file {source!r}; pass 'preset', 'pvlib' or a CSV file")
    try:
        profile = pv_mod.load_profile_csv(path, column, normalize=scenario.inputs.pv_normalize)
    except InvalidInputError as error:
        option = "--pv-column" if "not found" in str(error) else "--pv"
        raise CLIError(option, str(error)) from None
    except (OSError, ValueError, pd.errors.ParserError) as error:
        raise CLIError("--pv", f"cannot read {source!r}: {error}") from None
    return profile, {"source": f"csv:{path.name}:{column}"}


# ---------------------------------------------------------------------------
# outputs
# ---------------------------------------------------------------------------


def _jsonable(value: Any) -> Any:
    """Plain JSON types; non-finite floats become ``None``."""
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, Path):
        return str(value)
    return value


def _equilibrium_summary(result: Any) -> dict[str, Any]:
    m = result.metrics
    slots = result.slots
    out: dict[str, Any] = {
        "slots_total": m.slots_total,
        "slots_certified": m.slots_certified,
        "slots_cycled": m.slots_cycled,
        "slots_maxiter": m.slots_maxiter,
    }
    if len(slots):
        nit = pd.to_numeric(slots["nit"], errors="coerce")
        gap = pd.to_numeric(slots["ni_gap"], errors="coerce")
        out.update(
            slots_converged=int(slots["converged"].astype(bool).sum()),
            mean_iterations=float(nit.mean()),
            max_iterations=int(nit.max()),
            max_ni_gap=float(gap.max()) if gap.notna().any() else None,
        )
    return out


def _write_case(result: Any, outdir: Path, inputs: _Inputs, elapsed: float,
                plots: bool) -> dict[str, Any]:
    from ridecharge.outputs import rides_table, slots_table
    from ridecharge.plots import plot_run

    outdir.mkdir(parents=True, exist_ok=True)
    files = {
        "series_parquet": outdir / "series.parquet",
        "series_csv": outdir / "series.csv",
        "slots_csv": outdir / "slots.csv",
        "rides_csv": outdir / "rides.csv",
        "scenario_toml": outdir / "scenario.toml",
        "summary_json": outdir / "summary.json",
    }
    result.series.to_parquet(files["series_parquet"], index=False)
    result.series.to_csv(files["series_csv"], index=False)
    # the published tables (ridecharge/schemas): areas 1..9, empty cells for "not served"
    slots_table(result.slots).to_csv(files["slots_csv"], index=False)
    rides_table(result.rides).to_csv(files["rides_csv"], index=False)
    result.scenario.to_toml(files["scenario_toml"])
    plot_files = plot_run(result, outdir / "plots") if plots else []
    summary = {
        **result.summary(),
        "equilibrium": _equilibrium_summary(result),
        "demand": inputs.demand_info,
        "pv": inputs.pv_info,
        "runtime_seconds": round(elapsed, 3),
        "scenario": result.scenario.to_dict(),
        "files": {k: p.name for k, p in files.items()},
        "plots": [str(p.relative_to(outdir)) for p in plot_files],
    }
    files["summary_json"].write_text(
        json.dumps(_jsonable(summary), indent=2, allow_nan=False) + "\n", encoding="utf-8"
    )
    return summary


def _comparison_frame(results: dict[str, Any]) -> pd.DataFrame:
    rows = []
    for name, result in results.items():
        metrics = result.metrics.to_dict()
        by_station = metrics.pop("pl_by_station", {}) or {}
        row = {"case": name, **metrics}
        row.update({f"pl_station_{label}": value for label, value in by_station.items()})
        rows.append(row)
    return pd.DataFrame(rows)


def _pct(value: Any) -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "-"
    return f"{100.0 * float(value):.1f}"


def _print_table(results: dict[str, Any], outdir: Path, plots: bool, stream: TextIO) -> None:
    header = f"{'case':<8}{'QoS %':>8}{'PL %':>8}{'missed':>8}{'rides':>8}  slots certified/total"
    lines = [header, "-" * len(header)]
    for name, result in results.items():
        m = result.metrics
        lines.append(
            f"{name:<8}{_pct(m.qos):>8}{_pct(m.pl_total):>8}{m.rides_missed:>8d}"
            f"{m.ride_requests:>8d}  {m.slots_certified}/{m.slots_total}"
        )
    print("\n".join(lines), file=stream)
    print(f"outputs: {outdir}/<case>/ (series, slots, rides, summary.json, scenario.toml)",
          file=stream)
    if plots:
        print(f"plots:   {outdir}/<case>/plots/*.png", file=stream)
        if len(results) > 1:
            print(f"compare: {outdir}/comparison.csv, {outdir}/plots/compare_*.png",
                  file=stream)
    elif len(results) > 1:
        print(f"compare: {outdir}/comparison.csv", file=stream)


# ---------------------------------------------------------------------------
# subcommands
# ---------------------------------------------------------------------------


def _warn(message: str) -> None:
    print(f"ridecharge run: warning: {message}", file=sys.stderr)


def window_warnings(request_minutes: np.ndarray, start_minute: int,
                    end_minute: int) -> list[str]:
    """Warnings for a simulation window that the demand does not cover.

    Parameters
    ----------
    request_minutes : ndarray of int
        Minutes of the ride requests that fell in the window [min since
        00:00 of day 0].
    start_minute, end_minute : int
        The window ``[start, end)`` [min].

    Returns
    -------
    list of str
        Empty when requests span the window up to :data:`WINDOW_SLACK_MINUTES`
        at either end; otherwise one message per uncovered end, or one saying
        that no request falls in the window.

    Raises
    ------
    None
    """
    minutes = np.asarray(request_minutes)
    window = f"{_clock(start_minute)}-{_clock(end_minute)}"
    if minutes.size == 0:
        return [f"no ride request falls in the window {window}: check --start/--end against "
                "the demand (the built-in day has requests 06:00-24:00 of day 0)"]
    out = []
    first, last = int(minutes.min()), int(minutes.max())
    if first - start_minute > WINDOW_SLACK_MINUTES:
        out.append(f"the window {window} starts {first - start_minute} min before the first "
                   f"ride request ({_clock(first)}): the demand does not cover its start")
    if end_minute - 1 - last > WINDOW_SLACK_MINUTES:
        out.append(f"the window {window} runs {end_minute - 1 - last} min past the last ride "
                   f"request ({_clock(last)}): the demand day does not cover its end")
    return out


def _simulate(scenario: Any, inputs: _Inputs, *, progress: bool, label: str) -> Any:
    """Run one scenario, with a tqdm bar on stderr when ``progress``.

    Input errors surface when the simulation is built (demand areas outside
    the network, a PV profile of the wrong length); they are reported against
    the option that supplied the data. Errors while stepping are bugs and keep
    their traceback.
    """
    from gnep.exceptions import InvalidInputError
    from ridecharge.simulation import Simulation

    try:
        sim = Simulation(scenario, demand=inputs.demand, pv=inputs.pv)
    except InvalidInputError as error:
        option = "--pv" if str(error).startswith("pv") else "--demand"
        raise CLIError(option, f"does not fit the scenario: {error}") from None
    if not progress:
        return sim.run(progress=False)
    from tqdm import tqdm

    with tqdm(total=scenario.n_minutes, desc=label, unit="min", file=sys.stderr,
              leave=True, dynamic_ncols=True) as bar:
        while not sim.done:
            sim.step()
            bar.update(1)
    return sim.result()


#: Marker file of a folder written by ``ridecharge run``: only such a folder
#: (or an empty one) is replaced whole by a rerun.
_RUN_MARKER = ".ridecharge-run"


def _check_out(outdir: Path) -> Path:
    """Check ``--out`` before simulating; create and return the temporary folder beside it.

    A folder that exists must be an earlier run's output (it is replaced
    whole) or empty, so that a typo cannot replace an unrelated folder.
    """
    import tempfile

    try:
        outdir.stat()
    except FileNotFoundError:
        pass
    except (OSError, ValueError) as error:
        reason = getattr(error, "strerror", None) or str(error)
        raise CLIError("--out", f"invalid folder {str(outdir)[:80]!r}: {reason}") from None
    if outdir.exists() and not outdir.is_dir():
        raise CLIError("--out", f"{str(outdir)!r} exists and is not a folder")
    if outdir.is_dir():
        try:
            entries = {p.name for p in outdir.iterdir()}
        except OSError as error:
            raise CLIError("--out", f"cannot read the folder {str(outdir)!r}: "
                                    f"{error.strerror or error}") from None
        ours = {_RUN_MARKER, "comparison.csv", "plots", *CASES}
        if entries and _RUN_MARKER not in entries and not entries <= ours:
            raise CLIError("--out", f"{str(outdir)!r} holds other files ({sorted(entries)[:3]}"
                                    "...); a run replaces its folder whole, so give a new or "
                                    "empty folder or an earlier run's folder")
    parent = outdir.absolute().parent
    try:
        parent.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=f".{outdir.name}.", suffix=".tmp", dir=parent))
    except (OSError, ValueError) as error:
        reason = getattr(error, "strerror", None) or str(error)
        raise CLIError("--out", f"cannot write into {str(parent)!r}: {reason}; give a "
                                "writable folder") from None
    return tmp


def _move_into_place(tmp: Path, outdir: Path) -> None:
    """Replace ``outdir`` by the finished ``tmp`` folder (two renames, same file system)."""
    import shutil

    old = None
    if outdir.exists():
        old = tmp.with_name(tmp.name[: -len(".tmp")] + ".old")
        os.replace(outdir, old)
    os.replace(tmp, outdir)
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)


def _cmd_run(args: argparse.Namespace) -> int:
    import shutil

    from gnep.exceptions import InvalidInputError
    from ridecharge import inputs
    from ridecharge.plots import compare_runs

    scenarios = _scenarios(args, DEFAULT_CASES)
    first = scenarios[0]
    try:
        inputs.check_window(first.start_minute, first.end_minute)
    except InvalidInputError as error:
        option = "--scenario" if args.end is None and args.scenario is not None else "--end"
        raise CLIError(option, str(error)) from None
    # Absolute, so that "--out ." names a folder that can be renamed into place.
    outdir = Path(os.path.abspath(args.out))
    # Inputs first, then the folder: a bad input leaves nothing behind.
    # Demand and PV depend only on the window, seeds and weather, shared by the cases.
    demand, demand_info = _load_demand(args, first)
    pv, pv_info = _load_pv(args, first)
    inputs_ = _Inputs(demand, demand_info, pv, pv_info)
    tmp = _check_out(outdir)
    plots = not args.no_plots
    results: dict[str, Any] = {}
    try:
        (tmp / _RUN_MARKER).write_text("written by ridecharge run\n", encoding="utf-8")
        for scenario in scenarios:
            if scenario.fleet.n_evs == 0:
                _warn(f"{scenario.case}: the fleet has 0 EVs (--fleet 0): every ride is missed")
            t0 = time.perf_counter()
            result = _simulate(scenario, inputs_, progress=not args.quiet, label=scenario.case)
            elapsed = time.perf_counter() - t0
            for message in window_warnings(result.rides["minute"].to_numpy(),
                                           scenario.start_minute, scenario.end_minute):
                _warn(f"{scenario.case}: {message}")
            _write_case(result, tmp / scenario.case, inputs_, elapsed, plots)
            if not args.quiet:
                print(f"{scenario.case}: simulated {scenario.n_minutes} min in {elapsed:.1f} s",
                      file=sys.stderr)
            results[scenario.case] = result
        if len(results) > 1:
            _comparison_frame(results).to_csv(tmp / "comparison.csv", index=False)
            if plots:
                compare_runs(results, tmp / "plots")
        _move_into_place(tmp, outdir)
    except OSError as error:
        raise CLIError("--out", f"writing the outputs failed ({error.strerror or error}); "
                                f"{str(outdir)!r} was left as it was") from None
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    _print_drops(demand_info, sys.stdout)
    _print_table(results, outdir, plots, sys.stdout)
    return EXIT_OK


def _cmd_scenario(args: argparse.Namespace) -> int:
    scenarios = _scenarios(args, SCENARIO_DEFAULT_CASE)
    if len(scenarios) != 1:
        raise CLIError("--case", "give exactly one case to write a scenario file")
    scenario = scenarios[0]
    if args.out is None:
        import tomli_w

        sys.stdout.write(tomli_w.dumps(scenario.to_dict()))
        return EXIT_OK
    path = Path(args.out)
    if path.is_dir():
        raise CLIError("--out", f"{str(path)!r} is a folder; give a file name like case1.toml")
    if not path.parent.is_dir():
        raise CLIError("--out", f"folder {str(path.parent)!r} does not exist")
    scenario.to_toml(path)
    print(f"wrote {path} (edit it, then: ridecharge run --scenario {path})", file=sys.stderr)
    return EXIT_OK


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``ridecharge`` console script.

    Parameters
    ----------
    argv : sequence of str, optional
        Arguments without the program name (default: ``sys.argv[1:]``).

    Returns
    -------
    int
        0 on success, 2 on bad input (a one-line message naming the option
        goes to stderr; argparse usage errors also return 2), 130 when
        interrupted (Ctrl-C).
    """
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exit_:
        return int(exit_.code) if isinstance(exit_.code, int) else EXIT_USAGE
    try:
        return int(args.handler(args))
    except CLIError as error:
        print(f"ridecharge {args.command}: error: {error}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print(f"ridecharge {args.command}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED


if __name__ == "__main__":
    sys.exit(main())
