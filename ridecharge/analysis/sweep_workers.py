"""Where the runs of a sweep execute: a local process pool or Dask, with fault handling.

Faults are sorted into two kinds:

- **A run's own failure** (its function raised, its result cannot be sent
  back or stored) is recorded in ``failed/`` at once: running it again gives
  the same error.
- **Infrastructure faults** (the worker process died, the run exceeded its
  timeout, Dask lost the worker) say nothing certain about the run, so it is
  run again, alone in a fresh worker, up to ``max_retries`` times before it
  is recorded as failed. Losing the Dask scheduler ends the sweep with
  :class:`SchedulerError` (the runs finished so far are kept, the rest are
  not recorded as failed: rerunning the command resumes).

Clean shutdown. Workers must not outlive the sweep, whatever ends it:

- each worker asks the Linux kernel for ``SIGKILL`` when its parent dies
  (``prctl(PR_SET_PDEATHSIG)``; the parent of a ``forkserver`` worker is the
  fork server, which exits when the main process dies) and, on every
  platform, a watchdog thread ends the worker within a second once the main
  process is gone;
- workers ignore ``SIGINT`` (Ctrl-C reaches the whole process group; the
  main process handles it);
- in the main process, ``SIGTERM`` raises :class:`SweepInterrupted` (a
  ``KeyboardInterrupt``) during the sweep, and any exception or interrupt
  kills the workers before the pool is shut down, rather than waiting for
  the runs in flight. With no worker left, the fork server and the resource
  tracker exit on their own.

Measured (``benchmarks/bench_shutdown.py``): without these, SIGKILL or
SIGTERM of the main process left the fork server, the resource tracker and
every worker running with PPID 1.
"""

from __future__ import annotations

import contextlib
import ctypes
import math
import multiprocessing
import os
import signal
import sys
import threading
import time
import traceback
from collections import deque
from collections.abc import Callable, Mapping
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures import TimeoutError as FutureTimeout
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field
from typing import Any

__all__ = ["SchedulerError", "SweepInputError", "SweepInterrupted"]

RunFunction = Callable[[Any], Any]
Handle = Callable[[Any, "Outcome"], None]

#: Seconds between two checks of the watchdog thread of a worker.
_WATCHDOG_PERIOD_S = 0.5
_PR_SET_PDEATHSIG = 1


class SweepInputError(ValueError):
    """An input of the sweep is invalid; found once, before any run starts.

    Parameters
    ----------
    option : str
        The command-line option (or argument) at fault, e.g. ``"--demand"``.
    message : str
        What is wrong and how to fix it (the single-run path's message).
    """

    def __init__(self, option: str, message: str) -> None:
        super().__init__(f"{option}: {message}")
        self.option = option
        self.message = message


class SchedulerError(SweepInputError):
    """The Dask scheduler is malformed, unreachable or was lost."""

    def __init__(self, message: str) -> None:
        super().__init__("--scheduler", message)


class SweepInterrupted(KeyboardInterrupt):
    """The sweep's main process received SIGTERM."""


@dataclass(frozen=True)
class Outcome:
    """What one execution of a run gave."""

    run_id: str
    ok: bool
    metrics: dict[str, Any] | None = None
    series: Any = None
    error: str = ""
    traceback: str = ""
    kind: str = ""
    elapsed_s: float = math.nan


@dataclass
class Tally:
    """Runs executed again after an infrastructure fault (run ids)."""

    retried: set[str] = field(default_factory=set)


def execute(run_fn: RunFunction, spec: Any) -> Outcome:
    """Run one spec in a worker; exceptions become a failed outcome."""
    start = time.perf_counter()
    try:
        out = run_fn(spec)
        metrics, series = out if isinstance(out, tuple) else (out, None)
        if not isinstance(metrics, Mapping):
            raise TypeError(
                f"run_fn returned {type(metrics).__name__}; expected a mapping of metric "
                "name -> scalar, or a (mapping, DataFrame or None) pair.")
        metrics = dict(metrics)
    except Exception as exc:
        return Outcome(spec.run_id, False, error=f"{type(exc).__name__}: {exc}",
                       traceback=traceback.format_exc(), kind="exception",
                       elapsed_s=time.perf_counter() - start)  # fmt: skip
    return Outcome(spec.run_id, True, metrics, series, elapsed_s=time.perf_counter() - start)


