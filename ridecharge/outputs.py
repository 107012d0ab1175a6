"""The files of a ``ridecharge run``, as published schemas, and the user-facing tables.

Every file that ``ridecharge run`` writes is described by a schema shipped
with the package (``ridecharge/schemas/``):

================================  ================================================
schema                            file(s)
================================  ================================================
``summary.schema.json``           ``<case>/summary.json`` (JSON Schema 2020-12)
``series.columns.json``           ``<case>/series.csv``, ``<case>/series.parquet``
``slots.columns.json``            ``<case>/slots.csv``
``rides.columns.json``            ``<case>/rides.csv``
``comparison.columns.json``       ``comparison.csv`` (several cases)
``compete.columns.json``          ``compete.csv`` (``ridecharge compete``)
``compete_slots.columns.json``    ``<config>/<method>/seed<k>/compete_slots.csv``
================================  ================================================

``ridecharge compete`` writes its per-operator folders in the case-folder
schema above; :func:`validate_compete_run` checks a whole compete folder.

A column schema lists each column's name, type (``integer``, ``number``,
``string``, ``boolean``), unit, range and definition; ``nullable`` columns
may be empty; ``field_patterns`` cover the per-station columns (named by the
station's area label, 1..9). :func:`check_table` and :func:`validate_run`
check files against them and report every column or field that is not
documented.

:func:`rides_table` and :func:`slots_table` turn the simulation's internal
tables into the published ones: areas as the paper's labels 1..9 (the
simulation indexes them 0..8), "not served" as an empty cell (never -1), and
a clock-time column for the slots.
"""

from __future__ import annotations

import json
import re
from collections.abc import Callable, Mapping
from functools import cache
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

__all__ = [
    "COMPETE_MARKER",
    "SCHEMAS",
    "check_table",
    "column_schema",
    "read_table",
    "rides_table",
    "schema_markdown",
    "slots_table",
    "summary_schema",
    "validate_compete_run",
    "validate_run",
]

#: Schema file of each output table, by name.
SCHEMAS: dict[str, str] = {
    "summary": "summary.schema.json",
    "series": "series.columns.json",
    "slots": "slots.columns.json",
    "rides": "rides.columns.json",
    "comparison": "comparison.columns.json",
    "compete": "compete.columns.json",
    "compete_slots": "compete_slots.columns.json",
}

_KINDS = ("integer", "number", "string", "boolean")
_NOT_SERVED_COLUMNS = ("ev", "assigned_minute", "incentive")


@cache
def _load(filename: str) -> dict[str, Any]:
    text = resources.files("ridecharge").joinpath("schemas", filename).read_text(encoding="utf-8")
    return json.loads(text)


def summary_schema() -> dict[str, Any]:
    """The JSON Schema (2020-12) of ``summary.json``.

    Returns
    -------
    dict
        A fresh copy; every property has a ``description`` with its unit.

    Raises
    ------
    OSError
        If the package's schema file is missing (a broken install).
    """
    return json.loads(json.dumps(_load(SCHEMAS["summary"])))


def column_schema(name: str) -> dict[str, Any]:
    """The column schema of an output table.

    Parameters
    ----------
    name : {"series", "slots", "rides", "comparison", "compete", "compete_slots"}
        The table.

    Returns
    -------
    dict
        ``name``, ``title``, ``files``, ``description``, ``fields`` (one dict
        per column: ``name``, ``type``, optional ``unit``, ``minimum``,
        ``maximum``, ``enum``, ``pattern``, ``nullable``, and ``description``)
        and optional ``field_patterns`` (the same, with a ``pattern`` on the
        column name instead of ``name`` and an optional display ``label``
        such as ``used_O_N``).

    Raises
    ------
    ValueError
        If ``name`` is not a table (the message lists them).
    """
    tables = [k for k in SCHEMAS if k != "summary"]
    if name not in tables:
        raise ValueError(f"name = {name!r} is not an output table: choose one of {tables}.")
    return json.loads(json.dumps(_load(SCHEMAS[name])))


