"""Report page of the reproduced figures: Markdown and self-contained HTML.

A :class:`Report` lists figures (:class:`ReportFigure`: title, caption, the
PNG file, a small table of numbers, notes) together with the command that
made them and notes on the data. :func:`to_markdown` and :func:`to_html`
render it; :func:`write_report` writes ``report.md`` and ``report.html``
next to the images (atomically). The HTML comes from one
:class:`string.Template` with every value escaped by :func:`html.escape`:
no Markdown converter or templating package is needed.

The figures themselves are drawn by :mod:`ridecharge.analysis.figures`; this module
knows nothing about the simulation.
"""

from __future__ import annotations

import html
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from string import Template

import pandas as pd

from ridecharge.analysis.commands import write_text_atomic

__all__ = ["Report", "ReportFigure", "to_html", "to_markdown", "write_report"]


@dataclass(frozen=True)
class ReportFigure:
    """One figure of a :class:`Report`.

    Parameters
    ----------
    name : str
        Short identifier (``"case1"``), also the HTML anchor.
    title : str
        Heading.
    caption : str
        What the figure shows (plain text).
    image : str
        Path of the PNG relative to the report's folder (``"case1.png"``).
    table : DataFrame, optional
        Numbers behind the figure, one row per configuration; cells are
        rendered with ``str`` (format them before).
    notes : tuple of str
        Extra lines (published values, matching fleet size, ...).
    reference : str
        Where the figure is in the paper (``"Fig. fig:Bilevel"``).

    Raises
    ------
    ValueError
        If ``name``, ``title`` or ``image`` is empty.
    """

    name: str
    title: str
    caption: str
    image: str
    table: pd.DataFrame | None = None
    notes: tuple[str, ...] = ()
    reference: str = ""

    def __post_init__(self) -> None:
        for attr in ("name", "title", "image"):
            value = getattr(self, attr)
            if not isinstance(value, str) or not value.strip():
                raise ValueError(f"ReportFigure.{attr} = {value!r} is invalid: give a "
                                 "non-empty string.")  # fmt: skip
        object.__setattr__(self, "notes", tuple(str(n) for n in self.notes))


@dataclass(frozen=True)
class Report:
    """A report page: heading, command, notes and figures.

    Parameters
    ----------
    title : str
        Page heading.
    command : str
        The command that made the figures (shown verbatim).
    figures : tuple of ReportFigure
        In page order; names must be distinct.
    notes : tuple of str
        Lines shown under the command (data source, seeds, confidence, ...).

    Raises
    ------
    ValueError
        If two figures share a name.
    """

    title: str
    command: str
    figures: tuple[ReportFigure, ...] = ()
    notes: tuple[str, ...] = field(default_factory=tuple)

    def __post_init__(self) -> None:
        object.__setattr__(self, "figures", tuple(self.figures))
        object.__setattr__(self, "notes", tuple(str(n) for n in self.notes))
        names = [f.name for f in self.figures]
        dupes = sorted({n for n in names if names.count(n) > 1})
        if dupes:
            raise ValueError(f"Report.figures has duplicate names {dupes}: give each figure "
                             "its own name.")  # fmt: skip


def _markdown_cell(value: object) -> str:
    return str(value).replace("|", "\\|").replace("\n", " ")


def _markdown_table(table: pd.DataFrame) -> list[str]:
    header = [str(c) for c in table.columns]
    lines = ["| " + " | ".join(_markdown_cell(h) for h in header) + " |",
             "|" + "|".join("---" for _ in header) + "|"]  # fmt: skip
    for row in table.itertuples(index=False):
        lines.append("| " + " | ".join(_markdown_cell(v) for v in row) + " |")
    return lines