def crashed(spec: Any, error: BaseException | None, kind: str, attempts: int = 1) -> Outcome:
    """The failed outcome of an execution that did not return."""
    text = ("" if error is None else
            "".join(traceback.format_exception_only(type(error), error)).strip())
    reason = {
        "worker-died": "the worker process died while running this spec (segfault, os._exit, "
                       f"out of memory, ...), {attempts} times, alone in a fresh worker",
        "timeout": f"the run exceeded its timeout, {attempts} times",
        "scheduler": "the Dask scheduler reported the task as failed",
        "transport": "the result could not be sent back from the worker",
    }[kind]  # fmt: skip
    tb = "" if error is None else "".join(traceback.format_exception(error))
    return Outcome(spec.run_id, False, error=f"{reason}: {text}" if text else reason,
                   traceback=tb, kind=kind)  # fmt: skip


# ------------------------------------------------------------------ workers
def worker_init(main_pid: int) -> None:
    """Initializer of every pool worker: die with the main process, ignore Ctrl-C."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if sys.platform.startswith("linux"):
        with contextlib.suppress(OSError, AttributeError):
            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
    parent = os.getppid()
    threading.Thread(target=_watchdog, args=(main_pid, parent), daemon=True,
                     name="sweep-watchdog").start()


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _watchdog(main_pid: int, parent: int) -> None:
    while True:
        time.sleep(_WATCHDOG_PERIOD_S)
        if os.getppid() != parent or not _alive(main_pid):
            os._exit(70)


def mp_context(name: str | None, run_fn: RunFunction) -> Any:
    """The multiprocessing context of the local pool (forkserver preloading the run's module)."""
    methods = multiprocessing.get_all_start_methods()
    if name is None:
        name = "forkserver" if "forkserver" in methods else "spawn"
    if name not in methods:
        raise ValueError(f"mp_context = {name!r} is not available here; choose one of {methods}.")
    ctx = multiprocessing.get_context(name)
    if name == "forkserver":
        target = getattr(run_fn, "func", run_fn)  # functools.partial
        module = getattr(target, "__module__", None)
        preload = ["ridecharge.analysis.sweep"]
        if module and module != "__main__":
            preload.append(module)
        ctx.set_forkserver_preload(preload)
    return ctx


def _new_pool(workers: int, ctx: Any) -> ProcessPoolExecutor:
    return ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=worker_init,
                               initargs=(os.getpid(),))  # fmt: skip


def kill_pool(pool: ProcessPoolExecutor) -> None:
    """Kill the pool's workers now, then shut it down (no waiting for runs in flight)."""
    # The executor keeps its processes in a private dict; there is no public way to
    # stop a running task, and shutdown(wait=True) would wait for every run in flight.
    procs = dict(getattr(pool, "_processes", None) or {})
    for proc in procs.values():
        with contextlib.suppress(Exception):
            proc.kill()
    for proc in procs.values():
        with contextlib.suppress(Exception):
            proc.join(5)
    pool.shutdown(wait=True, cancel_futures=True)


def _ping(run_fn: RunFunction) -> None:
    """Worker start-up probe: receiving ``run_fn`` proves the worker can load it."""


def _probe(pool: ProcessPoolExecutor, run_fn: RunFunction) -> None:
    """Fail fast, with the fix, when workers cannot start or cannot load ``run_fn``."""
    try:
        pool.submit(_ping, run_fn).result()
    except BrokenProcessPool as exc:
        raise RuntimeError(
            "the worker processes of the local pool died on start-up, before running any "
            "spec. If run_sweep is called from a script, put the call under "
            "`if __name__ == '__main__':` (workers start with the forkserver/spawn method "
            "and import the main module)."
        ) from exc
    except Exception as exc:
        raise RuntimeError(
            f"run_fn cannot be loaded in a worker process ({type(exc).__name__}: {exc}); "
            "define it at module level in an importable module (not in a notebook or at the "
            "interactive prompt), or pass mp_context='fork'."
        ) from exc


