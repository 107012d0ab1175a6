"""Competing operators as a scenario: :class:`CompeteScenario` (TOML round trip).

A :class:`CompeteScenario` is a base :class:`ridecharge.scenario.Scenario`
(case, weather, window, demand, PV, incentive schedule, ...), the operators
(``[[operators]]`` tables: name, fleet size, market share, ride incentive
bounds) and the chargers of each station. TOML layout::

    chargers = "stations"          # or "unlimited", or one count per station
    [scenario]                     # the base scenario (Scenario.to_dict)
    case = "case1"
    ...
    [[operators]]
    name = "A"
    n_evs = 50
    share = 0.5
    ride_min = -1.0                # optional: the base scenario's bounds
    ride_max = 1.0

Demand split (the documented rule): ride request ``i`` of the window (in
the demand's order) draws ``u_i`` from ``numpy.random.default_rng((split_seed,
i))``, a generator keyed by the request alone, and goes to the first
operator whose cumulative share exceeds ``u_i``: fixed market shares, the
same request always to the same operator whatever the others are, and an
operator's requests do not change when another request is added.

Seeds: with one operator the operator's scenario *is* the base scenario
(its seed too), so a one-operator run with unlimited chargers reproduces
:func:`ridecharge.simulation.simulate`; with ``K >= 2`` operator ``k``'s
seed is drawn from ``numpy.random.SeedSequence(base.seed).spawn(K)[k]``.
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

import numpy as np

from gnep.exceptions import InvalidInputError
from ridecharge.scenario import Scenario, paper_scenario

__all__ = [
    "CHARGER_PRESETS",
    "CompeteScenario",
    "OperatorParams",
    "split_demand_indices",
]

#: String values of :attr:`CompeteScenario.chargers`.
CHARGER_PRESETS: tuple[str, ...] = ("stations", "unlimited")

#: Shares must sum to 1 within this.
SHARE_TOL: float = 1e-9


def _fail(name: str, value: Any, fix: str) -> None:
    raise InvalidInputError(f"{name} = {value!r}: {fix}")


@dataclass(frozen=True)
class OperatorParams:
    """One ride-service operator.

    Parameters
    ----------
    name : str
        Non-empty, unique among the operators (used in file and column names:
        letters, digits, ``-`` and ``_``).
    n_evs : int
        Fleet size [EVs], ``>= 0``.
    share : float
        Market share of the ride requests, in ``[0, 1]``; the operators'
        shares sum to 1.
    ride_min, ride_max : float or None
        Bounds of this operator's ride incentives [USD] (None: the base
        scenario's ``incentives.ride_min/ride_max``).

    Raises
    ------
    InvalidInputError
        Naming the field (``operators[k].<field>`` when built by
        :class:`CompeteScenario`).
    """

    name: str
    n_evs: int
    share: float
    ride_min: float | None = None
    ride_max: float | None = None

    def __post_init__(self) -> None:
        o = "OperatorParams"
        if not isinstance(self.name, str) or not self.name or not all(
            c.isalnum() or c in "-_" for c in self.name
        ):
            _fail(f"{o}.name", self.name, "need a non-empty name of letters, digits, - and _.")
        if isinstance(self.n_evs, bool) or not isinstance(self.n_evs, int | np.integer) or (
            self.n_evs < 0
        ):
            _fail(f"{o}.n_evs", self.n_evs, "need a whole number of EVs >= 0.")
        object.__setattr__(self, "n_evs", int(self.n_evs))
        try:
            share = float(self.share)
        except (TypeError, ValueError):
            share = math.nan
        if not 0.0 <= share <= 1.0:
            _fail(f"{o}.share", self.share, "need a market share in [0, 1].")
        object.__setattr__(self, "share", share)
        for name in ("ride_min", "ride_max"):
            value = getattr(self, name)
            if value is not None:
                try:
                    value = float(value)
                except (TypeError, ValueError):
                    value = math.nan
                if not math.isfinite(value):
                    _fail(f"{o}.{name}", getattr(self, name), "need a finite bound [USD] or omit it.")
                object.__setattr__(self, name, value)
        if self.ride_min is not None and self.ride_max is not None and (
            self.ride_min > self.ride_max
        ):
            _fail(f"{o}.ride_min", self.ride_min, f"exceeds ride_max = {self.ride_max}; swap them.")


def _default_operators() -> tuple[OperatorParams, ...]:
    return (OperatorParams("A", 50, 0.5), OperatorParams("B", 50, 0.5))


@dataclass(frozen=True)
class CompeteScenario:
    """A base scenario, the operators and the stations' chargers.

    Parameters
    ----------
    base : Scenario
        Everything but the fleets (its ``fleet.n_evs`` is not used; each
        operator has its own).
    operators : tuple of OperatorParams
        At least one; shares summing to 1 (within :data:`SHARE_TOL`).
    chargers : "stations", "unlimited" or tuple of int
        Chargers per station: ``"stations"`` (default) the paper's counts
        ``base.stations.n_stations`` (12, 19, 6, 2: one charger per PV
        station), ``"unlimited"`` no limit, or one count per station.
    split_seed : int or None
        Seed of the demand split (module docstring); None: ``base.seed``.

    Raises
    ------
    InvalidInputError
        On a bad field (the message names it, e.g. ``operators[1].share``).
    """

    base: Scenario = field(default_factory=lambda: paper_scenario("case1"))
    operators: tuple[OperatorParams, ...] = field(default_factory=_default_operators)
    chargers: str | tuple[int, ...] = "stations"
    split_seed: int | None = None

    def __post_init__(self) -> None:
        o = "CompeteScenario"
        if not isinstance(self.base, Scenario):
            _fail(f"{o}.base", type(self.base).__name__, "need a ridecharge.scenario.Scenario.")
        ops = self.operators
        if isinstance(ops, OperatorParams) or not isinstance(ops, Sequence) or not ops:
            _fail(f"{o}.operators", ops, "need a non-empty list of operators.")
        built = []
        for k, op in enumerate(ops):
            if isinstance(op, Mapping):
                op = _operator_from_dict(op, k)
            if not isinstance(op, OperatorParams):
                _fail(f"{o}.operators[{k}]", op, "need an OperatorParams or a table.")
            built.append(op)
        names = [op.name for op in built]
        if len(set(names)) != len(names):
            _fail(f"{o}.operators", names, "operator names must be unique.")
        total = sum(op.share for op in built)
        if abs(total - 1.0) > SHARE_TOL:
            _fail(f"{o}.operators[*].share", [op.share for op in built],
                  f"shares sum to {total:g}; they must sum to 1.")
        object.__setattr__(self, "operators", tuple(built))
        n_st = len(self.base.stations.areas)
        ch = self.chargers
        if isinstance(ch, str):
            if ch not in CHARGER_PRESETS:
                _fail(f"{o}.chargers", ch, f"use one of {CHARGER_PRESETS} or one count per station.")
        else:
            try:
                counts = tuple(ch)
            except TypeError:
                counts = ()
            if len(counts) != n_st or any(
                isinstance(c, bool) or not isinstance(c, int | np.integer) or c < 0 for c in counts
            ):
                _fail(f"{o}.chargers", ch, f"need {n_st} whole counts >= 0 (one per station).")
            object.__setattr__(self, "chargers", tuple(int(c) for c in counts))
        if self.split_seed is not None and (
            isinstance(self.split_seed, bool) or not isinstance(self.split_seed, int)
            or self.split_seed < 0
        ):
            _fail(f"{o}.split_seed", self.split_seed, "need an integer seed >= 0 or omit it.")
        for k, op in enumerate(built):
            lo = self.base.incentives.ride_min if op.ride_min is None else op.ride_min
            hi = self.base.incentives.ride_max if op.ride_max is None else op.ride_max
            if lo > hi:
                _fail(f"{o}.operators[{k}].ride_min", lo, f"exceeds ride_max = {hi}.")

    # -- derived -----------------------------------------------------------
    @property
    def names(self) -> tuple[str, ...]:
        """Operator names."""
        return tuple(op.name for op in self.operators)

    @property
    def charger_counts(self) -> np.ndarray:
        """Chargers per station (``inf``: unlimited), shape (S,)."""
        n_st = len(self.base.stations.areas)
        if self.chargers == "unlimited":
            return np.full(n_st, np.inf)
        if self.chargers == "stations":
            return np.asarray(self.base.stations.n_stations, dtype=float)
        return np.asarray(self.chargers, dtype=float)

    def operator_scenarios(self) -> tuple[Scenario, ...]:
        """Each operator's :class:`Scenario` (its fleet, ride bounds, seed: module docstring)."""
        K = len(self.operators)
        if K == 1:
            seeds = [self.base.seed]
        else:
            seeds = [int(s.generate_state(1)[0])
                     for s in np.random.SeedSequence(self.base.seed).spawn(K)]
        out = []
        for op, seed in zip(self.operators, seeds, strict=True):
            changes: dict[str, Any] = {"fleet__n_evs": op.n_evs}
            if K > 1:
                changes["seed"] = seed
            if op.ride_min is not None:
                changes["incentives__ride_min"] = op.ride_min
            if op.ride_max is not None:
                changes["incentives__ride_max"] = op.ride_max
            out.append(self.base.replace(**changes) if changes != {
                "fleet__n_evs": self.base.fleet.n_evs} else self.base)
        return tuple(out)

    # -- (de)serialize -----------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        """Plain nested dict (the TOML layout of the module docstring)."""
        out: dict[str, Any] = {
            "chargers": self.chargers if isinstance(self.chargers, str) else list(self.chargers),
            "scenario": self.base.to_dict(),
            "operators": [{k: v for k, v in (
                ("name", op.name), ("n_evs", op.n_evs), ("share", op.share),
                ("ride_min", op.ride_min), ("ride_max", op.ride_max)) if v is not None}
                for op in self.operators],
        }
        if self.split_seed is not None:
            out["split_seed"] = self.split_seed
        return out

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> CompeteScenario:
        """Build from :meth:`to_dict`'s layout.

        Raises
        ------
        InvalidInputError
            On an unknown key or a bad value (named).
        """
        if not isinstance(data, Mapping):
            _fail("CompeteScenario", data, "need a table.")
        valid = {"chargers", "scenario", "operators", "split_seed"}
        unknown = sorted(set(data) - valid)
        if unknown:
            raise InvalidInputError(
                f"unknown key CompeteScenario.{unknown[0]}; valid keys: {', '.join(sorted(valid))}")
        kwargs: dict[str, Any] = {}
        if "scenario" in data:
            kwargs["base"] = Scenario.from_dict(data["scenario"])
        if "operators" in data:
            ops = data["operators"]
            if not isinstance(ops, list):
                _fail("CompeteScenario.operators", ops, "need [[operators]] tables.")
            kwargs["operators"] = tuple(_operator_from_dict(op, k) for k, op in enumerate(ops))
        if "chargers" in data:
            ch = data["chargers"]
            kwargs["chargers"] = ch if isinstance(ch, str) else tuple(ch)
        if "split_seed" in data:
            kwargs["split_seed"] = data["split_seed"]
        return cls(**kwargs)

    def to_toml(self, path: str | Path) -> Path:
        """Write as TOML to ``path`` (atomically: a temporary name, then a rename)."""
        import tomli_w

        path = Path(path)
        tmp = path.with_name(f".{path.name}.tmp")
        tmp.write_text(tomli_w.dumps(self.to_dict()), encoding="utf-8")
        tmp.replace(path)
        return path

    @classmethod
    def from_toml(cls, path: str | Path) -> CompeteScenario:
        """Read a TOML file written by :meth:`to_toml` (or by hand).

        Raises
        ------
        InvalidInputError
            On malformed TOML, an unknown key or a bad value.
        """
        path = Path(path)
        try:
            data = tomllib.loads(path.read_text(encoding="utf-8"))
        except tomllib.TOMLDecodeError as exc:
            raise InvalidInputError(f"compete scenario file {path}: malformed TOML ({exc}).") from exc
        return cls.from_dict(data)


