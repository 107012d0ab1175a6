"""The grid of a sweep: runs (:class:`RunSpec`), their seeds and ids, :func:`make_grid`.

A run is a point of case x weather x willingness x fleet size x any
:class:`~ridecharge.scenario.Scenario` override x replicate, with its seed
(:func:`derive_seed`) and a ``run_id`` hashed from its coordinates and seed
(a demand file enters by the SHA-256 of its content, :func:`file_sha256`);
the reasons are under "Identity and seeds" in :mod:`ridecharge.analysis.sweep`,
which runs the grids and re-exports these names.
"""

from __future__ import annotations

import dataclasses
import datetime as _dt
import functools
import hashlib
import json
import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ridecharge.demand import SAMPLING_METHODS
from ridecharge.inputs import check_window
from ridecharge.scenario import CASES, WEATHERS, paper_scenario

__all__ = ["SPEC_COLUMNS", "RunSpec", "check_n_seeds", "derive_seed", "file_sha256", "make_grid"]

#: Columns that describe the run in every row of :func:`load_results`.
SPEC_COLUMNS: tuple[str, ...] = (
    "run_id", "case", "weather", "willingness", "n_evs", "replicate", "seed", "overrides",
    "demand", "demand_date", "demand_sha256", "sample_fraction", "sampling",
)  # fmt: skip

#: Scenario fields that are grid axes of :class:`RunSpec`, not overrides.
_AXES: dict[str, str] = {
    "case": "case",
    "weather": "weather",
    "willingness": "willingness",
    "seed": "seed (set by the grid from base_seed and replicate)",
    "n_evs": "n_evs",
    "fleet__n_evs": "n_evs",
}
#: Cases in which the riders' willingness to share changes the run.
_SHARING_CASES: tuple[str, ...] = ("case2",)
_ID_LENGTH = 12


def _canonical_json(obj: Any) -> str:
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), allow_nan=False)


def _freeze(name: str, value: Any) -> Any:
    """Check that an override value is JSON-able; lists become tuples (hashable)."""
    if value is None or isinstance(value, bool | int | str):
        return value
    if isinstance(value, float):
        if not math.isfinite(value):
            raise ValueError(f"override {name} = {value!r} is invalid: values must be finite.")
        return value
    if isinstance(value, np.generic):
        return _freeze(name, value.item())
    if isinstance(value, list | tuple):
        return tuple(_freeze(name, v) for v in value)
    raise ValueError(
        f"override {name} = {value!r} is invalid: use numbers, strings, booleans, None or "
        "lists of them (values must survive a JSON round trip so that run ids are stable)."
    )


def _thaw(value: Any) -> Any:
    if isinstance(value, tuple):
        return [_thaw(v) for v in value]
    return value


def derive_seed(base_seed: int, replicate: int, config: Mapping[str, Any] | None = None) -> int:
    """Seed of one run, from the sweep's base seed and the run's coordinates.

    Parameters
    ----------
    base_seed : int
        Entropy of the sweep (>= 0).
    replicate : int
        Replicate index of the run (>= 0): ``0 .. n_seeds - 1``.
    config : mapping, optional
        The run's other coordinates (JSON-able). ``None`` (common random
        numbers) gives every configuration the same seed for a replicate.

    Returns
    -------
    int
        A seed in ``[0, 2**32)`` from ``np.random.SeedSequence(base_seed,
        spawn_key=(replicate, *hash words))``.

    Raises
    ------
    ValueError
        If ``base_seed`` or ``replicate`` is negative.

    Examples
    --------
    >>> derive_seed(0, 3) == derive_seed(0, 3)
    True
    >>> derive_seed(0, 3) != derive_seed(0, 4)
    True
    """
    if int(base_seed) < 0:
        raise ValueError(f"base_seed = {base_seed!r} is invalid: seeds must be >= 0.")
    if int(replicate) < 0:
        raise ValueError(f"replicate = {replicate!r} is invalid: replicate indices are >= 0.")
    key: tuple[int, ...] = (int(replicate),)
    if config is not None:
        digest = hashlib.sha256(_canonical_json(dict(config)).encode()).digest()
        key += tuple(int.from_bytes(digest[i : i + 4], "little") for i in range(0, 16, 4))
    state = np.random.SeedSequence(int(base_seed), spawn_key=key).generate_state(1, np.uint32)
    return int(state[0])


