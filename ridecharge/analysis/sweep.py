"""Monte Carlo sweeps: a grid of runs, a crash-tolerant runner, a resumable results store.

A sweep is a list of frozen :class:`RunSpec` (case x weather x willingness x
fleet size x seed x any :class:`~ridecharge.scenario.Scenario` field), usually
built by :func:`make_grid`. :func:`run_sweep` runs the specs that have no
result yet and writes each finished run to a results folder::

    results_dir/
        runs/<run_id>.parquet      one row: the spec columns + the run's metrics
        series/<run_id>.parquet    the per-minute series (``keep_series=True``)
        failed/<run_id>.json       error, traceback and spec of a failed run
        index.parquet              a cache of runs/ (rebuildable, never the truth)
        corrupt/                   files found corrupt, moved aside

:func:`load_results` returns the rows as one :class:`pandas.DataFrame`.
The grid (:class:`RunSpec`, :func:`derive_seed`, :func:`make_grid`) is in
:mod:`ridecharge.analysis.sweep_grid` and re-exported here.
Storage (checksums, index, quarantine) is in :mod:`ridecharge.analysis.sweep_store`,
the pool and Dask backends with their fault handling and clean shutdown in
:mod:`ridecharge.analysis.sweep_workers`.

Design decisions
----------------
- **Identity and seeds.** ``run_id`` is a short SHA-256 of the canonical JSON
  of the run's coordinates (case, weather, willingness, fleet size, overrides,
  and for a demand file its path, date, sampling options and the **SHA-256 of
  its content**) and its seed, so the same run has the same id in every
  sweep, on every machine, and editing an input file in place gives new runs
  (the scenario is entirely in the coordinates; the PV profile of a sweep is
  a preset named by ``weather``). A worker refuses a demand file whose content
  no longer has the spec's hash. The seed of replicate ``r`` comes from
  ``np.random.SeedSequence(base_seed, spawn_key=(r,))`` -- never from a
  worker's identity or the order runs finish in -- so the numbers of a run do
  not depend on the worker count or the backend. By default the seed does not
  depend on the configuration (*common random numbers*: replicate ``r`` of
  every case sees the same initial SOC, bids and gates, which sharpens
  comparisons between cases, as in the paper where all cases share 100
  seeds); ``common_random_numbers=False`` mixes a hash of the configuration
  into the spawn key instead.
- **Willingness** only matters in case 2 (ride-sharing); :func:`make_grid`
  records the other cases with willingness 0 so each is run once.
- **Inputs checked once.** Before any run starts, each distinct demand file
  is read and checked as ``ridecharge run`` does (:func:`check_inputs`); a
  bad file raises :class:`SweepInputError` with the single run's message
  instead of failing every run in the workers.
- **Integrity.** Every file is written to a hidden temporary file in the
  same folder and moved into place with :func:`os.replace`; the run row is
  written last (its presence means the run is complete). Every stored result
  carries a SHA-256 verified on load; a file that fails (truncated, edited,
  a disk error) is reported, moved to ``corrupt/`` and run again.
- **Faults.** A run that raises is recorded as failed at once. Infrastructure
  faults (the worker died, the run passed ``timeout``, Dask lost a worker)
  are retried up to ``max_retries`` times; losing the Dask scheduler ends the
  sweep with :class:`SchedulerError` without recording failures.
  :class:`SweepReport` counts finished, failed, failed-before and retried
  runs apart and says how to rerun failures.
- **Local backend.** A :class:`concurrent.futures.ProcessPoolExecutor` with
  long-lived workers from a ``forkserver`` context (``spawn`` where there is
  none) that preloads the run function's module, so starting or rebuilding
  the pool costs a fork, not a fresh interpreter with numpy, pandas and cvxpy.
  We do not use ``max_tasks_per_child=1``: on Python 3.11-3.13 it can
  deadlock the pool (CPython gh-115634), and a fresh interpreter per run would
  cost more than the run. Instead at most ``2 * workers`` runs are in flight
  (so workers never wait while this process writes a result); if a worker
  dies (segfault, ``os._exit``, out of memory) the pool breaks and the runs
  that were in flight are re-run one at a time in a fresh one-worker pool.
  Runs already written are never touched. Workers die with the main process
  (SIGTERM, SIGINT or SIGKILL leave no orphan; see
  :mod:`ridecharge.analysis.sweep_workers`).
- **Dask backend** (optional extra ``ridecharge[dask]``): ``scheduler`` is the
  address of a running ``dask.distributed`` scheduler, or ``"local"`` for a
  :class:`distributed.LocalCluster` of ``workers`` single-threaded processes.
  Dask schedules, retries on lost workers and reports ``KilledWorker``; the
  results travel back to this process, which alone writes the results folder
  (the workers need no shared file system). An unreachable or malformed
  address is a one-line :class:`SchedulerError` within ``connect_timeout``.
- One sweep at a time per results folder.
"""

