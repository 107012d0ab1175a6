"""Tests of ridecharge.analysis.report: Markdown and HTML rendering, validation, files."""

from __future__ import annotations

import html.parser
from pathlib import Path

import pandas as pd
import pytest

from ridecharge.analysis.report import Report, ReportFigure, to_html, to_markdown, write_report


def _report() -> Report:
    table = pd.DataFrame({"configuration": ["case 1 | sunny", "BAU"], "QoS [%]": ["94.80 ± 0.10",
                                                                                 "94.50"]})
    return Report(
        title="Figures",
        command="ridecharge figures --seeds 3 --only case1,bau",
        figures=(
            ReportFigure("case1", "Case 1 <three weathers>", "Availability & SOC.", "case1.png",
                         table=table, notes=("published (real TLC data): QoS 94.8 %",),
                         reference="paper Fig. fig:Bilevel"),
            ReportFigure("bau", "Business as usual", "Random vs full SOC.", "bau.png"),
        ),
        notes=("Demand: synthetic day.",),
    )


def test_markdown_lists_every_figure_with_caption_image_table_and_the_command() -> None:
    text = to_markdown(_report())
    assert text.startswith("# Figures\n")
    assert "ridecharge figures --seeds 3 --only case1,bau" in text
    assert "- Demand: synthetic day." in text
    for name, title, image in (("case1", "Case 1 <three weathers>", "case1.png"),
                               ("bau", "Business as usual", "bau.png")):
        assert f"## {title}" in text
        assert f"![{title}]({image})" in text
        assert f"(#{name})" in text
    assert "*Availability & SOC. (paper Fig. fig:Bilevel)*" in text
    assert "| case 1 \\| sunny | 94.80 ± 0.10 |" in text  # pipes in cells are escaped
    assert "- published (real TLC data): QoS 94.8 %" in text
    assert text.index("## Case 1") < text.index("## Business as usual")


class _Collector(html.parser.HTMLParser):
    def __init__(self) -> None:
        super().__init__()
        self.images: list[str] = []
        self.sections: list[str] = []
        self.text: list[str] = []

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        attributes = dict(attrs)
        if tag == "img":
            self.images.append(str(attributes["src"]))
        if tag == "section":
            self.sections.append(str(attributes["id"]))

    def handle_data(self, data: str) -> None:
        self.text.append(data)


def test_html_is_escaped_and_lists_every_figure() -> None:
    page = to_html(_report())
    assert page.startswith("<!DOCTYPE html>")
    assert "<three weathers>" not in page and "&lt;three weathers&gt;" in page
    parser = _Collector()
    parser.feed(page)
    assert parser.images == ["case1.png", "bau.png"]
    assert parser.sections == ["case1", "bau"]
    text = "".join(parser.text)
    assert "ridecharge figures --seeds 3 --only case1,bau" in text
    assert "Availability & SOC." in text and "94.80 ± 0.10" in text


def test_validation() -> None:
    with pytest.raises(ValueError, match="image"):
        ReportFigure("a", "A", "caption", "")
    with pytest.raises(ValueError, match="name"):
        ReportFigure(" ", "A", "caption", "a.png")
    fig = ReportFigure("a", "A", "caption", "a.png")
    with pytest.raises(ValueError, match="duplicate names"):
        Report("t", "cmd", figures=(fig, fig))


def test_write_report_writes_both_files(tmp_path: Path) -> None:
    md, page = write_report(_report(), tmp_path / "out")
    assert md == tmp_path / "out" / "report.md" and page == tmp_path / "out" / "report.html"
    assert md.read_text(encoding="utf-8") == to_markdown(_report())
    assert page.read_text(encoding="utf-8") == to_html(_report())
    assert not list((tmp_path / "out").glob(".*.tmp"))
    empty = to_markdown(Report("Nothing", "cmd"))
    assert "Figures:" not in empty and "cmd" in empty