@dataclass(frozen=True)
class RunSpec:
    """One run of a sweep: a point of the grid and its seed.

    Parameters
    ----------
    case : {"bau", "fossil", "case1", "case2"}
        Simulation case.
    weather : {"sunny", "cloudy_am", "cloudy_pm"}
        PV preset.
    willingness : float
        Share of riders willing to ride-share (case 2), in [0, 1].
    n_evs : int
        Fleet size [EVs].
    replicate : int
        Replicate index (0-based) within the configuration.
    seed : int
        Seed of the simulated run (usually :func:`derive_seed`).
    overrides : mapping or tuple of (str, value) pairs
        Any other :class:`~ridecharge.scenario.Scenario` field, as accepted by
        :func:`~ridecharge.scenario.paper_scenario` (``end_minute=420``,
        ``fast_charging=True``, ``incentives__beta_night=0.1``). Values must be
        JSON-able; stored sorted by name.
    demand : str, optional
        Demand file for :func:`simulate_run`: a demand CSV
        (:func:`ridecharge.demand.load_demand_csv`) or an NYC TLC trip-record
        ``.parquet`` (:func:`ridecharge.demand.load_tlc_parquet`, sub-sampled
        with the scenario's ``demand_seed``, or the run's seed if that is
        None). ``None``: the embedded synthetic day.
    demand_date : str, optional
        Day 0 (``YYYY-MM-DD``) of a TLC parquet demand (required for one).
    demand_sha256 : str, optional
        SHA-256 of the demand file's content, part of the run id (so editing
        the file in place gives new runs). Default: computed from the file
        (None if it does not exist).
    sample_fraction : float, optional
        Share of the TLC trips kept (default the paper's 1/8); parquet only.
    sampling : {"bernoulli", "paper-rounding"}, optional
        TLC sub-sampling rule (default ``"bernoulli"``, see
        :func:`ridecharge.demand.load_tlc_parquet`); parquet only.

    Attributes
    ----------
    run_id : str
        12 hex digits of the SHA-256 of :meth:`identity` (canonical JSON).

    Raises
    ------
    ValueError
        On an unknown case or weather, an out-of-range value, an override
        that is a grid axis, or a value that is not JSON-able.
    """

    case: str = "case1"
    weather: str = "sunny"
    willingness: float = 1.0
    n_evs: int = 100
    replicate: int = 0
    seed: int = 0
    overrides: tuple[tuple[str, Any], ...] = ()
    demand: str | None = None
    demand_date: str | None = None
    demand_sha256: str | None = None
    sample_fraction: float | None = None
    sampling: str | None = None
    run_id: str = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if self.case not in CASES:
            raise ValueError(f"case = {self.case!r} is invalid: choose one of {CASES}.")
        if self.weather not in WEATHERS:
            raise ValueError(f"weather = {self.weather!r} is invalid: choose one of {WEATHERS}.")
        w = float(self.willingness)
        if not 0.0 <= w <= 1.0:
            raise ValueError(f"willingness = {self.willingness!r} is invalid: a share in [0, 1].")
        object.__setattr__(self, "willingness", w)
        for name in ("n_evs", "replicate", "seed"):
            value = getattr(self, name)
            if isinstance(value, bool) or int(value) != value or int(value) < 0:
                raise ValueError(f"{name} = {value!r} is invalid: expected an integer >= 0.")
            object.__setattr__(self, name, int(value))
        items = self.overrides.items() if isinstance(self.overrides, Mapping) else self.overrides
        frozen: dict[str, Any] = {}
        for pair in items:
            name, value = pair
            if not isinstance(name, str):
                raise ValueError(f"override name {name!r} is invalid: names are strings.")
            if name in _AXES:
                raise ValueError(
                    f"override {name!r} is a grid axis: set RunSpec.{_AXES[name]} instead.")
            if name in frozen:
                raise ValueError(f"override {name!r} is given twice.")
            frozen[name] = _freeze(name, value)
        object.__setattr__(self, "overrides", tuple(sorted(frozen.items())))
        if self.demand is not None:
            object.__setattr__(self, "demand", str(self.demand))
            if _is_parquet(self.demand) and self.demand_date is None:
                raise ValueError(f"demand = {self.demand!r} is a TLC parquet file: give "
                                 "demand_date='YYYY-MM-DD' (day 0 of the window).")
            if self.demand_sha256 is None:
                object.__setattr__(self, "demand_sha256", file_sha256(self.demand))
        elif self.demand_sha256 is not None:
            raise ValueError("demand_sha256 is set without a demand file.")
        if (self.sample_fraction is not None or self.sampling is not None) and not (
                self.demand is not None and _is_parquet(self.demand)):
            raise ValueError("sample_fraction and sampling apply to a TLC parquet demand only.")
        if self.sample_fraction is not None:
            fraction = float(self.sample_fraction)
            if not (math.isfinite(fraction) and 0.0 < fraction <= 1.0):
                raise ValueError(f"sample_fraction = {self.sample_fraction!r} is invalid: a "
                                 "share in (0, 1], e.g. 0.125.")
            object.__setattr__(self, "sample_fraction", fraction)
        if self.sampling is not None and self.sampling not in SAMPLING_METHODS:
            raise ValueError(f"sampling = {self.sampling!r} is invalid: choose one of "
                             f"{SAMPLING_METHODS}.")
        if self.demand_date is not None:
            try:
                date = _dt.date.fromisoformat(str(self.demand_date)).isoformat()
            except ValueError:
                raise ValueError(f"demand_date = {self.demand_date!r} is invalid: use "
                                 "YYYY-MM-DD, e.g. 2022-03-01.") from None
            object.__setattr__(self, "demand_date", date)
        digest = hashlib.sha256(_canonical_json(self.identity()).encode()).hexdigest()
        object.__setattr__(self, "run_id", digest[:_ID_LENGTH])

    def config(self) -> dict[str, Any]:
        """Coordinates without replicate and seed (JSON-able): one table cell."""
        out = {
            "case": self.case,
            "weather": self.weather,
            "willingness": self.willingness,
            "n_evs": self.n_evs,
            "overrides": {k: _thaw(v) for k, v in self.overrides},
        }
        # Only when set, so that the ids of runs on the embedded demand never change.
        if self.demand is not None:
            out["demand"] = self.demand
        for name in ("demand_date", "demand_sha256", "sample_fraction", "sampling"):
            if getattr(self, name) is not None:
                out[name] = getattr(self, name)
        return out

    def identity(self) -> dict[str, Any]:
        """What the run id hashes: :meth:`config` plus the seed."""
        return {**self.config(), "seed": self.seed}

    @property
    def overrides_json(self) -> str:
        """Canonical JSON of the overrides (the ``overrides`` result column)."""
        return _canonical_json({k: _thaw(v) for k, v in self.overrides})

    def scenario(self) -> Any:
        """The :class:`~ridecharge.scenario.Scenario` of this run.

        Raises
        ------
        gnep.exceptions.InvalidInputError
            If an override names no scenario field or has an invalid value.
        """
        return paper_scenario(
            self.case, self.weather, self.willingness,
            seed=self.seed, fleet__n_evs=self.n_evs, **{k: _thaw(v) for k, v in self.overrides},
        )  # fmt: skip

    def to_row(self) -> dict[str, Any]:
        """Spec columns (:data:`SPEC_COLUMNS`) of a result row."""
        return {
            "run_id": self.run_id,
            "case": self.case,
            "weather": self.weather,
            "willingness": self.willingness,
            "n_evs": self.n_evs,
            "replicate": self.replicate,
            "seed": self.seed,
            "overrides": self.overrides_json,
            "demand": self.demand,
            "demand_date": self.demand_date,
            "demand_sha256": self.demand_sha256,
            "sample_fraction": self.sample_fraction,
            "sampling": self.sampling,
        }

    @classmethod
    def from_row(cls, row: Mapping[str, Any]) -> RunSpec:
        """Inverse of :meth:`to_row` (and of the JSON in ``failed/``)."""
        overrides = row.get("overrides") or "{}"
        if isinstance(overrides, str):
            overrides = json.loads(overrides)
        return cls(
            case=str(row["case"]), weather=str(row["weather"]),
            willingness=float(row["willingness"]), n_evs=int(row["n_evs"]),
            replicate=int(row["replicate"]), seed=int(row["seed"]), overrides=overrides,
            demand=_optional_str(row.get("demand")),
            demand_date=_optional_str(row.get("demand_date")),
            demand_sha256=_optional_str(row.get("demand_sha256")),
            sample_fraction=_optional_float(row.get("sample_fraction")),
            sampling=_optional_str(row.get("sampling")),
        )  # fmt: skip