def _result(fut: Future, spec: Any) -> Outcome | None:
    """The outcome of a finished future; None if its worker died."""
    try:
        return fut.result()
    except BrokenProcessPool:
        return None
    except Exception as exc:  # the outcome could not travel back (pickling)
        return crashed(spec, exc, "transport")


def run_pool(todo: list[Any], run_fn: RunFunction, workers: int, ctx: Any, handle: Handle, *,
             timeout: float | None, max_retries: int, tally: Tally) -> None:
    """Local backend with bounded retries of infrastructure faults.

    At most ``2 * workers`` runs are in flight (``workers`` with a timeout, so
    that a run's clock starts when a worker takes it). When a worker dies the
    pool breaks and every run in flight is suspect: each is run again alone
    (:func:`_run_alone`). A run past its timeout: the pool is killed, the late
    run counts one fault and is queued again, the others in flight are queued
    again without a fault.
    """
    pending = deque(todo)
    faults: dict[str, int] = {}
    limit = workers if timeout else 2 * workers
    pool = _new_pool(workers, ctx)
    inflight: dict[Future, tuple[Any, float]] = {}
    try:
        _probe(pool, run_fn)
        while pending or inflight:
            broken: list[Any] = []
            while pending and len(inflight) < limit:
                spec = pending.popleft()
                try:
                    inflight[pool.submit(execute, run_fn, spec)] = (spec, time.monotonic())
                except BrokenProcessPool:
                    # A worker died while idle: nothing was lost, start afresh.
                    pending.appendleft(spec)
                    break
            poll = None
            if timeout:
                oldest = min(t for _, t in inflight.values())
                poll = max(0.05, oldest + timeout - time.monotonic())
            done, _ = wait(inflight, timeout=poll, return_when=FIRST_COMPLETED)
            for fut in done:
                spec, _ = inflight.pop(fut)
                outcome = _result(fut, spec)
                if outcome is None:
                    broken.append(spec)
                else:
                    handle(spec, outcome)
            now = time.monotonic()
            late = [spec for spec, t0 in inflight.values() if timeout and now - t0 > timeout]
            if not broken and not late and not getattr(pool, "_broken", False):
                continue
            # The pool is dead or must be killed: settle every run in flight.
            kill_pool(pool)
            late_ids = {s.run_id for s in late}
            for fut, (spec, _) in inflight.items():
                outcome = _result(fut, spec) if fut.done() and not fut.cancelled() else None
                if outcome is not None:
                    handle(spec, outcome)
                elif spec.run_id in late_ids:
                    faults[spec.run_id] = faults.get(spec.run_id, 0) + 1
                    if faults[spec.run_id] > max_retries:
                        handle(spec, crashed(spec, None, "timeout", faults[spec.run_id]))
                    else:
                        tally.retried.add(spec.run_id)
                        pending.appendleft(spec)
                elif late_ids:
                    pending.appendleft(spec)  # an innocent bystander of the kill
                else:
                    broken.append(spec)
            inflight.clear()
            for spec in broken:
                _run_alone(spec, run_fn, ctx, handle, timeout=timeout, max_retries=max_retries,
                           faults=faults, tally=tally)  # fmt: skip
            pool = _new_pool(workers, ctx)
    except BaseException:
        kill_pool(pool)
        raise
    pool.shutdown(wait=True, cancel_futures=True)


