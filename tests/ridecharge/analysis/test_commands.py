"""Tests of ridecharge.analysis.commands: the shared options, checks and entry points of the commands."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

from ridecharge.analysis.commands import (
    UsageError,
    add_sweep_options,
    check_at_least,
    check_sweep_options,
    command_line,
    failed_run_ids,
    grid_error,
    output_folder,
    parse_overrides,
    prepare_output,
    resolve_demand,
    run_command,
    run_main,
    save_png,
    write_csv_atomic,
    write_text_atomic,
)
from ridecharge.analysis.sweep import make_grid
from ridecharge.analysis.sweep_store import CorruptResultWarning, failure_record


def _parser(**kwargs: object) -> argparse.ArgumentParser:
    options = {"seeds_default": 7, "seeds_help": "seeds", "out_default": "runs/x",
               "out_help": "out", **kwargs}  # fmt: skip
    return add_sweep_options(argparse.ArgumentParser(prog="p"), **options)  # type: ignore[arg-type]


def _option_order(parser: argparse.ArgumentParser) -> list[str]:
    return [a.option_strings[-1] for a in parser._actions if a.option_strings][1:]


# ------------------------------------------------------------------ parser
def test_all_options_and_defaults() -> None:
    parser = _parser()
    assert _option_order(parser) == [
        "--seeds", "--base-seed", "--fleet", "--demand", "--date", "--out", "--results",
        "--workers", "--scheduler", "--retry-failed", "--confidence", "--set", "--quiet"]  # fmt: skip
    args = parser.parse_args([])
    assert (args.seeds, args.base_seed, args.fleet, args.demand, args.date) == (
        7, 0, 100, "builtin", None)
    assert (args.out, args.results, args.workers, args.scheduler) == ("runs/x", None, None, None)
    assert (args.retry_failed, args.confidence, args.overrides, args.quiet) == (
        False, 0.95, [], False)
    args = parser.parse_args(["--set", "a=1", "--set", "b=x"])
    assert args.overrides == ["a=1", "b=x"]


def test_switched_off_options_and_insertion_points() -> None:
    def own(parser: argparse.ArgumentParser) -> None:
        parser.add_argument("--own", type=int, default=3)

    parser = _parser(fleet=False, demand=False, results_help=None, scheduler=False,
                     confidence_help=None, after={"--workers": own})
    assert _option_order(parser) == ["--seeds", "--base-seed", "--out", "--workers", "--own",
                                     "--set", "--quiet"]  # fmt: skip
    assert parser.parse_args([]).own == 3
    with pytest.raises(SystemExit):
        parser.parse_args(["--fleet", "3"])


def test_help_texts_are_passed_through() -> None:
    parser = _parser(set_help="SET-HELP", quiet_help="QUIET-HELP", confidence_help="CONF-HELP",
                     results_help="RES-HELP")
    helps = {a.option_strings[-1]: a.help for a in parser._actions if a.option_strings}
    assert (helps["--seeds"], helps["--out"]) == ("seeds", "out")
    assert (helps["--set"], helps["--quiet"]) == ("SET-HELP", "QUIET-HELP")
    assert (helps["--confidence"], helps["--results"]) == ("CONF-HELP", "RES-HELP")


def test_unknown_insertion_point_is_rejected() -> None:
    with pytest.raises(ValueError, match="--nope"):
        _parser(after={"--nope": lambda parser: None})


# -------------------------------------------------------------- validation
def test_check_at_least() -> None:
    check_at_least("--x", 1, 1, "give at least 1")
    with pytest.raises(UsageError, match=r"^--x: 0 is invalid: give at least 1$") as info:
        check_at_least("--x", 0, 1, "give at least 1")
    assert (info.value.option, info.value.message) == ("--x", "0 is invalid: give at least 1")


@pytest.mark.parametrize(("argv", "option"), [
    (["--seeds", "0"], "--seeds"),
    (["--base-seed", "-1"], "--base-seed"),
    (["--fleet", "0"], "--fleet"),
    (["--workers", "0"], "--workers"),
    (["--confidence", "1"], "--confidence"),
    (["--confidence", "0"], "--confidence"),
    (["--seeds", "0", "--workers", "0"], "--seeds"),  # the first bad option is named
])  # fmt: skip
def test_check_sweep_options_names_the_option(argv: list[str], option: str) -> None:
    args = _parser().parse_args(argv)
    with pytest.raises(UsageError) as info:
        check_sweep_options(args, fleet_rule=(1, "give at least 1 EV"))
    assert info.value.option == option


def test_check_sweep_options_accepts_good_input_and_optional_checks() -> None:
    check_sweep_options(_parser().parse_args(["--workers", "2"]), fleet_rule=(1, "1 EV"))
    # without a fleet rule the fleet is not checked; without --confidence neither is it
    check_sweep_options(_parser().parse_args(["--fleet", "-5"]))
    check_sweep_options(_parser(confidence_help=None, fleet=False).parse_args([]))


def test_parse_overrides() -> None:
    assert parse_overrides(["end_minute=720", " weather = cloudy_am", "x={\"a\": [1]}",
                            "flag=true", "a=1", "a=2"]) == {
        "end_minute": 720, "weather": " cloudy_am", "x": {"a": [1]}, "flag": True, "a": 2}
    for bad in ("nonsense", "=3"):
        with pytest.raises(UsageError, match="--set"):
            parse_overrides([bad])


@given(st.dictionaries(st.from_regex(r"[a-z_]{1,8}", fullmatch=True),
                       st.one_of(st.integers(), st.booleans(), st.none(),
                                 st.floats(allow_nan=False, allow_infinity=False))))
def test_parse_overrides_round_trips_json(values: dict) -> None:
    items = [f"{key}={json.dumps(value)}" for key, value in values.items()]
    assert parse_overrides(items) == values


def test_resolve_demand(tmp_path: Path) -> None:
    assert resolve_demand("builtin") is None
    csv = tmp_path / "d.csv"
    csv.write_text("minute\n", encoding="utf-8")
    assert resolve_demand(str(csv)) == str(csv)
    with pytest.raises(UsageError, match="--demand: no such file"):
        resolve_demand(str(tmp_path / "missing.csv"))


def test_grid_error() -> None:
    assert grid_error(ValueError("demand_date is required")).option == "--date"
    assert grid_error(ValueError("unknown scenario option")).option == "--set"
    # The list of valid options names demand_seed: still a --set error.
    assert grid_error(ValueError("unknown scenario option 'x'; valid: demand_seed")).option == (
        "--set")
    assert grid_error(FileNotFoundError("demand = 'a.csv': no such file")).option == "--demand"
    assert grid_error(ValueError("sampling = 'x' is invalid")).option == "--demand"


def test_output_folders(tmp_path: Path) -> None:
    out, results = prepare_output(tmp_path / "o", None)
    assert out.is_dir() and results == out / "results"
    assert prepare_output(tmp_path / "o", tmp_path / "r")[1] == tmp_path / "r"
    afile = tmp_path / "f"
    afile.write_text("", encoding="utf-8")
    for call in (lambda: output_folder(afile), lambda: prepare_output(afile, None)):
        with pytest.raises(UsageError, match=r"--out: .* is a file; give a folder"):
            call()


# ----------------------------------------------------------------- running
def test_run_command_turns_usage_errors_into_exit_2(capsys: pytest.CaptureFixture) -> None:
    def body(args: argparse.Namespace) -> int:
        if args.bad:
            raise UsageError("--seeds", "0 is invalid")
        return 1

    assert run_command("demo", body, argparse.Namespace(bad=False)) == 1
    assert run_command("demo", body, argparse.Namespace(bad=True)) == 2
    assert capsys.readouterr().err == "ridecharge demo: error: --seeds: 0 is invalid\n"


def test_run_main(capsys: pytest.CaptureFixture) -> None:
    seen = []

    def command(args: argparse.Namespace) -> int:
        seen.append(args.seeds)
        return 0

    def add(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
        return add_sweep_options(parser, seeds_default=4, seeds_help="s", out_default="o",
                                 out_help="o")

    kwargs = {"add_arguments": add, "command": command, "prog": "ridecharge demo",
              "description": "Demo."}
    assert run_main(["--seeds", "9"], **kwargs) == 0 and seen == [9]
    assert run_main(["--bogus"], **kwargs) == 2
    assert run_main(["--help"], **kwargs) == 0
    assert "usage: ridecharge demo" in capsys.readouterr().out


# ----------------------------------------------------------------- outputs
def test_command_line() -> None:
    assert command_line("table", ["--seeds 3", "--fleet 10"], ["a=1"]) == (
        "ridecharge table --seeds 3 --fleet 10 --set a=1")
    assert command_line("x", ["--seeds 1"]) == "ridecharge x --seeds 1"


def test_failed_run_ids(tmp_path: Path) -> None:
    specs = make_grid("case1", "sunny", 1.0, seeds=2)
    assert failed_run_ids(tmp_path, specs) == set()
    failed = tmp_path / "failed"
    failed.mkdir()
    for run_id in (specs[1].run_id, "not-in-specs"):
        (failed / f"{run_id}.json").write_text(failure_record({"kind": "error"}),
                                               encoding="utf-8")
    assert failed_run_ids(tmp_path, specs) == {specs[1].run_id}
    # A record without its checksum is not trusted (and reported).
    (failed / f"{specs[0].run_id}.json").write_text(json.dumps({"kind": "error"}))
    with pytest.warns(CorruptResultWarning, match="checksum"):
        assert failed_run_ids(tmp_path, specs) == {specs[1].run_id}


def test_write_text_atomic(tmp_path: Path) -> None:
    path = tmp_path / "a.md"
    assert write_text_atomic(path, "x\n") == path
    assert write_text_atomic(path, "é\n").read_text(encoding="utf-8") == "é\n"
    assert [p.name for p in tmp_path.iterdir()] == ["a.md"]


def test_write_csv_atomic(tmp_path: Path) -> None:
    import pandas as pd

    frame = pd.DataFrame({"a": [1, 2], "x": [1 / 3, 1234567.0]})
    path = write_csv_atomic(tmp_path / "t.csv", frame)
    # no index column, 6 significant digits
    assert path.read_text(encoding="utf-8") == "a,x\n1,0.333333\n2,1.23457e+06\n"
    assert [p.name for p in tmp_path.iterdir()] == ["t.csv"]


def test_save_png_is_atomic_and_makes_the_folder(tmp_path: Path) -> None:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(1.0, 1.0))
    FigureCanvasAgg(fig)
    path = save_png(fig, tmp_path / "sub" / "f.png", dpi=20)
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert [p.name for p in (tmp_path / "sub").iterdir()] == ["f.png"]  # no temporary left


class _Stop(Exception):
    """Raised by the stand-in run_sweep once it has seen its keywords."""


@pytest.mark.parametrize("command", ["figures", "schemes", "ablation"])
def test_fault_options_reach_the_sweep(command: str, tmp_path, monkeypatch) -> None:
    import importlib

    from ridecharge.cli import main

    module = importlib.import_module(f"ridecharge.analysis.{command}")
    seen: dict[str, object] = {}

    def fake_run_sweep(*args: object, **kwargs: object) -> None:
        seen.update(kwargs)
        raise _Stop

    monkeypatch.setattr(module, "run_sweep", fake_run_sweep)
    # --allow-empty belongs to the commands that read a demand file (figures here)
    demand = ["--allow-empty"] if command == "figures" else []
    with pytest.raises(_Stop):
        main([command, "--seeds", "1", "--quiet", "--out", str(tmp_path / "o"),
              "--timeout", "7", "--max-retries", "1", *demand])
    assert seen["timeout"] == 7.0 and seen["max_retries"] == 1
    assert seen["allow_empty"] is bool(demand)