def _optional_str(value: Any) -> str | None:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return None
    return str(value)


def _optional_float(value: Any) -> float | None:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return None
    return float(value)


def file_sha256(path: str | Path) -> str | None:
    """SHA-256 (hex) of a file's content; None if it is not a file.

    Cached by path, size and modification time, so the specs of a sweep
    hash their shared demand file once.
    """
    try:
        st = os.stat(path)
    except OSError:
        return None
    return _sha256_of(str(path), st.st_size, st.st_mtime_ns)


@functools.lru_cache(maxsize=64)
def _sha256_of(path: str, size: int, mtime_ns: int) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def _is_parquet(path: str) -> bool:
    return Path(path).suffix.lower() in (".parquet", ".pq")


def _as_tuple(name: str, values: Any) -> tuple[Any, ...]:
    if isinstance(values, str | int | float):
        return (values,)
    out = tuple(values)
    if not out:
        raise ValueError(f"{name} = {values!r} is invalid: give at least one value.")
    return out


def check_n_seeds(n_seeds: int) -> int:
    """Check the replicates per configuration that a grid builder was given.

    Parameters
    ----------
    n_seeds : int
        Replicates per configuration.

    Returns
    -------
    int
        ``n_seeds``.

    Raises
    ------
    ValueError
        Unless ``n_seeds`` is an integer ``>= 1`` (a bool is not a count).
    """
    if isinstance(n_seeds, bool) or not isinstance(n_seeds, int) or n_seeds < 1:
        raise ValueError(f"n_seeds = {n_seeds!r} is invalid: expected an integer >= 1.")
    return n_seeds


