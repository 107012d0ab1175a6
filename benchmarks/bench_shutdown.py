"""Do a sweep's helper processes outlive its main process? Measured per protection and signal.

Starts a sweep of slow toy runs (2 workers) in a subprocess, waits until the
fork server, the resource tracker and both workers run, sends the main
process a signal and counts, 5 s later, the processes of its family still
alive (zombies count as dead) and their resident memory.

Protections compared:

- ``none``: no worker initializer and no SIGTERM handler, as before issue
  13 (the pool is still killed on an exception or Ctrl-C in the main
  process, which is why SIGINT is clean in both rows);
- ``pdeathsig+watchdog``: :func:`ridecharge.analysis.sweep_workers.worker_init`
  (``prctl(PR_SET_PDEATHSIG, SIGKILL)`` plus a thread polling the main
  process) and SIGTERM raised as an interrupt that kills the workers (the
  sweep's default).

Run: ``PYTHONPATH=. python benchmarks/bench_shutdown.py`` (about 1 minute;
results in benchmarks/RESULTS.md).
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import psutil

REPO = Path(__file__).resolve().parents[1]

_DISABLE = (
    "import contextlib\n"
    "import ridecharge.analysis.sweep_workers as w\n"
    "w.worker_init = w._ping\n"  # a module-level no-op taking one argument
    "w.sigterm_interrupts = contextlib.nullcontext\n"
)


def _script(folder: Path, protect: bool) -> str:
    return (
        ("" if protect else _DISABLE)
        + "from pathlib import Path\n"
        "from ridecharge.analysis.sweep import run_sweep\n"
        "from tests.ridecharge.analysis.test_faults import fault_run, fault_specs\n"
        "if __name__ == '__main__':\n"
        f"    specs = fault_specs(Path({str(folder)!r}), 6, delay=60)\n"
        f"    run_sweep(specs, {str(folder / 'r')!r}, workers=2, run_fn=fault_run,\n"
        "              progress=False)\n"
    )


def _alive(procs: list[psutil.Process]) -> list[psutil.Process]:
    out = []
    for p in procs:
        try:
            if p.status() != psutil.STATUS_ZOMBIE:
                out.append(p)
        except psutil.NoSuchProcess:
            pass
    return out


def measure(protect: bool, sig: int) -> tuple[int, float, float]:
    """(survivors after 5 s, their RSS [MB], seconds until the last one ended or 5)."""
    with tempfile.TemporaryDirectory() as tmp:
        proc = subprocess.Popen([sys.executable, "-c", _script(Path(tmp), protect)], cwd=REPO,
                                env={**os.environ, "PYTHONPATH": str(REPO)},
                                stderr=subprocess.DEVNULL)  # fmt: skip
        main = psutil.Process(proc.pid)
        deadline = time.monotonic() + 60
        while len(main.children(recursive=True)) < 4 and time.monotonic() < deadline:
            time.sleep(0.1)
        time.sleep(0.5)
        family = main.children(recursive=True)
        proc.send_signal(sig)
        proc.wait(timeout=30)
        t0 = time.monotonic()
        while _alive(family) and time.monotonic() - t0 < 5:
            time.sleep(0.05)
        gone_after = time.monotonic() - t0
        survivors = _alive(family)
        rss = 0.0
        for p in survivors:
            try:
                rss += p.memory_info().rss / 1e6
            except psutil.NoSuchProcess:
                pass
            p.kill()
        return len(survivors), rss, gone_after


def main() -> None:
    print("| protection | signal | family alive after 5 s | their RSS [MB] | gone after [s] |")
    print("|---|---|---|---|---|")
    for protect in (False, True):
        for sig in (signal.SIGTERM, signal.SIGKILL, signal.SIGINT):
            n, rss, after = measure(protect, sig)
            label = "pdeathsig+watchdog" if protect else "none"
            print(f"| {label} | {signal.Signals(sig).name} | {n} | {rss:.0f} | {after:.1f} |")


if __name__ == "__main__":
    main()