def _run_alone(spec: Any, run_fn: RunFunction, ctx: Any, handle: Handle, *,
               timeout: float | None, max_retries: int, faults: dict[str, int],
               tally: Tally) -> None:
    """Run a suspect spec alone in fresh one-worker pools until it ends or exhausts its retries.

    Its first fault (the broken shared pool) is not counted against it: that
    death may have been another run's.
    """
    tally.retried.add(spec.run_id)
    while True:
        solo = _new_pool(1, ctx)
        kind = None
        try:
            outcome = solo.submit(execute, run_fn, spec).result(timeout=timeout)
        except BrokenProcessPool:
            kind = "worker-died"
        except FutureTimeout:
            kind = "timeout"
        except BaseException:
            kill_pool(solo)
            raise
        if kind is None:
            solo.shutdown(wait=True)
            handle(spec, outcome)
            return
        kill_pool(solo)
        faults[spec.run_id] = faults.get(spec.run_id, 0) + 1
        if faults[spec.run_id] > max_retries:
            handle(spec, crashed(spec, None, kind, faults[spec.run_id]))
            return


# ------------------------------------------------------------------ dask
def _dask_client(scheduler: str, workers: int, connect_timeout: float) -> tuple[Any, Any]:
    try:
        from distributed import Client, LocalCluster
    except ImportError as exc:
        raise ImportError(
            "scheduler=... needs Dask distributed, an optional extra: "
            "pip install 'ridecharge[dask]' (or run without a scheduler for the local "
            "process pool)."
        ) from exc
    if scheduler == "local":
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                               dashboard_address=None)  # fmt: skip
        return Client(cluster), cluster
    if "://" not in scheduler and ":" not in scheduler:
        raise SchedulerError(f"{scheduler!r} is not a scheduler address; give 'local' or "
                             "tcp://HOST:PORT (e.g. tcp://127.0.0.1:8786)")
    try:
        return Client(scheduler, timeout=connect_timeout), None
    except (OSError, TimeoutError, ValueError, TypeError) as exc:
        reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise SchedulerError(f"cannot reach the Dask scheduler {scheduler!r} within "
                             f"{connect_timeout:g} s ({reason[:160]}); start it "
                             "(dask scheduler) or check the address") from None


def run_dask(todo: list[Any], run_fn: RunFunction, workers: int, scheduler: str,
             handle: Handle, *, max_retries: int, connect_timeout: float) -> None:
    """Dask backend: Dask retries lost workers; a lost scheduler ends the sweep."""
    import logging

    import dask

    # Faults are reported by SchedulerError in one line; distributed's own log would
    # print tracebacks of the lost connection on the console.
    logger = logging.getLogger("distributed")
    level = logger.level
    logger.setLevel(logging.CRITICAL)
    try:
        # The client waits this long to reconnect to a lost scheduler before it gives up.
        with dask.config.set({"distributed.comm.timeouts.connect": f"{connect_timeout}s"}):
            client, cluster = _dask_client(scheduler, workers, connect_timeout)
        _collect_dask(client, cluster, todo, run_fn, scheduler, handle, max_retries)
    finally:
        logger.setLevel(level)


def _collect_dask(client: Any, cluster: Any, todo: list[Any], run_fn: RunFunction,
                  scheduler: str, handle: Handle, max_retries: int) -> None:
    from distributed import as_completed
    finished = 0
    try:
        futures = {client.submit(execute, run_fn, spec, key=f"ridecharge-run-{spec.run_id}",
                                 retries=max_retries, pure=False): spec
                   for spec in todo}  # fmt: skip
        for fut in as_completed(futures):
            spec = futures[fut]
            try:
                outcome = fut.result()
            except Exception as exc:
                if type(exc).__name__ == "KilledWorker":
                    outcome = crashed(spec, exc, "worker-died", max_retries + 1)
                else:
                    raise SchedulerError(
                        f"lost the Dask scheduler {scheduler!r} after {finished} runs "
                        f"({type(exc).__name__}); the finished runs are stored and none was "
                        "recorded as failed: rerun the same command to resume") from None
            handle(spec, outcome)
            finished += 1
            fut.release()
    finally:
        with contextlib.suppress(Exception):
            client.close(timeout=5)
        if cluster is not None:
            with contextlib.suppress(Exception):
                cluster.close()


@contextlib.contextmanager
def sigterm_interrupts() -> Any:
    """During the block, SIGTERM raises :class:`SweepInterrupted` (main thread only)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum: int, frame: Any) -> None:
        raise SweepInterrupted(f"received signal {signum}")

    previous = signal.signal(signal.SIGTERM, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)
