"""Scenario <-> plain nested dict <-> TOML file, and the area labels of files.

Files shown to users number the areas with the paper's labels ``1..n``
(``stations.areas``, ``network_edges``); the dataclasses hold 0-based
indices. The helpers here convert both ways, check the keys of a mapping
against the dataclass fields (the message names an unknown key and lists the
valid ones) and write TOML atomically. :meth:`Scenario.to_dict
<ridecharge.scenario.Scenario.to_dict>`, ``from_dict``, ``to_toml`` and
``from_toml`` are thin wrappers around them: call those.
"""

from __future__ import annotations

import dataclasses
import tomllib
from collections.abc import Mapping
from dataclasses import fields
from pathlib import Path
from typing import TYPE_CHECKING, Any

from gnep.exceptions import InvalidInputError
from ridecharge.scenario._checks import _fail, _field_names

if TYPE_CHECKING:
    from ridecharge.scenario.core import Scenario

__all__: list[str] = []


def _to_dict(scenario: Scenario) -> dict[str, Any]:
    """The plain nested dict of :meth:`Scenario.to_dict` (area labels ``1..n``)."""
    out: dict[str, Any] = _to_plain(scenario)
    out["stations"]["areas"] = [a + 1 for a in scenario.stations.areas]
    if scenario.network_edges is not None:
        out["network_edges"] = [[a + 1, b + 1] for a, b in scenario.network_edges]
    return out


def _labels_to_indices(data: Mapping[str, Any]) -> dict[str, Any]:
    """A copy of a scenario mapping with its area labels ``1..n`` turned into indices."""
    data = dict(data)
    stations = data.get("stations")
    if isinstance(stations, Mapping) and "areas" in stations:
        data["stations"] = {**stations,
                            "areas": _from_labels(stations["areas"], "stations.areas")}
    if data.get("network_edges") is not None:
        edges = data["network_edges"]
        try:
            data["network_edges"] = [tuple(_from_labels(e, "network_edges")) for e in edges]
        except TypeError:
            _fail("Scenario.network_edges", edges, "expected pairs of area labels 1..n.")
    return data


def _write_toml(data: Mapping[str, Any], path: str | Path) -> Path:
    """Write ``data`` as TOML to ``path`` atomically (temporary name, then rename)."""
    import tomli_w

    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(tomli_w.dumps(data), encoding="utf-8")
    tmp.replace(path)
    return path


def _read_toml(path: str | Path) -> dict[str, Any]:
    """The mapping of a TOML file; malformed TOML raises ``InvalidInputError``."""
    path = Path(path)
    try:
        return tomllib.loads(path.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as exc:
        raise InvalidInputError(f"scenario file {path}: malformed TOML ({exc}).") from exc


def _from_labels(labels: Any, name: str) -> list[int]:
    """Area labels ``1..n`` of a scenario file -> 0-based indices."""
    if isinstance(labels, str | bytes) or not hasattr(labels, "__iter__"):
        _fail(f"Scenario.{name}", labels, "expected a list of area labels 1..n.")
    out = []
    for v in labels:
        if isinstance(v, bool) or not isinstance(v, int | float) or v != int(v) or v < 1:
            _fail(f"Scenario.{name}", labels,
                  "area labels in a scenario file are the paper's 1..n (1-based).")
        out.append(int(v) - 1)
    return out


def _to_plain(obj: Any) -> Any:
    """Dataclasses as dicts without ``None`` values, tuples as lists (recursively)."""
    if dataclasses.is_dataclass(obj):
        out = {}
        for f in fields(obj):
            value = getattr(obj, f.name)
            if value is not None:
                out[f.name] = _to_plain(value)
        return out
    if isinstance(obj, tuple):
        return [_to_plain(v) for v in obj]
    return obj


def _build(
    cls: type, data: Mapping[str, Any], owner: str, groups: Mapping[str, type] | None = None
) -> Any:
    """``cls(**data)`` after checking the keys; ``groups``: nested tables built first."""
    if not isinstance(data, Mapping):
        raise InvalidInputError(f"{owner} must be a table/mapping, got {data!r}.")
    names = _field_names(cls)
    unknown = sorted(set(data) - names)
    if unknown:
        raise InvalidInputError(
            f"unknown key {owner}.{unknown[0]} (all unknown: {unknown}); "
            f"valid keys: {', '.join(sorted(names))}.")
    kwargs = dict(data)
    for group, sub in (groups or {}).items():
        if group in kwargs:
            kwargs[group] = _build(sub, kwargs[group], f"{owner}.{group}")
    return cls(**kwargs)