# ----------------------------------------------------------------- user tables
def rides_table(rides: pd.DataFrame) -> pd.DataFrame:
    """The published ``rides.csv`` table from :attr:`SimulationResult.rides`.

    ``origin`` / ``destination`` become the paper's area labels 1..9 (index
    + 1); ``ev``, ``assigned_minute`` and ``incentive`` are empty (``<NA>``)
    for rides that were not served, whatever the simulation's internal
    placeholder (-1 or nan).

    Parameters
    ----------
    rides : DataFrame
        One row per ride request, areas 0-based, columns
        :data:`ridecharge.simulation.RIDE_COLUMNS`.

    Returns
    -------
    DataFrame
        A copy, same columns and order; integer columns with missing values
        are pandas nullable integers.

    Raises
    ------
    KeyError
        If ``served``, ``origin`` or ``destination`` is missing.
    """
    missing = [c for c in ("served", "origin", "destination") if c not in rides.columns]
    if missing:
        raise KeyError(f"rides lacks the columns {missing}; pass SimulationResult.rides.")
    out = rides.copy()
    for column in ("origin", "destination"):
        out[column] = out[column].astype("int64") + 1
    served = out["served"].astype(bool).to_numpy()
    for column in _NOT_SERVED_COLUMNS:
        if column not in out.columns:
            continue
        values = out[column]
        if column == "incentive":
            out[column] = values.astype("float64").where(served)
        else:
            # A nullable Int64 column fills the masked rows with pd.NA.
            out[column] = values.astype("Int64").where(served)
    return out


def slots_table(slots: pd.DataFrame) -> pd.DataFrame:
    """The published ``slots.csv`` table: the slots with a ``clock`` column after ``minute``.

    Parameters
    ----------
    slots : DataFrame
        :attr:`SimulationResult.slots` (column ``minute``, absolute minutes).

    Returns
    -------
    DataFrame
        A copy with ``clock`` (``HH:MM``, modulo 24 h) inserted after ``minute``.

    Raises
    ------
    KeyError
        If ``minute`` is missing.
    ValueError
        If more than one column is named ``minute``.
    """
    if "minute" not in slots.columns:
        raise KeyError("slots lacks the column 'minute'; pass SimulationResult.slots.")
    at = slots.columns.get_loc("minute")
    if not isinstance(at, int):  # a slice or mask: the label is not unique
        raise ValueError("slots has more than one column 'minute'; pass SimulationResult.slots.")
    out = slots.copy()
    minute = out["minute"].to_numpy(dtype=np.int64) % 1440
    clock = [f"{m // 60:02d}:{m % 60:02d}" for m in minute]
    out.insert(at + 1, "clock", clock)
    return out


# ------------------------------------------------------------------ validation
def _field_for(column: str, schema: Mapping[str, Any]) -> dict[str, Any] | None:
    for field in schema["fields"]:
        if field["name"] == column:
            return field
    for field in schema.get("field_patterns", ()):
        if re.fullmatch(field["pattern"], column):
            return field
    return None


def _show(value: Any) -> str:
    """repr of a cell, numpy scalars as the plain Python value."""
    return repr(value.item() if isinstance(value, np.generic) else value)


def _kind_problem(values: pd.Series, kind: str) -> str | None:
    if kind == "string":
        bad = ~values.map(lambda v: isinstance(v, str))
        return None if not bad.any() else f"non-text value {_show(values[bad].iloc[0])}"
    if kind == "boolean":
        if pd.api.types.is_bool_dtype(values):
            return None
        text = values.astype(str).str.lower()
        return None if text.isin(["true", "false"]).all() else f"non-boolean {_show(values.iloc[0])}"
    numeric = pd.to_numeric(values, errors="coerce")
    if numeric.isna().any():
        return f"non-numeric value {_show(values[numeric.isna()].iloc[0])}"
    if pd.api.types.is_bool_dtype(values):
        return "boolean values in a numeric column"
    if kind == "integer" and not np.all(np.equal(np.mod(numeric.to_numpy(float), 1), 0)):
        return f"non-integer value {_show(numeric[np.mod(numeric, 1) != 0].iloc[0])}"
    return None


