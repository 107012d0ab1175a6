"""Generate the pictures of the documentation site into ``docs/figures/`` (not in git).

Two small, real runs of the project's own commands, cheap enough for every CI run:

- ``ridecharge run`` (BAU and case 1, sunny, the built-in day, seed 0): its
  per-run panels (``figures/run/<case>_<panel>.png``) and its BAU-vs-case-1
  comparison panels (``figures/run/compare_<panel>.png``);
- a Table-2-like figure from a tiny sweep (:func:`ridecharge.analysis.table.table_grid`
  on five configurations x :data:`SEEDS` seeds, drawn by
  :func:`ridecharge.analysis.table.plot_table`): ``figures/table2.png`` and
  ``figures/table2.csv`` (the numbers behind it, :func:`ridecharge.analysis.table.to_csv`);
- the example notebooks (``notebooks/*.py``, jupytext percent format),
  executed in a fresh kernel (nbclient) and turned into the pages
  ``figures/notebooks/<name>.md`` with their outputs.

The mkdocs hook (``docs/hooks.py``) calls :func:`ensure_figures` before every
build: the figures are regenerated when a source file of ``gnep``,
``ridecharge`` (with ``ridecharge.analysis``), ``notebooks`` or this script changed since they were made (a
hash of those files is kept in ``figures/.sources``), and reused otherwise.
Run it by hand with ``python docs/gen_figures.py [--force]``.
"""

from __future__ import annotations

import argparse
import base64
import contextlib
import hashlib
import io
import shutil
import sys
import tempfile
import time
import warnings
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
FIGURES = ROOT / "docs" / "figures"
NOTEBOOKS = ROOT / "notebooks"
#: Seeds per configuration of the docs' Table-2 figure (the stats helper's minimum
#: for an interval without a warning).
SEEDS = 5
_STAMP = FIGURES / ".sources"
_PACKAGES = ("gnep", "ridecharge")