from __future__ import annotations

import contextlib
import functools
import math
import os
import pickle
import sys
import time
import traceback
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import pandas as pd

from ridecharge.analysis import sweep_store as _store
from ridecharge.analysis import sweep_workers as _workers

# The grid (runs, seeds, ids) is its own module; its public names are re-exported here.
from ridecharge.analysis.sweep_grid import (
    SPEC_COLUMNS,
    RunSpec,
    _canonical_json,
    check_n_seeds,
    derive_seed,
    file_sha256,
    make_grid,
)
from ridecharge.analysis.sweep_store import CorruptResultWarning, load_failures
from ridecharge.analysis.sweep_workers import SchedulerError, SweepInputError, SweepInterrupted

__all__ = [
    "SPEC_COLUMNS",
    "CorruptResultWarning",
    "RunSpec",
    "SchedulerError",
    "SweepInputError",
    "SweepInterrupted",
    "SweepReport",
    "check_inputs",
    "check_n_seeds",
    "derive_seed",
    "file_sha256",
    "flat_summary",
    "load_failures",
    "load_results",
    "load_spec_demand",
    "make_grid",
    "run_sweep",
    "simulate_run",
]


RunFunction = Callable[["RunSpec"], Any]


# --------------------------------------------------------------------- run function
def flat_summary(summary: Mapping[str, Any]) -> dict[str, Any]:
    """A run's summary as one flat row of scalars, the way sweeps store it.

    Parameters
    ----------
    summary : mapping
        :meth:`ridecharge.simulation.SimulationResult.summary`.

    Returns
    -------
    dict
        Nested mappings become ``<name>_<key>`` columns (``pl_by_station``
        becomes ``pl_station_<label>``); ``None`` becomes nan.
    """
    out: dict[str, Any] = {}
    for key, value in summary.items():
        if isinstance(value, Mapping):
            prefix = "pl_station" if key == "pl_by_station" else key
            for sub, v in value.items():
                out[f"{prefix}_{sub}"] = v
        else:
            out[key] = value
    return {k: (math.nan if v is None else v) for k, v in out.items()}


def simulate_run(spec: RunSpec, *, keep_series: bool = False) -> tuple[dict[str, Any], Any]:
    """Default run function: simulate ``spec`` and summarize it.

    Parameters
    ----------
    spec : RunSpec
        The run.
    keep_series : bool
        Also return the per-minute series.

    Returns
    -------
    metrics : dict
        :meth:`ridecharge.simulation.SimulationResult.summary` flattened (the
        per-station PL as ``pl_station_<label>``; ``None`` as nan).
    series : DataFrame or None
        The per-minute series when ``keep_series``.

    Raises
    ------
    gnep.exceptions.InvalidInputError
        If the demand file changed since the spec was made (its content
        hash differs) or cannot be used.
    """
    from ridecharge.simulation import simulate

    scenario = spec.scenario()
    demand = None
    if spec.demand is not None:
        demand, _ = load_spec_demand(spec, scenario)
    result = simulate(scenario, demand=demand)
    return flat_summary(result.summary()), (result.series if keep_series else None)


