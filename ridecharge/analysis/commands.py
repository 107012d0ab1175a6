"""Shared scaffolding of the sweep commands (``ridecharge table|figures|schemes|ablation``).

Every experiment command parses a similar set of options (seeds, fleet,
demand, output and results folders, workers, Dask scheduler, confidence
level, scenario overrides), checks them, builds its run specifications,
runs :func:`ridecharge.analysis.sweep.run_sweep` and exits with 0 (all runs finished),
1 (some runs failed) or 2 (bad input: a one-line message that names the
option, on stderr). This module holds the pieces they share:

- :func:`add_sweep_options` adds the common options, with each command's
  own defaults and help texts passed in;
- :class:`UsageError`, :func:`check_at_least`, :func:`check_sweep_options`,
  :func:`parse_overrides`, :func:`resolve_demand`, :func:`grid_error`,
  :func:`output_folder` and :func:`prepare_output` validate the options;
- :func:`run_command` and :func:`run_main` turn a :class:`UsageError` into
  exit code 2 and give each command its stand-alone entry point;
- :func:`failed_run_ids`, :func:`command_line` and :func:`write_text_atomic`
  help write the outputs.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from collections.abc import Callable, Iterable, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ridecharge.analysis.sweep import RunSpec, SweepInputError, load_failures

if TYPE_CHECKING:
    import pandas as pd
    from matplotlib.figure import Figure

__all__ = [
    "CONFIDENCE_HELP",
    "RESULTS_HELP",
    "SET_HELP",
    "UsageError",
    "add_sweep_options",
    "check_at_least",
    "check_sweep_options",
    "command_line",
    "failed_run_ids",
    "grid_error",
    "output_folder",
    "parse_overrides",
    "prepare_output",
    "resolve_demand",
    "run_command",
    "run_main",
    "save_png",
    "sweep_options",
    "write_csv_atomic",
    "write_text_atomic",
]

#: Default help text of ``--results``.
RESULTS_HELP = "results folder of the sweep, reused to resume (default: OUT/results)"
#: Default help text of ``--confidence``.
CONFIDENCE_HELP = "confidence level of the intervals (default: 0.95)"
#: Default help text of ``--set``.
SET_HELP = "scenario override for every run, VALUE parsed as JSON; repeatable"

#: Options after which :func:`add_sweep_options` can insert a command's own ones.
_ANCHORS = ("--seeds", "--base-seed", "--fleet", "--date", "--out", "--results", "--workers",
            "--retry-failed", "--confidence", "--set", "--quiet")  # fmt: skip


class UsageError(Exception):
    """Bad command-line input; the message names the option.

    Parameters
    ----------
    option : str
        The offending option, e.g. ``"--seeds"``.
    message : str
        What is wrong and how to fix it.

    Attributes
    ----------
    option, message : str
        As given; ``str(error)`` is ``"OPTION: MESSAGE"``.
    """

    def __init__(self, option: str, message: str) -> None:
        super().__init__(f"{option}: {message}")
        self.option = option
        self.message = message


# ------------------------------------------------------------------- parser
def add_sweep_options(
    parser: argparse.ArgumentParser,
    *,
    seeds_default: int,
    seeds_help: str,
    out_default: str,
    out_help: str,
    fleet: bool = True,
    demand: bool = True,
    results_help: str | None = RESULTS_HELP,
    scheduler: bool = True,
    confidence_help: str | None = CONFIDENCE_HELP,
    set_help: str = SET_HELP,
    quiet_help: str = "no progress bar",
    after: Mapping[str, Callable[[argparse.ArgumentParser], object]] | None = None,
    faults: bool = False,
) -> argparse.ArgumentParser:
    """Add the options shared by the sweep commands to ``parser`` and return it.

    The options come in this order (those switched off are left out):
    ``--seeds``, ``--base-seed``, ``--fleet``, ``--demand``, ``--date``,
    ``--out``, ``--results``, ``--workers``, ``--scheduler``,
    ``--retry-failed``, (with ``faults``) ``--timeout``, ``--max-retries``,
    ``--allow-empty``, ``--confidence``, ``--set`` (stored in
    ``overrides``), ``--quiet``.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The command's parser.
    seeds_default : int
        Default of ``--seeds`` (seeds per configuration).
    seeds_help : str
        Help text of ``--seeds`` (it should state the default).
    out_default : str
        Default of ``--out`` (the output folder).
    out_help : str
        Help text of ``--out``.
    fleet : bool, optional
        Add ``--fleet`` (number of EVs, default 100).
    demand : bool, optional
        Add ``--demand`` (default ``"builtin"``) and ``--date``.
    results_help : str or None, optional
        Help text of ``--results``; None: no ``--results`` option.
    scheduler : bool, optional
        Add ``--scheduler`` and ``--retry-failed``.
    confidence_help : str or None, optional
        Help text of ``--confidence`` (default 0.95); None: no such option.
    set_help : str, optional
        Help text of ``--set``.
    quiet_help : str, optional
        Help text of ``--quiet``.
    faults : bool, optional
        Add ``--timeout`` (per-run wall-time limit [s]), ``--max-retries``
        and ``--allow-empty`` after ``--retry-failed``; the command passes
        them to :func:`ridecharge.analysis.sweep.run_sweep` with :func:`sweep_options`.
    after : mapping of str to callable, optional
        The command's own options: ``{"--base-seed": add}`` calls
        ``add(parser)`` right after ``--base-seed`` is added, so that the
        help lists the options in the command's order. Valid keys:
        ``--seeds``, ``--base-seed``, ``--fleet``, ``--date``, ``--out``,
        ``--results``, ``--workers``, ``--retry-failed``, ``--confidence``,
        ``--set``, ``--quiet``.

    Returns
    -------
    argparse.ArgumentParser
        ``parser``.

    Raises
    ------
    ValueError
        If a key of ``after`` is not one of the valid ones.
    """
    after = dict(after or {})
    unknown = sorted(set(after) - set(_ANCHORS))
    if unknown:
        raise ValueError(f"after: unknown option(s) {unknown}; valid: {', '.join(_ANCHORS)}")

    def then(option: str) -> None:
        if option in after:
            after[option](parser)

    parser.add_argument("--seeds", type=int, default=seeds_default, metavar="N", help=seeds_help)
    then("--seeds")
    parser.add_argument("--base-seed", type=int, default=0, metavar="S",
                        help="entropy of the per-run seeds (default: 0)")
    then("--base-seed")
    if fleet:
        parser.add_argument("--fleet", type=int, default=100, metavar="N",
                            help="number of EVs (default: 100)")
        then("--fleet")
    if demand:
        parser.add_argument("--demand", default="builtin", metavar="SOURCE",
                            help="'builtin' (embedded synthetic day, default), a demand CSV or a "
                                 "TLC yellow-taxi .parquet file (needs --date; each trip kept with "
                                 "probability 1/8)")
        parser.add_argument("--date", metavar="YYYY-MM-DD",
                            help="day 0 of a TLC parquet demand (the paper: 2022-03-01)")
        then("--date")
    parser.add_argument("--out", default=out_default, metavar="DIR", help=out_help)
    then("--out")
    if results_help is not None:
        parser.add_argument("--results", metavar="DIR", help=results_help)
        then("--results")
    parser.add_argument("--workers", type=int, metavar="N",
                        help="worker processes (default: all CPUs)")
    then("--workers")
    if scheduler:
        parser.add_argument("--scheduler", metavar="ADDRESS",
                            help="run on Dask: a scheduler address (tcp://host:8786) or 'local' "
                                 "for a local Dask cluster (needs ridecharge[dask])")
        parser.add_argument("--retry-failed", action="store_true",
                            help="rerun the runs recorded as failed")
    if faults:
        parser.add_argument("--timeout", type=float, metavar="SECONDS",
                            help="wall-time limit of one run; a run past it is killed and "
                                 "retried (local pool; default: none)")
        parser.add_argument("--max-retries", type=int, default=2, metavar="N",
                            help="reruns of a run after a worker died or it timed out, "
                                 "before it is recorded as failed (default: 2)")
        if demand:
            parser.add_argument("--allow-empty", action="store_true",
                                help="accept a demand file with fewer than 5 requests in the "
                                     "window (else an error)")
    if scheduler:
        then("--retry-failed")
    if confidence_help is not None:
        parser.add_argument("--confidence", type=float, default=0.95, metavar="C",
                            help=confidence_help)
        then("--confidence")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        dest="overrides", help=set_help)
    then("--set")
    parser.add_argument("--quiet", action="store_true", help=quiet_help)
    then("--quiet")
    return parser


# --------------------------------------------------------------- validation
def check_at_least(option: str, value: float, low: float, rule: str) -> None:
    """Raise :class:`UsageError` if ``value < low``.

    Parameters
    ----------
    option : str
        Option name for the message, e.g. ``"--seeds"``.
    value, low : float
        The given value and its smallest valid value.
    rule : str
        The fix, e.g. ``"give at least 1 seed"``; the message reads
        ``"OPTION: VALUE is invalid: RULE"``.

    Raises
    ------
    UsageError
    """
    if value < low:
        raise UsageError(option, f"{value} is invalid: {rule}")


def check_sweep_options(args: argparse.Namespace, *,
                        fleet_rule: tuple[int, str] | None = None) -> None:
    """Check ``--seeds``, ``--base-seed``, ``--fleet``, ``--workers`` and ``--confidence``.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed options of :func:`add_sweep_options`. ``--confidence`` is
        checked if ``args`` has it.
    fleet_rule : (int, str), optional
        Smallest valid ``--fleet`` and the fix shown otherwise, e.g.
        ``(1, "give at least 1 EV")``; None: ``--fleet`` is not checked.

    Raises
    ------
    UsageError
        For the first invalid option, in the order above.
    """
    check_at_least("--seeds", args.seeds, 1, "give at least 1 seed")
    timeout = getattr(args, "timeout", None)
    if timeout is not None and not 0.0 < timeout < float("inf"):
        raise UsageError("--timeout", f"{timeout} is invalid: seconds > 0")
    if getattr(args, "max_retries", 0) < 0:
        raise UsageError("--max-retries", f"{args.max_retries} is invalid: give 0 or more")
    check_at_least("--base-seed", args.base_seed, 0, "seeds are >= 0")
    if fleet_rule is not None:
        check_at_least("--fleet", args.fleet, *fleet_rule)
    if args.workers is not None:
        check_at_least("--workers", args.workers, 1, "give at least 1 worker")
    confidence = getattr(args, "confidence", None)
    if confidence is not None and not 0.0 < confidence < 1.0:
        raise UsageError("--confidence", f"{confidence} is invalid: a level in (0, 1)")


def sweep_options(args: argparse.Namespace) -> dict[str, Any]:
    """Keyword arguments of :func:`ridecharge.analysis.sweep.run_sweep` from the ``faults`` options.

    Returns
    -------
    dict
        ``timeout``, ``max_retries`` and ``allow_empty`` as given (the
        run_sweep defaults for those the command does not have).
    """
    return {"timeout": getattr(args, "timeout", None),
            "max_retries": getattr(args, "max_retries", 2),
            "allow_empty": getattr(args, "allow_empty", False)}  # fmt: skip


def parse_overrides(items: Sequence[str]) -> dict[str, Any]:
    """Turn ``--set KEY=VALUE`` items into a dict of scenario overrides.

    Parameters
    ----------
    items : sequence of str
        ``"KEY=VALUE"`` strings; VALUE is parsed as JSON, else kept as text.

    Returns
    -------
    dict
        ``{KEY: value}``; a later item wins over an earlier one.

    Raises
    ------
    UsageError
        If an item has no ``=`` or an empty KEY (option ``--set``).

    Examples
    --------
    >>> parse_overrides(["end_minute=720", "weather=cloudy_am"])
    {'end_minute': 720, 'weather': 'cloudy_am'}
    """
    out: dict[str, Any] = {}
    for item in items:
        key, sep, text = item.partition("=")
        key = key.strip()
        if not sep or not key:
            raise UsageError("--set", f"{item!r} is not KEY=VALUE (e.g. end_minute=720)")
        try:
            out[key] = json.loads(text)
        except json.JSONDecodeError:
            out[key] = text
    return out


def resolve_demand(demand: str) -> str | None:
    """The ``--demand`` value as a path, or None for ``"builtin"``.

    Raises
    ------
    UsageError
        If ``demand`` is neither ``"builtin"`` nor an existing file.
    """
    path = None if demand == "builtin" else str(demand)
    if path is not None and not Path(path).is_file():
        raise UsageError("--demand", f"no such file {path!r}; pass 'builtin', a demand CSV "
                                     "or a TLC .parquet file")  # fmt: skip
    return path


def grid_error(error: Exception) -> UsageError:
    """The :class:`UsageError` for an error raised while building the run specs.

    An error that mentions ``demand_date`` is about ``--date``, one about
    the demand file (missing, unreadable, sampling options) about
    ``--demand``; any other is about a ``--set`` override.
    """
    text = str(error)
    if "demand_date" in text:
        option = "--date"
    elif isinstance(error, FileNotFoundError) or text.startswith(
            ("demand = ", "demand file", "sample_fraction", "sampling = ")):
        option = "--demand"
    else:
        option = "--set"
    return UsageError(option, text)


def output_folder(out: str | Path) -> Path:
    """``--out`` as a Path (not created).

    Raises
    ------
    UsageError
        If ``out`` exists and is not a folder.
    """
    path = Path(out)
    if path.exists() and not path.is_dir():
        raise UsageError("--out", f"{str(path)!r} is a file; give a folder")
    return path


def prepare_output(out: str | Path, results: str | Path | None) -> tuple[Path, Path]:
    """Check and create the output folder; return it and the results folder.

    Parameters
    ----------
    out : str or Path
        ``--out``.
    results : str or Path, optional
        ``--results``; default ``OUT/results``.

    Returns
    -------
    (Path, Path)
        The output folder (created) and the results folder.

    Raises
    ------
    UsageError
        See :func:`output_folder`.
    """
    out_dir = output_folder(out)
    results_dir = Path(results) if results else out_dir / "results"
    out_dir.mkdir(parents=True, exist_ok=True)
    return out_dir, results_dir


# ---------------------------------------------------------------- running
def run_command(name: str, body: Callable[[argparse.Namespace], int],
                args: argparse.Namespace) -> int:
    """Run ``body(args)``; print a :class:`UsageError` and return 2 instead of raising.

    Parameters
    ----------
    name : str
        Command name for the message: ``ridecharge NAME: error: OPTION: MESSAGE``.
    body : callable
        The command; returns its exit code.
    args : argparse.Namespace
        Parsed options.

    Returns
    -------
    int
        ``body(args)``, or 2 on a :class:`UsageError` or an
        :class:`ridecharge.analysis.sweep.SweepInputError` (a bad demand file, an
        unreachable or malformed ``--scheduler``), printed as one line.
    """
    try:
        return body(args)
    except (UsageError, SweepInputError) as error:
        # SweepInputError: a bad demand file or scheduler, found by run_sweep before any run.
        print(f"ridecharge {name}: error: {error}", file=sys.stderr)
        return 2


def run_main(argv: Sequence[str] | None, *,
             add_arguments: Callable[[argparse.ArgumentParser], argparse.ArgumentParser],
             command: Callable[[argparse.Namespace], int], prog: str, description: str) -> int:
    """Stand-alone entry point of a command: parse ``argv`` and run ``command``.

    Parameters
    ----------
    argv : sequence of str, optional
        Options (default ``sys.argv[1:]``).
    add_arguments : callable
        Adds the command's options to a parser and returns it.
    command : callable
        Runs the parsed options; returns the exit code.
    prog, description : str
        Of the :class:`argparse.ArgumentParser`.

    Returns
    -------
    int
        Exit code of ``command`` (argparse errors: 2; ``--help``: 0).
    """
    parser = add_arguments(argparse.ArgumentParser(prog=prog, description=description))
    try:
        args = parser.parse_args(argv)
    except SystemExit as exit_:
        return int(exit_.code) if isinstance(exit_.code, int) else 2
    return command(args)


# ----------------------------------------------------------------- outputs
def failed_run_ids(results_dir: str | Path, specs: Iterable[RunSpec]) -> set[str]:
    """The run ids of ``specs`` recorded as failed in ``results_dir``."""
    failures = load_failures(results_dir)
    return set(failures["run_id"]) & {s.run_id for s in specs}


def command_line(name: str, options: Iterable[str], overrides: Iterable[str] = ()) -> str:
    """The command that reproduces a run, for the notes of an output page.

    Parameters
    ----------
    name : str
        Command name, e.g. ``"table"``.
    options : iterable of str
        ``"--option value"`` strings.
    overrides : iterable of str
        The ``--set`` items, appended as ``--set ITEM``.

    Returns
    -------
    str
        ``"ridecharge NAME OPTIONS --set ITEM ..."``.
    """
    return " ".join([f"ridecharge {name}", *options, *(f"--set {item}" for item in overrides)])


def write_text_atomic(path: Path, text: str) -> Path:
    """Write UTF-8 text via a hidden temporary file, then :func:`os.replace`.

    A reader never sees a partial file.

    Returns
    -------
    Path
        ``path``.
    """
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, path)
    return path


def write_csv_atomic(path: Path, frame: pd.DataFrame) -> Path:
    """Write a table as CSV (no index, 6 significant digits) via :func:`write_text_atomic`.

    Returns
    -------
    Path
        ``path``.
    """
    return write_text_atomic(path, frame.to_csv(index=False, float_format="%.6g"))


def save_png(fig: Figure, path: str | Path, *, dpi: int = 110) -> Path:
    """Write a figure as PNG (atomically: a reader never sees a partial file).

    Parameters
    ----------
    fig : Figure
    path : str or Path
        Target file (its folder is created).
    dpi : int
        Resolution [dots per inch].

    Returns
    -------
    Path
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp.png")
    fig.savefig(tmp, format="png", dpi=dpi)
    tmp.replace(path)
    return path