def check_table(frame: pd.DataFrame, name: str) -> list[str]:
    """Problems of a table against its column schema (empty: it conforms).

    Checks that every column is documented (by name or name pattern), that
    every documented column (not a pattern) is present, and per column: the
    type, empty cells only where ``nullable``, ``minimum`` / ``maximum``,
    ``enum`` and ``pattern`` of the values.

    Parameters
    ----------
    frame : DataFrame
        The table as read back from its file (``pd.read_csv`` / ``read_parquet``).
    name : {"series", "slots", "rides", "comparison", "compete", "compete_slots"}
        Its schema.

    Returns
    -------
    list of str
        One line per problem, naming the table and the column.

    Raises
    ------
    ValueError
        If ``name`` is not a table.
    """
    schema = column_schema(name)
    problems: list[str] = []
    for column in frame.columns:
        if _field_for(str(column), schema) is None:
            problems.append(f"{name}: column {column!r} is not documented in {SCHEMAS[name]}")
    for field in schema["fields"]:
        if field["name"] not in frame.columns:
            problems.append(f"{name}: documented column {field['name']!r} is missing")
    for column in frame.columns:
        field = _field_for(str(column), schema)
        if field is None:
            continue
        values = frame[column]
        empty = values.isna()
        if empty.any() and not field.get("nullable", False):
            problems.append(f"{name}.{column}: {int(empty.sum())} empty cells in a column that "
                            "is never empty")
        present = values[~empty]
        if present.empty:
            continue
        kind_problem = _kind_problem(present, field["type"])
        if kind_problem:
            problems.append(f"{name}.{column}: {kind_problem} (documented {field['type']})")
            continue
        if field["type"] in ("integer", "number"):
            numeric = pd.to_numeric(present)
            if "minimum" in field and (numeric < field["minimum"]).any():
                problems.append(f"{name}.{column}: value {_show(numeric.min())} below the documented "
                                f"minimum {field['minimum']}")
            if "maximum" in field and (numeric > field["maximum"]).any():
                problems.append(f"{name}.{column}: value {_show(numeric.max())} above the documented "
                                f"maximum {field['maximum']}")
        if "enum" in field and not present.isin(field["enum"]).all():
            odd = present[~present.isin(field["enum"])].iloc[0]
            problems.append(f"{name}.{column}: value {_show(odd)} not in {field['enum']}")
        if "pattern" in field and field["type"] == "string":
            bad = ~present.astype(str).str.fullmatch(field["pattern"])
            if bad.any():
                problems.append(f"{name}.{column}: value {_show(present[bad].iloc[0])} does not match "
                                f"{field['pattern']}")
    return problems


def validate_run(folder: str | Path) -> list[str]:
    """Problems of a ``ridecharge run`` output folder against the published schemas.

    Reads ``<case>/summary.json`` (JSON Schema, with ``jsonschema``),
    ``series.csv``, ``series.parquet``, ``slots.csv``, ``rides.csv`` of every
    case folder and ``comparison.csv`` when present, and checks that
    ``scenario.toml`` loads as the scenario recorded in ``summary.json``; an
    output file that no schema covers is a problem too.

    Parameters
    ----------
    folder : str or Path
        The ``--out`` folder of ``ridecharge run`` (holding one folder per case).

    Returns
    -------
    list of str
        One line per problem (empty: every file conforms).

    Raises
    ------
    ImportError
        If ``jsonschema`` is not installed (``pip install 'ridecharge[dev]'``).
    FileNotFoundError
        If ``folder`` holds no case folder with a ``summary.json``.
    """
    import jsonschema

    root = Path(folder)
    cases = sorted(p.parent for p in root.glob("*/summary.json"))
    if not cases:
        raise FileNotFoundError(f"{root} holds no <case>/summary.json: pass the --out folder of "
                                "'ridecharge run'.")
    validator = jsonschema.Draft202012Validator(summary_schema(),
                                                format_checker=jsonschema.FormatChecker())
    problems: list[str] = []
    covered = set(_CASE_FILES)
    for case in cases:
        summary = json.loads((case / "summary.json").read_text(encoding="utf-8"))
        for error in sorted(validator.iter_errors(summary), key=lambda e: list(e.path)):
            where = "/".join(map(str, error.path)) or "(top level)"
            problems.append(f"{case.name}/summary.json {where}: {error.message}")
        readers: dict[str, tuple[str, Callable[[Path], pd.DataFrame]]] = {
            "series.csv": ("series", pd.read_csv),
            "series.parquet": ("series", pd.read_parquet),
            "slots.csv": ("slots", pd.read_csv),
            "rides.csv": ("rides", pd.read_csv),
        }
        for filename, (table, read) in readers.items():
            path = case / filename
            if not path.is_file():
                problems.append(f"{case.name}/{filename}: missing")
                continue
            problems += [f"{case.name}/{filename}: {p}" for p in check_table(read(path), table)]
        problems += _scenario_problems(case, summary)
        for path in case.iterdir():
            if path.is_file() and path.name not in covered:
                problems.append(f"{case.name}/{path.name}: a file no schema documents")
    comparison = root / "comparison.csv"
    if comparison.is_file():
        problems += [f"comparison.csv: {p}" for p in check_table(pd.read_csv(comparison),
                                                                  "comparison")]
    return problems