def load_spec_demand(spec: RunSpec, scenario: Any = None) -> tuple[Any, dict[str, Any]]:
    """The demand of a spec, read as ``ridecharge run`` reads it.

    Raises
    ------
    gnep.exceptions.InvalidInputError
        If the file's content no longer has the spec's hash, or it cannot be
        read as demand.
    FileNotFoundError
        If the file is gone.
    """
    from gnep.exceptions import InvalidInputError

    assert spec.demand is not None
    scenario = spec.scenario() if scenario is None else scenario
    current = file_sha256(spec.demand)
    if current is None:
        raise FileNotFoundError(f"demand file {spec.demand!r} is gone.")
    if spec.demand_sha256 is not None and current != spec.demand_sha256:
        raise InvalidInputError(
            f"demand file {spec.demand!r} changed since the sweep was planned (content hash "
            f"{current[:12]}, expected {spec.demand_sha256[:12]}); rerun the command to plan "
            "the runs of the new content.")
    sample_seed = scenario.demand_seed if scenario.demand_seed is not None else scenario.seed
    start, end = scenario.demand_window
    return _load_demand(spec.demand, current, spec.demand_date, start, end, sample_seed,
                        scenario.n_areas, spec.sample_fraction, spec.sampling)  # fmt: skip


@functools.lru_cache(maxsize=4)
def _load_demand(path: str, sha256: str, date: str | None, start: int, end: int,
                 sample_seed: int, n_areas: int, sample_fraction: float | None,
                 sampling: str | None) -> tuple[Any, dict[str, Any]]:
    """Read a demand file once per worker process and content (runs of a sweep share it)."""
    from ridecharge.inputs import load_demand_file

    return load_demand_file(path, start_minute=start, end_minute=end, n_areas=n_areas,
                            date=date, seed=sample_seed, sample_fraction=sample_fraction,
                            sampling=sampling)  # fmt: skip


def check_inputs(specs: Iterable[RunSpec], *, allow_empty: bool = False) -> None:
    """Check each distinct demand file once, with its run's scenario, before a sweep.

    The demand is read and checked exactly as ``ridecharge run`` does
    (:func:`ridecharge.inputs.load_demand_file`,
    :func:`ridecharge.inputs.check_demand`), so a bad file fails here with the
    single run's message instead of failing every run in the workers.

    Raises
    ------
    SweepInputError
        Naming ``--demand`` (a bad demand file) or ``--set`` (a bad scenario
        override).
    """
    from gnep.exceptions import InvalidInputError
    from ridecharge.inputs import check_demand

    seen: set[str] = set()
    for spec in specs:
        key = _canonical_json(spec.config())
        if key in seen:
            continue
        seen.add(key)
        if spec.demand is None:
            continue  # a custom run function may read overrides that are not scenario fields
        try:
            scenario = spec.scenario()
        except InvalidInputError as error:
            raise SweepInputError("--set", str(error)) from None
        try:
            demand, info = load_spec_demand(spec, scenario)
            check_demand(demand, scenario.start_minute, scenario.end_minute,
                         allow_empty=allow_empty, source=repr(spec.demand),
                         drops=info.get("drops"))  # fmt: skip
        except (InvalidInputError, OSError) as error:
            raise SweepInputError("--demand", str(error)) from None


# -------------------------------------------------------------------------- storage
_paths = _store.paths
_atomic_write = _store.atomic_write
_Outcome = _workers.Outcome
_execute = _workers.execute


def _write_outcome(results_dir: Path, spec: RunSpec, outcome: _Outcome) -> dict[str, Any] | None:
    """Store one outcome; return the index entry of a finished run (None for a failure)."""
    runs, series_dir, failed = _paths(results_dir)
    if outcome.ok:
        assert outcome.metrics is not None
        row = spec.to_row()
        for key, value in outcome.metrics.items():
            if key not in row:
                row[str(key)] = _store.scalar(str(key), value)
        row["elapsed_s"] = float(outcome.elapsed_s)
        series_path = None
        if outcome.series is not None:
            series_path = series_dir / f"{spec.run_id}.parquet"
            _store.write_series(series_path, pd.DataFrame(outcome.series))
        # The run row last: its presence means the run is complete.
        run_path = runs / f"{spec.run_id}.parquet"
        _store.write_run(run_path, row)
        with contextlib.suppress(FileNotFoundError):
            (failed / f"{spec.run_id}.json").unlink()
        return _store.index_entry(run_path, row, series_path)
    record = {
        "run_id": spec.run_id,
        "spec": {**spec.identity(), "replicate": spec.replicate},
        "kind": outcome.kind,
        "error": outcome.error,
        "traceback": outcome.traceback,
        "elapsed_s": None if math.isnan(outcome.elapsed_s) else outcome.elapsed_s,
        "time_utc": datetime.now(UTC).isoformat(timespec="seconds"),
    }
    text = _store.failure_record(record)
    _atomic_write(failed / f"{spec.run_id}.json", lambda p: p.write_text(text, encoding="utf-8"))
    return None


