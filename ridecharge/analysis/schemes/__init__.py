"""Best-response schemes compared slot by slot: does Algorithm 1 reach a Nash equilibrium?

The paper solves, at every minute, the three-player game RSP / EVs / PUC by
Gauss–Seidel best responses (Algorithm 1) and claims a Nash equilibrium at
every slot. This module checks that claim on our runs and compares the
schemes :func:`ridecharge.slot.solve_slot` offers (:data:`SCHEMES`):

1. **Per slot, identical instances** (:class:`SlotComparisonRun`,
   :func:`summarize_slots`): a day is simulated with the paper's scheme; every
   :class:`~ridecharge.slot.SlotInstance` is collected through
   ``simulate(on_slot=...)`` and re-solved by each scheme. Tabulated per
   scheme: sweeps, converged / cycled / maxiter shares, the Nikaido–Isoda gap
   of the dispatched point (quantiles), whether that point is certified
   (gap and violation ``<= 1e-8 * scale``), Fukushima's merit on a seeded
   sample of slots (:attr:`SlotComparisonRun.merit_slots` per run: the merit
   is one QP, about 12 ms a slot), and whether the scheme dispatches the same
   assignment as the paper's.
2. **Whole day** (:func:`day_grid`, :func:`summarize_days`): sweeps with each
   scheme set through the scenario fields ``slot_method``,
   ``slot_proximal``, ``slot_damping``; QoS and PL as mean with Student-t
   intervals over seeds, plus the paired difference to the paper's scheme
   (common random numbers: replicate ``r`` has the same seed in every
   scheme).
3. **The claim** (:func:`paper_claim`): in how many slots the point the
   paper's scheme dispatches is an equilibrium, and where it is not.
4. **Off the paper's data** (:func:`stress_instances`): random slots whose
   loss targets ``L_s`` take both signs. A negative ``L_s`` makes the PUC
   deter the EV assigned at its station; the RSP moves it elsewhere, the
   canonical PUC response (0 on unassigned pairs, SPEC) drops the deterrent,
   and the RSP moves back: Algorithm 1 cycles and dispatches a point that is
   not an equilibrium. Equilibria exist all the same: the PUC may keep a
   negative incentive on a pair it does not want assigned, at no cost to
   itself (its minimisers are not unique), and the proximal scheme, which
   leaves incentives on unassigned pairs where they were, finds such
   "threat" equilibria.

Undamped Jacobi on this game is two Gauss–Seidel runs interleaved, so a
Jacobi 2-cycle can be an artefact rather than a sign that no equilibrium
exists: :mod:`ridecharge.analysis.schemes.interleaving` states the identity
and :func:`interleaving_check` tests it.

Outputs of :func:`schemes_command` (``ridecharge schemes``): ``schemes.md``
(the findings, with the command), ``schemes.csv`` (per-slot summary),
``days.csv`` (whole-day QoS/PL), ``slots.csv`` (one row per slot and
scheme), ``stress.csv`` and the histograms ``nit_hist.png`` and
``gap_hist.png``.

Modules
-------
- :mod:`~ridecharge.analysis.schemes.definitions`: :class:`Scheme`,
  :data:`SCHEMES`, :data:`REFERENCE`, :data:`DAY_CONFIGS`;
- :mod:`~ridecharge.analysis.schemes.interleaving`: Jacobi versus
  Gauss–Seidel (:func:`interleaving_check`, :func:`crossed_start`);
- :mod:`~ridecharge.analysis.schemes.runs`: slot instances collected and
  re-solved (:class:`SlotComparisonRun`, :func:`compare_instance`, the stress
  set, the sweep grids);
- :mod:`~ridecharge.analysis.schemes.statistics`: :func:`summarize_slots`,
  :func:`paper_claim`, :func:`summarize_days`;
- :mod:`~ridecharge.analysis.schemes.plots`: :func:`plot_histograms`;
- :mod:`~ridecharge.analysis.schemes.findings`: :func:`to_markdown`,
  :func:`claim_sentence`;
- this module: the command (:func:`schemes_command`), and every public name
  of the others, importable from here.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence

from ridecharge.analysis.commands import (
    UsageError,
    add_sweep_options,
    check_at_least,
    command_line,
    failed_run_ids,
    output_folder,
    parse_overrides,
    run_command,
    run_main,
    sweep_options,
    write_csv_atomic,
    write_text_atomic,
)
from ridecharge.analysis.schemes.definitions import DAY_CONFIGS, REFERENCE, SCHEMES, Scheme
from ridecharge.analysis.schemes.findings import claim_sentence, to_markdown
from ridecharge.analysis.schemes.interleaving import (
    CYCLE_KINDS,
    InterleavingCheck,
    crossed_start,
    interleaving_check,
)
from ridecharge.analysis.schemes.plots import plot_histograms
from ridecharge.analysis.schemes.runs import (
    SlotComparisonRun,
    compare_instance,
    compare_stress,
    comparison_grid,
    day_grid,
    load_slot_rows,
    stress_instances,
)
from ridecharge.analysis.schemes.statistics import paper_claim, summarize_days, summarize_slots
from ridecharge.analysis.sweep import load_results, run_sweep

__all__ = [
    "CYCLE_KINDS",
    "DAY_CONFIGS",
    "REFERENCE",
    "SCHEMES",
    "InterleavingCheck",
    "Scheme",
    "SlotComparisonRun",
    "add_schemes_arguments",
    "claim_sentence",
    "compare_instance",
    "compare_stress",
    "comparison_grid",
    "crossed_start",
    "day_grid",
    "interleaving_check",
    "load_slot_rows",
    "main_schemes",
    "paper_claim",
    "plot_histograms",
    "schemes_command",
    "stress_instances",
    "summarize_days",
    "summarize_slots",
    "to_markdown",
]


def add_schemes_arguments(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """Add the options of ``ridecharge schemes`` to ``parser`` and return it.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        Usually ``subparsers.add_parser("schemes", ...)``; then set
        ``parser.set_defaults(handler=schemes_command)``.

    Returns
    -------
    argparse.ArgumentParser
    """
    def own(parser: argparse.ArgumentParser) -> None:
        parser.add_argument("--merit-slots", type=int, default=40, metavar="K",
                            help="slots per day run whose dispatched points also get the merit "
                                 "(a QP each, about 12 ms; default: 40)")
        parser.add_argument("--stress", type=int, default=200, metavar="N",
                            help="random stress slots with L_s of both signs (0: none; "
                                 "default: 200)")
        parser.add_argument("--maxiter", type=int, default=50, metavar="N",
                            help="sweeps per slot when re-solving the collected slots (the "
                                 "simulations use the scenario's slot_maxiter; default: 50)")

    return add_sweep_options(
        parser, seeds_default=5,
        seeds_help="seeds per day configuration (and scheme, for the whole-day sweep) "
                   "(default: 5)",
        out_default="runs/schemes",
        out_help="folder of schemes.md, the CSV files, the PNG histograms and the sweeps' "
                 "results folders (default: runs/schemes)",
        fleet=False, demand=False, results_help=None, scheduler=False, confidence_help=None,
        faults=True,
        set_help="scenario override for every run, VALUE parsed as JSON "
                 "(e.g. --set end_minute=720); repeatable",
        quiet_help="no progress bars", after={"--workers": own})  # fmt: skip


def schemes_command(args: argparse.Namespace) -> int:
    """Run the scheme comparison and write ``schemes.md`` with its tables and figures.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed options of :func:`add_schemes_arguments`.

    Returns
    -------
    int
        0 if every run finished, 1 if some failed (the pages are written from
        the finished ones), 2 on bad input (a one-line message on stderr).
    """
    return run_command("schemes", _schemes_command, args)


def _schemes_command(args: argparse.Namespace) -> int:
    from gnep.exceptions import InvalidInputError

    for option, value, low in (("--seeds", args.seeds, 1), ("--base-seed", args.base_seed, 0),
                               ("--merit-slots", args.merit_slots, 0), ("--stress", args.stress, 0),
                               ("--maxiter", args.maxiter, 1)):  # fmt: skip
        check_at_least(option, value, low, f"give at least {low}")
    if args.workers is not None:
        check_at_least("--workers", args.workers, 1, "give at least 1 worker")
    overrides = parse_overrides(args.overrides)
    try:
        slot_specs = comparison_grid(args.seeds, base_seed=args.base_seed, fixed=overrides)
        day_specs = day_grid(args.seeds, base_seed=args.base_seed, fixed=overrides)
    except (InvalidInputError, ValueError) as error:
        raise UsageError("--set", str(error)) from error
    out = output_folder(args.out)
    out.mkdir(parents=True, exist_ok=True)
    progress = not args.quiet
    run_fn = SlotComparisonRun(SCHEMES, merit_slots=args.merit_slots, maxiter=args.maxiter)
    failed = 0
    # the per-slot rows depend on the comparison's settings, not only on the run's scenario
    slot_dir, day_dir = out / "slots-results" / run_fn.key(), out / "days-results"
    for label, specs, folder, fn in (("per-slot comparison", slot_specs, slot_dir, run_fn),
                                     ("whole-day sweep", day_specs, day_dir, None)):
        report = run_sweep(specs, folder, workers=args.workers, progress=progress, run_fn=fn,
                           **sweep_options(args))
        failed += len(failed_run_ids(folder, specs))
        print(f"{label} ({folder}): ran {report.completed}, skipped {report.skipped}, "
              f"failed {report.failed} in {report.elapsed_s:.1f} s", file=sys.stderr)
    rows = load_slot_rows(slot_dir, slot_specs)
    if rows.empty:
        print("ridecharge schemes: no slot was compared (every run failed or the window has "
              "no slot with incentives)", file=sys.stderr)  # fmt: skip
        return 1
    slot_table = summarize_slots(rows)
    claim = paper_claim(rows)
    day_results = load_results(day_dir, run_ids=[s.run_id for s in day_specs])
    day_table = summarize_days(day_results) if len(day_results) else None
    slot_meta = load_results(slot_dir, run_ids=[s.run_id for s in slot_specs])
    stress_table = stress_claim = stress = None
    interleaving: dict[str, int] = {}
    if args.stress:
        stress = compare_stress(stress_instances(args.stress, args.base_seed),
                                maxiter=args.maxiter)  # fmt: skip
        write_csv_atomic(out / "stress.csv", stress)
        stress_table = summarize_slots(stress, by=("scheme",))
        stress_claim = paper_claim(stress)
        plain = stress[stress["scheme"] == "jacobi"]
        for kind in CYCLE_KINDS:
            interleaving[f"spec {kind}"] = int((plain["cycle_kind"] == kind).sum())
            interleaving[f"crossed {kind}"] = int((plain["crossed_kind"] == kind).sum())
    command = command_line("schemes", [
        f"--seeds {args.seeds}", f"--base-seed {args.base_seed}",
        f"--merit-slots {args.merit_slots}", f"--stress {args.stress}",
        f"--maxiter {args.maxiter}"], args.overrides)  # fmt: skip
    reproduced = int(slot_meta["reference_reproduced"].sum()) if len(slot_meta) else 0
    compared = int(slot_meta["slots_compared"].sum()) if len(slot_meta) else 0
    notes = [
        f"Command: `{command}`.",
        "Days: " + "; ".join(c.label for c in DAY_CONFIGS) + f"; {args.seeds} seeds each "
        "(replicates of `ridecharge.analysis.sweep.derive_seed`), the embedded synthetic demand day, "
        "paper parameters otherwise; scenario overrides: "
        + (json.dumps(overrides) if overrides else "none") + ".",
        "Schemes: " + "; ".join(f"{s.name} (method {s.method}, proximal {s.proximal:g}, "
                                f"damping {s.damping:g})" for s in SCHEMES)
        + f"; at most {args.maxiter} sweeps per slot.",
        f"Merit: {args.merit_slots} slots per day run, drawn with the run's seed "
        "(`numpy.random.default_rng(seed)`).",
        f"Sanity check: re-solving with Gauss–Seidel reproduced the simulation's own "
        f"assignment and status in {reproduced} of {compared} slots.",
    ]
    if failed:
        notes.append(f"{failed} runs failed and are left out (see the results folders' "
                     "failed/ directories).")  # fmt: skip
    plot_histograms(rows, out, stress=stress)
    write_csv_atomic(out / "slots.csv", rows)
    write_csv_atomic(out / "schemes.csv", slot_table)
    if day_table is not None:
        write_csv_atomic(out / "days.csv", day_table)
    md = write_text_atomic(out / "schemes.md", to_markdown(
        slot_table, claim, day_table, stress_table, stress_claim, interleaving=interleaving,
        notes=notes))  # fmt: skip
    print(f"wrote {md}", file=sys.stderr)
    return 1 if failed else 0


def main_schemes(argv: Sequence[str] | None = None) -> int:
    """Stand-alone entry point: ``python -m ridecharge.analysis.schemes [options]``.

    Parameters
    ----------
    argv : sequence of str, optional
        Options (default ``sys.argv[1:]``).

    Returns
    -------
    int
        Exit code of :func:`schemes_command` (argparse errors: 2).
    """
    return run_main(argv, add_arguments=add_schemes_arguments, command=schemes_command,
                    prog="ridecharge schemes",
                    description="Compare best-response schemes slot by slot and over whole "
                                "days.")