#: Marker file of a folder written whole by ``ridecharge compete``.
COMPETE_MARKER = ".ridecharge-compete"

_CASE_FILES = ("summary.json", "series.csv", "series.parquet", "slots.csv", "rides.csv",
               "scenario.toml")


def read_table(path: str | Path, name: str) -> pd.DataFrame:
    """Read a published CSV table, its schema's ``string`` columns as text.

    CSV has no types: a configuration named ``2026`` or chargers ``12`` must
    read back as text where the schema says ``string``.

    Parameters
    ----------
    path : str or Path
        The CSV file.
    name : str
        Its column schema (:func:`column_schema`).

    Returns
    -------
    DataFrame
        Empty cells as missing values (``NaN``), whatever the type.

    Raises
    ------
    ValueError
        If ``name`` is not a table.
    OSError
        If the file cannot be read.
    """
    schema = column_schema(name)
    text = {f["name"]: str for f in schema["fields"] if f["type"] == "string"}
    return pd.read_csv(path, dtype=text)


def _operator_columns(columns: Any) -> set[str]:
    """Operator names in a ``compete_slots.csv`` header (``used_O_N``, ``gain_rsp:O``, ...)."""
    names = set()
    for column in map(str, columns):
        m = (re.fullmatch(r"(?:ve_)?used_(.+)_[1-9]", column)
             or re.fullmatch(r"gain_(?:rsp|evs):(.+)", column))
        if m:
            names.add(m.group(1))
    return names


def validate_compete_run(folder: str | Path) -> list[str]:
    """Problems of a ``ridecharge compete`` output folder against the published schemas.

    Checks ``compete.csv`` (``compete.columns.json``); for every run it lists
    (configuration, method, seed) the folder ``<config>/<method>/seed<k>/``:
    its ``compete_slots.csv`` (``compete_slots.columns.json``, one row per
    ``joint_slots``, per-operator columns only for the run's operators) and
    its per-operator folders, one per operator of the run and in the
    ``ridecharge run`` case-folder schema (:func:`validate_run`). The marker
    file must be there; any other file (a stale run, a stray file) is a
    problem too.

    Parameters
    ----------
    folder : str or Path
        The ``--out`` folder of ``ridecharge compete``.

    Returns
    -------
    list of str
        One line per problem, naming the file (empty: every file conforms).

    Raises
    ------
    ImportError
        If ``jsonschema`` is not installed (``pip install 'ridecharge[dev]'``).
    FileNotFoundError
        If ``folder`` has no ``compete.csv``.
    """
    root = Path(folder)
    if not (root / "compete.csv").is_file():
        raise FileNotFoundError(f"{root} holds no compete.csv: pass the --out folder of "
                                "'ridecharge compete'.")
    problems: list[str] = []
    if not (root / COMPETE_MARKER).is_file():
        problems.append(f"{COMPETE_MARKER}: missing")
    table = read_table(root / "compete.csv", "compete")
    problems += [f"compete.csv: {p}" for p in check_table(table, "compete")]
    keys = ("config", "method", "seed")
    runs: dict[tuple[str, str, str], set[str]] = {}
    counted: dict[tuple[str, str, str], Any] = {}
    if set(keys) | {"operator", "joint_slots"} <= set(table.columns):
        for group, rows in table.groupby(list(keys), sort=False):
            config, method, seed = group
            key = (str(config), str(method), f"seed{seed}")
            runs[key] = set(map(str, rows["operator"]))
            counted[key] = rows["joint_slots"].iloc[0]
    for key, operators in runs.items():
        where = "/".join(key)
        run = root.joinpath(*key)
        slots_path = run / "compete_slots.csv"
        if not slots_path.is_file():
            problems.append(f"{where}/compete_slots.csv: missing")
            continue
        slots = read_table(slots_path, "compete_slots")
        problems += [f"{where}/compete_slots.csv: {p}" for p in check_table(slots, "compete_slots")]
        if key in counted and pd.notna(counted[key]) and int(counted[key]) != len(slots):
            problems.append(f"{where}/compete_slots.csv: {len(slots)} rows, compete.csv says "
                            f"joint_slots = {int(counted[key])}")
        names = operators - {"all"}
        if "all" not in operators:
            problems.append(f"compete.csv: run {where} has no row 'all'")
        strangers = sorted(_operator_columns(slots.columns) - names)
        if strangers:
            problems.append(f"{where}/compete_slots.csv: columns of operators {strangers} that "
                            "compete.csv does not list for this run")
        found = {p.name for p in run.iterdir() if p.is_dir()}
        for op in sorted(names - found):
            problems.append(f"{where}/{op}: operator folder missing")
        for op in sorted(names & found):
            if not (run / op / "summary.json").is_file():
                problems.append(f"{where}/{op}/summary.json: missing")
        for op in sorted(found - names):
            problems.append(f"{where}/{op}: a folder of an operator compete.csv does not list")
        if found:
            try:
                problems += [f"{where}/{p}" for p in validate_run(run)]
            except FileNotFoundError as error:
                problems.append(f"{where}: {error}")
    for path in sorted(root.rglob("*")):
        if not path.is_file():
            continue
        parts = path.relative_to(root).parts
        run_key = parts[:3]
        known = (
            (len(parts) == 1 and parts[0] in ("compete.csv", COMPETE_MARKER))
            or (len(parts) == 4 and run_key in runs and parts[3] == "compete_slots.csv")
            or (len(parts) == 5 and run_key in runs and parts[4] in _CASE_FILES)
            or (len(parts) == 6 and run_key in runs and parts[4] == "plots"
                and path.suffix == ".png"))
        if not known:
            problems.append(f"{'/'.join(parts)}: a file no schema documents (or of a run "
                            "compete.csv does not list)")
    return problems