def load_results(results_dir: str | Path, *, run_ids: Iterable[str] | None = None) -> pd.DataFrame:
    """All finished runs of a results folder as one DataFrame, checksums verified.

    Reads ``index.parquet`` for the runs whose files it still describes and
    the run files for the others (the files are the truth; the index is a
    cache). A corrupt run file is left out with a
    :class:`~ridecharge.analysis.sweep_store.CorruptResultWarning`; a sweep over the
    folder moves it aside and runs it again.

    Parameters
    ----------
    results_dir : str or Path
        Folder written by :func:`run_sweep`.
    run_ids : iterable of str, optional
        Keep only these runs (e.g. ``[s.run_id for s in specs]``).

    Returns
    -------
    DataFrame
        One row per run: :data:`SPEC_COLUMNS`, the metrics, ``elapsed_s``
        [s]; sorted by ``run_id``.

    Raises
    ------
    FileNotFoundError
        If ``results_dir`` does not exist.
    """
    return _store.load_results(results_dir, run_ids=run_ids, spec_columns=SPEC_COLUMNS)


# --------------------------------------------------------------------------- runner
@dataclass(frozen=True)
class SweepReport:
    """What :func:`run_sweep` did.

    Attributes
    ----------
    results_dir : Path
        The results folder.
    total : int
        Distinct runs in the sweep.
    skipped : int
        Runs already finished before (not counting failed runs).
    completed : int
        Runs finished by this call.
    failed : int
        Runs recorded as failed by this call.
    failed_ids : tuple of str
        Their run ids (details in ``failed/<run_id>.json``).
    elapsed_s : float
        Wall time [s].
    backend : str
        ``"process-pool"``, ``"dask"`` or ``"none"`` (nothing to run).
    skipped_failed : int
        Runs recorded as failed by an earlier call and not rerun (no
        ``retry_failed``).
    retried : int
        Runs executed again after an infrastructure fault (worker died,
        timeout) in this call.
    corrupt : tuple of str
        Corrupt files found (and moved to ``corrupt/``), one line each;
        their runs were run again.
    """

    results_dir: Path
    total: int
    skipped: int
    completed: int
    failed: int
    failed_ids: tuple[str, ...]
    elapsed_s: float
    backend: str
    skipped_failed: int = 0
    retried: int = 0
    corrupt: tuple[str, ...] = ()

    @property
    def ok(self) -> bool:
        """True if no run failed in this call and none is left failed from before."""
        return self.failed == 0 and self.skipped_failed == 0

    def summary(self) -> str:
        """One line for the console: finished / failed / retried and how to rerun failures."""
        text = (f"sweep: {self.completed} runs finished, {self.failed} failed, "
                f"{self.retried} retried after an infrastructure fault, {self.skipped} "
                f"already finished")
        if self.skipped_failed:
            text += f", {self.skipped_failed} failed before and not rerun"
        if self.corrupt:
            text += f", {len(self.corrupt)} corrupt files moved aside and rerun"
        text += f" ({self.elapsed_s:.1f} s)."
        if self.failed or self.skipped_failed:
            text += (f" Rerun the failed runs with --retry-failed (retry_failed=True); errors "
                     f"in {self.results_dir / 'failed'}.")
        return text


