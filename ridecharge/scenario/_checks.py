"""Field checks shared by the scenario dataclasses (private).

Each ``_as_*`` helper reads one attribute of a frozen dataclass being
validated, converts it to its canonical type in place (``object.__setattr__``)
and raises :class:`~gnep.exceptions.InvalidInputError` naming the field, the
bad value and the fix.
"""

from __future__ import annotations

import math
from dataclasses import fields
from typing import Any

from gnep.exceptions import InvalidInputError


def _fail(name: str, value: Any, fix: str) -> None:
    raise InvalidInputError(f"{name} = {value!r} is invalid: {fix}")


def _as_float(obj: Any, attr: str, owner: str) -> float:
    value = getattr(obj, attr)
    if isinstance(value, bool) or not isinstance(value, int | float):
        _fail(f"{owner}.{attr}", value, "expected a real number.")
    value = float(value)
    if not math.isfinite(value):
        _fail(f"{owner}.{attr}", value, "expected a finite number.")
    object.__setattr__(obj, attr, value)
    return value


def _as_int(obj: Any, attr: str, owner: str) -> int:
    value = getattr(obj, attr)
    if isinstance(value, bool) or not isinstance(value, int | float) or value != int(value):
        _fail(f"{owner}.{attr}", value, "expected an integer.")
    value = int(value)
    object.__setattr__(obj, attr, value)
    return value


def _as_bool(obj: Any, attr: str, owner: str) -> bool:
    value = getattr(obj, attr)
    if not isinstance(value, bool):
        _fail(f"{owner}.{attr}", value, "expected true or false.")
    return value


def _as_choice(obj: Any, attr: str, owner: str, choices: tuple[str, ...]) -> str:
    value = getattr(obj, attr)
    if value not in choices:
        _fail(f"{owner}.{attr}", value, f"choose one of {', '.join(map(repr, choices))}.")
    return value


def _as_float_tuple(obj: Any, attr: str, owner: str) -> tuple[float, ...]:
    value = getattr(obj, attr)
    try:
        out = tuple(float(v) for v in value)
    except (TypeError, ValueError):
        _fail(f"{owner}.{attr}", value, "expected a sequence of numbers.")
    if not all(math.isfinite(v) for v in out):
        _fail(f"{owner}.{attr}", value, "expected finite numbers.")
    object.__setattr__(obj, attr, out)
    return out


def _as_int_tuple(obj: Any, attr: str, owner: str) -> tuple[int, ...]:
    value = getattr(obj, attr)
    try:
        out = tuple(int(v) for v in value)
        if any(isinstance(v, bool) or v != int(v) for v in value):
            raise ValueError
    except (TypeError, ValueError):
        _fail(f"{owner}.{attr}", value, "expected a sequence of integers.")
    object.__setattr__(obj, attr, out)
    return out


def _field_names(cls: type) -> set[str]:
    return {f.name for f in fields(cls)}