def make_grid(
    cases: str | Sequence[str] = ("case1",),
    weathers: str | Sequence[str] = ("sunny",),
    willingness: float | Sequence[float] = (1.0,),
    fleet_sizes: int | Sequence[int] = (100,),
    seeds: int | Sequence[int] = 1,
    *,
    base_seed: int = 0,
    vary: Mapping[str, Sequence[Any]] | None = None,
    fixed: Mapping[str, Any] | None = None,
    common_random_numbers: bool = True,
    demand: str | None = None,
    demand_date: str | None = None,
    sample_fraction: float | None = None,
    sampling: str | None = None,
    validate: bool = True,
) -> list[RunSpec]:
    """Cartesian grid of runs.

    Parameters
    ----------
    cases, weathers, willingness, fleet_sizes
        Values of each axis (a single value is allowed). ``willingness`` is a
        share in [0, 1]; it is kept only for ride-sharing cases (case 2), the
        other cases get willingness 0 and are not repeated per value.
    seeds : int or sequence of int
        ``n`` for replicates ``0 .. n-1``, or explicit replicate indices.
    base_seed : int
        Entropy of the per-run seeds (:func:`derive_seed`).
    vary : mapping of str to sequence, optional
        More axes over any scenario field (``{"fast_charging": [False, True]}``).
    fixed : mapping of str to value, optional
        Scenario fields set in every run (``{"end_minute": 720}``).
    common_random_numbers : bool
        Replicate ``r`` gets the same seed in every configuration (default);
        ``False`` mixes the configuration into the seed.
    demand, demand_date : str, optional
        Demand file for every run (see :class:`RunSpec`); its content hash
        is part of every run id.
    sample_fraction, sampling : optional
        TLC sub-sampling of a parquet ``demand`` (see :class:`RunSpec`).
    validate : bool
        Build each configuration's scenario once, so a bad override fails
        here rather than in every worker.

    Returns
    -------
    list of RunSpec
        Configuration-major order (all replicates of a configuration
        together), without duplicates.

    Raises
    ------
    ValueError
        On an empty axis or an invalid coordinate.
    FileNotFoundError
        With ``validate``, if ``demand`` is not a file.
    gnep.exceptions.InvalidInputError
        With ``validate``, if a scenario field or value is invalid or the
        window is longer than :data:`ridecharge.inputs.MAX_WINDOW_MINUTES`.

    Examples
    --------
    >>> specs = make_grid(["case1", "case2"], "sunny", [1.0, 0.5], seeds=3)
    >>> len(specs)  # case1 once (willingness unused) + case2 at 2 shares, x 3 seeds
    9
    """
    replicates = tuple(range(seeds)) if isinstance(seeds, int) else _as_tuple("seeds", seeds)
    vary = dict(vary or {})
    fixed = dict(fixed or {})
    both = sorted(set(vary) & set(fixed))
    if both:
        raise ValueError(f"vary and fixed both set {both}: give each field in one of them.")
    vary_names = sorted(vary)
    vary_values = [_as_tuple(f"vary[{n!r}]", vary[n]) for n in vary_names]
    combos: list[dict[str, Any]] = [{}]
    for name, values in zip(vary_names, vary_values, strict=True):
        combos = [{**c, name: v} for c in combos for v in values]
    if validate and demand is not None and not Path(demand).is_file():
        raise FileNotFoundError(f"demand = {demand!r}: no such file; give a demand CSV or a "
                                "TLC .parquet file (or None for the embedded synthetic day).")
    specs: dict[str, RunSpec] = {}
    validated: set[str] = set()
    for case in _as_tuple("cases", cases):
        shares = _as_tuple("willingness", willingness) if case in _SHARING_CASES else (0.0,)
        for weather in _as_tuple("weathers", weathers):
            for share in shares:
                for n_evs in _as_tuple("fleet_sizes", fleet_sizes):
                    for combo in combos:
                        overrides = {**fixed, **combo}
                        template = RunSpec(case, weather, share, n_evs, 0, 0,
                                           tuple(overrides.items()),
                                           demand, demand_date, None, sample_fraction,
                                           sampling)  # fmt: skip
                        key = _canonical_json(template.config())
                        if validate and key not in validated:
                            scenario = template.scenario()
                            check_window(scenario.start_minute, scenario.end_minute)
                            validated.add(key)
                        config = None if common_random_numbers else template.config()
                        for r in replicates:
                            spec = dataclasses.replace(
                                template, replicate=int(r),
                                seed=derive_seed(base_seed, int(r), config))  # fmt: skip
                            specs.setdefault(spec.run_id, spec)
    return list(specs.values())