def to_markdown(report: Report) -> str:
    """Render a :class:`Report` as Markdown.

    Parameters
    ----------
    report : Report

    Returns
    -------
    str
        Heading, the command in a code block, the notes as a list, a table of
        contents, then per figure: heading, image, caption, notes and table.
    """
    lines = [f"# {report.title}", "", "Command:", "", "```", report.command, "```", ""]
    lines += [f"- {note}" for note in report.notes]
    if report.notes:
        lines.append("")
    if report.figures:
        lines += ["Figures:", ""]
        lines += [f"{i}. [{f.title}](#{f.name})" for i, f in enumerate(report.figures, 1)]
        lines.append("")
    for fig in report.figures:
        lines += [f'<a id="{fig.name}"></a>', "", f"## {fig.title}", "",
                  f"![{fig.title}]({fig.image})", ""]  # fmt: skip
        caption = fig.caption + (f" ({fig.reference})" if fig.reference else "")
        lines += [f"*{caption}*", ""]
        lines += [f"- {note}" for note in fig.notes]
        if fig.notes:
            lines.append("")
        if fig.table is not None and len(fig.table):
            lines += [*_markdown_table(fig.table), ""]
    return "\n".join(lines).rstrip() + "\n"


_PAGE = Template("""<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<title>$title</title>
<style>
body { font-family: sans-serif; max-width: 72rem; margin: 2rem auto; padding: 0 1rem;
       line-height: 1.45; color: #222; }
pre { background: #f4f4f4; padding: 0.6rem; overflow-x: auto; }
img { max-width: 100%; border: 1px solid #ddd; }
table { border-collapse: collapse; margin: 0.8rem 0; font-size: 0.9rem; }
th, td { border: 1px solid #ccc; padding: 0.2rem 0.5rem; text-align: right; }
th:first-child, td:first-child { text-align: left; }
figcaption { font-style: italic; margin: 0.4rem 0; }
section { margin-bottom: 2.5rem; }
</style>
</head>
<body>
<h1>$title</h1>
<p>Command:</p>
<pre>$command</pre>
$notes
$toc
$figures
</body>
</html>
""")


def _html_list(items: Sequence[str], tag: str = "ul") -> str:
    if not items:
        return ""
    body = "\n".join(f"<li>{item}</li>" for item in items)
    return f"<{tag}>\n{body}\n</{tag}>"


def _html_table(table: pd.DataFrame) -> str:
    head = "".join(f"<th>{html.escape(str(c))}</th>" for c in table.columns)
    rows = "\n".join(
        "<tr>" + "".join(f"<td>{html.escape(str(v))}</td>" for v in row) + "</tr>"
        for row in table.itertuples(index=False)
    )
    return f"<table>\n<thead><tr>{head}</tr></thead>\n<tbody>\n{rows}\n</tbody>\n</table>"


def to_html(report: Report) -> str:
    """Render a :class:`Report` as one self-contained HTML page (images linked).

    Parameters
    ----------
    report : Report

    Returns
    -------
    str
        An HTML5 document; every text value is escaped.
    """
    toc = _html_list([f'<a href="#{html.escape(f.name, quote=True)}">{html.escape(f.title)}</a>'
                      for f in report.figures], "ol")  # fmt: skip
    sections = []
    for fig in report.figures:
        caption = fig.caption + (f" ({fig.reference})" if fig.reference else "")
        parts = [
            f'<section id="{html.escape(fig.name, quote=True)}">',
            f"<h2>{html.escape(fig.title)}</h2>",
            "<figure>",
            f'<img src="{html.escape(fig.image, quote=True)}" alt="{html.escape(fig.title, quote=True)}">',
            f"<figcaption>{html.escape(caption)}</figcaption>",
            "</figure>",
            _html_list([html.escape(n) for n in fig.notes]),
        ]
        if fig.table is not None and len(fig.table):
            parts.append(_html_table(fig.table))
        parts.append("</section>")
        sections.append("\n".join(p for p in parts if p))
    return _PAGE.substitute(
        title=html.escape(report.title),
        command=html.escape(report.command),
        notes=_html_list([html.escape(n) for n in report.notes]),
        toc=toc,
        figures="\n".join(sections),
    )


def write_report(report: Report, out_dir: str | Path, *, stem: str = "report") -> tuple[Path, Path]:
    """Write ``<stem>.md`` and ``<stem>.html`` into ``out_dir`` (created).

    Parameters
    ----------
    report : Report
    out_dir : str or Path
        Folder of the report; :attr:`ReportFigure.image` paths are relative
        to it.
    stem : str
        File name without suffix.

    Returns
    -------
    (Path, Path)
        The Markdown and the HTML file.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    md = write_text_atomic(out / f"{stem}.md", to_markdown(report))
    page = write_text_atomic(out / f"{stem}.html", to_html(report))
    return md, page