def sources_hash() -> str:
    """SHA-256 over the Python sources the figures depend on (and this script)."""
    digest = hashlib.sha256()
    files = sorted(p for pkg in (*_PACKAGES, "notebooks") for p in (ROOT / pkg).rglob("*.py"))
    for path in [*files, Path(__file__).resolve()]:
        digest.update(path.relative_to(ROOT).as_posix().encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()


def _run_panels(work: Path, out: Path) -> None:
    from ridecharge.cli import main

    with contextlib.redirect_stdout(io.StringIO()):  # the run's table is not the build's log
        code = main(["run", "--out", str(work / "run"), "--quiet"])
    if code != 0:
        raise RuntimeError(f"ridecharge run exited with {code}")
    out.mkdir(parents=True)
    for case in ("bau", "case1"):
        for png in sorted((work / "run" / case / "plots").glob("*.png")):
            shutil.copyfile(png, out / f"{case}_{png.name}")
    for png in sorted((work / "run" / "plots").glob("compare_*.png")):
        shutil.copyfile(png, out / png.name)


def _table_figure(work: Path, out: Path) -> None:
    from ridecharge.analysis.sweep import load_results, run_sweep
    from ridecharge.analysis.table import TABLE2_CONFIGS, build_table, plot_table, table_grid, to_csv

    configs = [c for c in TABLE2_CONFIGS
               if (c.case, c.weather, c.willingness) in {
                   ("bau", "sunny", 0.0), ("case1", "sunny", 0.0), ("case1", "cloudy_am", 0.0),
                   ("case2", "sunny", 1.0), ("case2", "sunny", 0.5)}]
    specs = table_grid(SEEDS, configs=configs)
    report = run_sweep(specs, work / "results", workers=2, progress=False)
    if report.failed:
        raise RuntimeError(f"{report.failed} runs of the docs sweep failed")
    table = build_table(load_results(work / "results", run_ids=[s.run_id for s in specs]),
                        configs=configs)
    fig = plot_table(table, title=f"Table 2 on the built-in day, {SEEDS} seeds per row")
    fig.savefig(out / "table2.png", format="png", dpi=100)
    to_csv(table, out / "table2.csv")


def execute_notebook(path: Path) -> Any:
    """Run a jupytext percent-format notebook in a fresh kernel; the executed notebook.

    Parameters
    ----------
    path : Path
        A ``notebooks/*.py`` source.

    Returns
    -------
    nbformat.NotebookNode
        With every cell's outputs.

    Raises
    ------
    nbclient.exceptions.CellExecutionError
        If a cell raises (its ``assert`` statements are the notebook's claims).
    """
    import jupytext
    from jupyter_client import KernelManager
    from nbclient import NotebookClient

    notebook = jupytext.read(path)
    with tempfile.TemporaryDirectory(prefix="kernel-") as sockets:
        # local IPC sockets: no TCP port, nothing reachable from outside the machine
        manager = KernelManager(kernel_name="python3", transport="ipc",
                                ip=str(Path(sockets) / "kernel"))
        try:
            NotebookClient(notebook, km=manager, timeout=600,
                           resources={"metadata": {"path": str(ROOT)}}).execute()
        finally:
            if manager.has_kernel:  # a client given a manager does not stop its kernel
                manager.shutdown_kernel(now=True)
    return notebook


def notebook_markdown(notebook: Any, images: Path, stem: str) -> str:
    """An executed notebook as a Markdown page: prose, code, text outputs, PNG images.

    Images are written to ``images / f"{stem}_<k>.png"`` and linked relatively.
    """
    parts: list[str] = []
    count = 0
    for cell in notebook.cells:
        if cell.cell_type == "markdown":
            parts.append(cell.source)
            continue
        parts.append(f"```python\n{cell.source}\n```")
        for output in cell.get("outputs", []):
            if output.output_type == "stream":
                parts.append(f"```text\n{output.text.rstrip()}\n```")
            elif "image/png" in output.get("data", {}):
                count += 1
                name = f"{stem}_{count}.png"
                (images / name).write_bytes(base64.b64decode(output.data["image/png"]))
                parts.append(f"![output {count}]({name})")
            elif "text/plain" in output.get("data", {}):
                parts.append(f"```text\n{output.data['text/plain'].rstrip()}\n```")
    source = f"notebooks/{stem}.py"
    parts.append(f"*Executed when the documentation was built, from `{source}` (jupytext "
                 "percent format: open it in Jupyter with jupytext, or run its cells in any "
                 "editor).*")
    return "\n\n".join(parts) + "\n"


def _notebook_pages(out: Path) -> None:
    out.mkdir(parents=True)
    for path in sorted(NOTEBOOKS.glob("*.py")):
        page = notebook_markdown(execute_notebook(path), out, path.stem)
        (out / f"{path.stem}.md").write_text(page, encoding="utf-8")


def generate(force: bool = False) -> bool:
    """(Re)make every figure unless the stored ones match the sources.

    Parameters
    ----------
    force : bool
        Regenerate even when the sources did not change.

    Returns
    -------
    bool
        True if the figures were (re)generated, False if reused.

    Raises
    ------
    RuntimeError
        If a run of the project's commands fails.
    """
    from ridecharge.analysis.stats import FewSeedsWarning

    digest = sources_hash()
    if not force and _STAMP.is_file() and _STAMP.read_text().strip() == digest:
        return False
    started = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="docs-figures-") as tmp:
        work = Path(tmp)
        staged = work / "figures"
        with warnings.catch_warnings():
            # too few seeds behind a published figure is a docs bug, not a note in a log
            warnings.simplefilter("error", FewSeedsWarning)
            _run_panels(work, staged / "run")
            _table_figure(work, staged)
        _notebook_pages(staged / "notebooks")  # kernels warn about their own start-up
        (staged / ".sources").write_text(digest + "\n")
        # replace the whole folder at once: a build never mixes two generations
        old = FIGURES.with_name("figures.old")
        if FIGURES.exists():
            FIGURES.rename(old)
        shutil.move(str(staged), FIGURES)
        shutil.rmtree(old, ignore_errors=True)
    print(f"docs figures generated in {time.perf_counter() - started:.1f} s", file=sys.stderr)
    return True


def ensure_figures() -> None:
    """Make the figures if they are missing or stale (called by the mkdocs hook)."""
    sys.path.insert(0, str(ROOT))
    try:
        generate()
    finally:
        sys.path.remove(str(ROOT))


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--force", action="store_true", help="regenerate even if up to date")
    sys.path.insert(0, str(ROOT))
    generate(force=parser.parse_args().force)