def _operator_from_dict(data: Any, k: int) -> OperatorParams:
    if not isinstance(data, Mapping):
        _fail(f"CompeteScenario.operators[{k}]", data, "need a table (name, n_evs, share).")
    valid = {f.name for f in fields(OperatorParams)}
    unknown = sorted(set(data) - valid)
    if unknown:
        raise InvalidInputError(
            f"unknown key CompeteScenario.operators[{k}].{unknown[0]}; valid keys: "
            f"{', '.join(sorted(valid))}")
    missing = sorted({"name", "n_evs", "share"} - set(data))
    if missing:
        raise InvalidInputError(
            f"CompeteScenario.operators[{k}]: missing key {missing[0]!r} (need name, n_evs, share)")
    try:
        return OperatorParams(**data)
    except InvalidInputError as exc:
        raise InvalidInputError(
            str(exc).replace("OperatorParams.", f"CompeteScenario.operators[{k}].")) from None


def split_demand_indices(n_requests: int, shares: Sequence[float], seed: int) -> np.ndarray:
    """Operator of each ride request by fixed market shares (module docstring).

    Parameters
    ----------
    n_requests : int
        Number of requests (in the demand's order).
    shares : sequence of float
        Market shares, summing to 1.
    seed : int
        ``split_seed``.

    Returns
    -------
    ndarray of int, shape (n_requests,)
        Operator index of each request.
    """
    cum = np.cumsum(np.asarray(shares, dtype=float))
    cum[-1] = np.inf  # the last operator takes u up to 1 whatever the rounding of the sum
    u = np.array([np.random.default_rng((seed, i)).random() for i in range(n_requests)])
    return np.searchsorted(cum, u, side="right").astype(np.intp)