def run_sweep(
    specs: Iterable[RunSpec],
    results_dir: str | Path,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    retry_failed: bool = False,
    progress: bool = True,
    run_fn: RunFunction | None = None,
    keep_series: bool = False,
    mp_context: str | None = None,
    timeout: float | None = None,
    max_retries: int = 2,
    validate: bool = True,
    allow_empty: bool = False,
    connect_timeout: float = 5.0,
) -> SweepReport:
    """Run the specs that have no result yet and store each one as it finishes.

    Parameters
    ----------
    specs : iterable of RunSpec
        The sweep (duplicates by ``run_id`` are run once).
    results_dir : str or Path
        Results folder (created); see the module docstring for its layout.
    workers : int, optional
        Worker processes (default ``os.cpu_count()``).
    scheduler : str, optional
        ``None``: local process pool. ``"local"``: a Dask ``LocalCluster``
        with ``workers`` processes. Otherwise the address of a Dask scheduler
        (``"tcp://host:8786"``). Dask is the optional extra
        ``ridecharge[dask]``.
    retry_failed : bool
        Also rerun the runs recorded in ``failed/`` (default: skip them).
    progress : bool
        Show a tqdm progress bar (on stderr).
    run_fn : callable, optional
        ``run_fn(spec) -> metrics`` or ``-> (metrics, series or None)`` with
        ``metrics`` a mapping of scalars; must be picklable (a module-level
        function). Default :func:`simulate_run`.
    keep_series : bool
        With the default ``run_fn``, also store each run's per-minute series.
    mp_context : {"forkserver", "spawn", "fork"}, optional
        Start method of the local pool (default ``"forkserver"`` where
        available, else ``"spawn"``).
    timeout : float, optional
        Wall-time limit of one run [s]; a run past it is killed and counts
        as an infrastructure fault. None: no limit. Local pool only (with a
        ``scheduler`` it is a :class:`SweepInputError`).
    max_retries : int, default 2
        Extra executions of a run after infrastructure faults (worker died,
        timeout, Dask worker lost) before it is recorded as failed.
    validate : bool, default True
        Check every configuration's scenario and demand once before
        starting (:func:`check_inputs`).
    allow_empty : bool, default False
        Accept a demand file with fewer than
        :data:`ridecharge.inputs.MIN_REQUESTS` requests in the window.
    connect_timeout : float, default 5
        Seconds to wait for a Dask scheduler at ``scheduler`` [s].

    Returns
    -------
    SweepReport

    Raises
    ------
    ValueError
        On a bad ``workers``, ``scheduler``, ``mp_context``, ``timeout`` or
        ``max_retries``.
    SweepInputError
        (a ``ValueError``) if a demand file or a scenario override is
        invalid (found before any run starts; ``option`` names it).
    SchedulerError
        (a ``SweepInputError``) if the Dask scheduler is malformed,
        unreachable or lost during the sweep.
    SweepInterrupted
        (a ``KeyboardInterrupt``) on SIGTERM; the workers are killed, the
        finished runs are kept.
    TypeError
        If ``run_fn`` cannot be pickled.
    RuntimeError
        If the local pool's workers die on start-up or cannot load ``run_fn``
        (the message gives the fix, e.g. the ``__main__`` guard).
    ImportError
        If ``scheduler`` is given and Dask distributed is not installed.

    Notes
    -----
    A run that raises is written to ``failed/<run_id>.json`` with its error
    and traceback; the sweep goes on. Interrupting the sweep (Ctrl-C,
    SIGTERM, kill) keeps every run written so far and leaves no worker
    behind; calling it again resumes.

    Examples
    --------
    >>> specs = make_grid(["bau", "case1"], seeds=10)            # doctest: +SKIP
    >>> report = run_sweep(specs, "runs/demo", workers=2)        # doctest: +SKIP
    >>> load_results("runs/demo").groupby("case")["qos"].mean()  # doctest: +SKIP
    """
    start = time.perf_counter()
    results_dir = Path(results_dir)
    unique: dict[str, RunSpec] = {}
    for spec in specs:
        if not isinstance(spec, RunSpec):
            raise TypeError(f"specs must hold RunSpec objects, got {type(spec).__name__}.")
        unique.setdefault(spec.run_id, spec)
    if workers is None:
        workers = os.cpu_count() or 1
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ValueError(f"workers = {workers!r} is invalid: expected an integer >= 1.")
    if scheduler is not None and (not isinstance(scheduler, str) or not scheduler.strip()):
        raise ValueError(f"scheduler = {scheduler!r} is invalid: give 'local' or an address "
                         "like 'tcp://127.0.0.1:8786' (or None for the process pool).")
    if timeout is not None and not (isinstance(timeout, int | float) and timeout > 0
                                    and math.isfinite(timeout)):
        raise ValueError(f"timeout = {timeout!r} is invalid: seconds > 0, or None.")
    if timeout is not None and scheduler is not None:
        raise SweepInputError("--timeout", "a per-run timeout needs the local process pool; "
                                           "leave out --scheduler or --timeout")
    if isinstance(max_retries, bool) or not isinstance(max_retries, int) or max_retries < 0:
        raise ValueError(f"max_retries = {max_retries!r} is invalid: an integer >= 0.")
    if run_fn is None:
        run_fn = _SeriesRun() if keep_series else simulate_run
    try:
        pickle.dumps(run_fn)
    except Exception as exc:
        raise TypeError(
            f"run_fn = {run_fn!r} cannot be pickled ({exc}); worker processes need a "
            "module-level function (not a lambda or a nested function)."
        ) from exc
    ctx = _workers.mp_context(mp_context, run_fn) if scheduler is None else None
    for folder in _paths(results_dir):
        folder.mkdir(parents=True, exist_ok=True)
    _store.remove_stale_tmp(results_dir)
    found = _store.scan(results_dir, quarantine=True)
    for line in found.problems:
        print(f"sweep: corrupt result: {line}", file=sys.stderr)
    done = set(found.rows)
    failed_before = set(found.failures) - done
    skip = done | (set() if retry_failed else failed_before)
    todo = [s for rid, s in unique.items() if rid not in skip]
    if validate and todo:
        check_inputs(todo, allow_empty=allow_empty)
    entries = dict(found.entries)
    new_failures: list[str] = []

    from tqdm.auto import tqdm

    bar = tqdm(total=len(unique), initial=len(unique) - len(todo), unit="run",
               disable=not progress or not todo, file=sys.stderr, desc="sweep")  # fmt: skip

    def handle(spec: RunSpec, outcome: _Outcome) -> None:
        try:
            entry = _write_outcome(results_dir, spec, outcome)
        except (TypeError, ValueError, OSError) as exc:
            # A result that cannot be stored (non-scalar metric, ...) is a failure too.
            outcome = _Outcome(spec.run_id, False, error=f"storing the result failed: {exc}",
                               traceback=traceback.format_exc(), kind="store")  # fmt: skip
            entry = _write_outcome(results_dir, spec, outcome)
        if entry is not None:
            entries[spec.run_id] = entry
        if not outcome.ok:
            new_failures.append(spec.run_id)
            bar.set_postfix(failed=len(new_failures))
        bar.update(1)

    backend = "none"
    tally = _workers.Tally()
    try:
        with _workers.sigterm_interrupts():
            if todo and scheduler is None:
                backend = "process-pool"
                _workers.run_pool(todo, run_fn, workers, ctx, handle, timeout=timeout,
                                  max_retries=max_retries, tally=tally)  # fmt: skip
            elif todo:
                backend = "dask"
                assert scheduler is not None
                _workers.run_dask(todo, run_fn, workers, scheduler.strip(), handle,
                                  max_retries=max_retries,
                                  connect_timeout=connect_timeout)  # fmt: skip
    finally:
        bar.close()
        if todo or found.problems or not (results_dir / "index.parquet").is_file():
            _store.write_index(results_dir, entries.values())
    n_failed = len(new_failures)
    skipped_failed = len(failed_before & set(unique)) if not retry_failed else 0
    report = SweepReport(
        results_dir=results_dir, total=len(unique),
        skipped=len(done & set(unique)), completed=len(todo) - n_failed, failed=n_failed,
        failed_ids=tuple(new_failures), elapsed_s=time.perf_counter() - start, backend=backend,
        skipped_failed=skipped_failed, retried=len(tally.retried),
        corrupt=tuple(found.problems),
    )  # fmt: skip
    if skipped_failed and progress:
        print(f"sweep: {skipped_failed} runs failed in an earlier sweep and were not rerun; "
              "rerun them with --retry-failed (retry_failed=True).", file=sys.stderr)
    return report


class _SeriesRun:
    """Picklable ``simulate_run(spec, keep_series=True)``."""

    def __call__(self, spec: RunSpec) -> tuple[dict[str, Any], Any]:
        return simulate_run(spec, keep_series=True)