def _scenario_problems(case: Path, summary: Mapping[str, Any]) -> list[str]:
    """``scenario.toml`` must load and be the scenario recorded in ``summary.json``."""
    from gnep.exceptions import InvalidInputError
    from ridecharge.scenario import Scenario

    path = case / "scenario.toml"
    if not path.is_file():
        return [f"{case.name}/scenario.toml: missing"]
    try:
        scenario = Scenario.from_toml(path)
    except (InvalidInputError, OSError, ValueError) as error:
        return [f"{case.name}/scenario.toml: does not load: {error}"]
    if json.loads(json.dumps(scenario.to_dict())) != summary.get("scenario"):
        return [f"{case.name}/scenario.toml: differs from summary.json's scenario"]
    return []


# ---------------------------------------------------------------------- docs
def _cell(text: Any) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def _range(field: Mapping[str, Any]) -> str:
    if "enum" in field:
        return ", ".join(f"`{v}`" for v in field["enum"])
    low, high = field.get("minimum"), field.get("maximum")
    if low is None and high is None:
        return ""
    if high is None:
        return f"≥ {low}"
    if low is None:
        return f"≤ {high}"
    return f"[{low}, {high}]"


def schema_markdown(name: str) -> str:
    """A Markdown table of a schema's fields (for the "Output files" page).

    Parameters
    ----------
    name : {"summary", "series", "slots", "rides", "comparison", "compete", "compete_slots"}
        The schema.

    Returns
    -------
    str
        One row per column (or per ``summary.json`` field, nested fields as
        ``parent.child``): name, type, unit, range, empty allowed, definition.

    Raises
    ------
    ValueError
        If ``name`` is not in :data:`SCHEMAS`.
    """
    if name not in SCHEMAS:
        raise ValueError(f"name = {name!r} is not a schema: choose one of {list(SCHEMAS)}.")
    if name != "summary":
        schema = column_schema(name)
        rows = ["| column | type | unit | range | may be empty | definition |",
                "|---|---|---|---|---|---|"]
        fields = [*schema["fields"], *schema.get("field_patterns", ())]
        for field in fields:
            label = field.get("name") or field.get("label") or (
                field["pattern"].strip("^$").replace("([1-9])", "N"))
            rows.append(f"| `{_cell(label)}` | {field['type']} | {_cell(field.get('unit', ''))} "
                        f"| {_cell(_range(field))} | {'yes' if field.get('nullable') else ''} "
                        f"| {_cell(field['description'])} |")
        return "\n".join(rows) + "\n"
    rows = ["| field | type | range | definition |", "|---|---|---|---|"]

    def walk(properties: Mapping[str, Any], prefix: str) -> None:
        for key, prop in properties.items():
            kind = prop.get("type", "enum" if "enum" in prop else "")
            kind = " or ".join(kind) if isinstance(kind, list) else kind
            rows.append(f"| `{prefix}{key}` | {kind} | {_cell(_range(prop))} "
                        f"| {_cell(prop.get('description', ''))} |")
            if key != "scenario" and "properties" in prop:
                walk(prop["properties"], f"{prefix}{key}.")

    walk(summary_schema()["properties"], "")
    return "\n".join(rows) + "\n"
