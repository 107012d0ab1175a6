"""The :class:`Scenario` dataclass: the top-level run settings and their checks.

A :class:`Scenario` holds every parameter of one simulated run: the case,
weather, window and seeds, the switches of the per-slot game and of the
authors' implementation choices, and the five nested groups of
:mod:`ridecharge.scenario.groups`. Its ``__post_init__`` validates every
field (a mapping given for a group is built into the group's class);
:meth:`Scenario.replace` resolves the keyword overrides; the (de)serializing
methods delegate to :mod:`ridecharge.scenario.serialize`. Named presets live
in :mod:`ridecharge.scenario.presets`.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

from gnep.exceptions import InvalidInputError
from ridecharge.scenario._checks import (
    _as_bool,
    _as_choice,
    _as_float,
    _as_int,
    _fail,
    _field_names,
)
from ridecharge.scenario.choices import (
    CASES,
    CERTIFICATES,
    PUC_LOSSES,
    RSP_VARIANTS,
    SHARING_RULES,
    SLOT_METHODS,
    SLOT_STARTS,
    TIE_BREAKS,
    WEATHERS,
)
from ridecharge.scenario.groups import (
    PARAMETER_GROUPS,
    ChargingParams,
    FleetParams,
    IncentiveSchedule,
    InputParams,
    StationParams,
)
from ridecharge.scenario.serialize import (
    _build,
    _labels_to_indices,
    _read_toml,
    _to_dict,
    _write_toml,
)

__all__ = ["Scenario"]


@dataclass(frozen=True)
class Scenario:
    """All parameters of one simulated run (SPEC "The case study").

    Parameters
    ----------
    case : {"bau", "fossil", "case1", "case2"}
        BAU (rides only, cost-only assignment, low EVs grid-charge), fossil
        fleet (no energy limits, no incentives), case 1 (ride + charge
        requests, Algorithm 1), case 2 (case 1 + ride-sharing).
    weather : {"sunny", "cloudy_am", "cloudy_pm"}
        PV preset used when :func:`~ridecharge.simulation.simulate` gets no
        profile.
    willingness : float
        Probability that a rider is willing to share (case 2), in [0, 1].
    seed : int
        Seed of the run's :class:`numpy.random.SeedSequence`.
    start_minute, end_minute : int
        Simulated absolute minutes ``[start_minute, end_minute)`` [min]
        (default 06:00 to 24:15 of day 0).
    fleet, charging, stations, incentives, inputs
        Nested parameter groups (see their classes).
    bernoulli_gate : bool
        Charge requests at minute t also need a Bernoulli(pv(t)) draw to pass
        (one draw per minute shared by all stations; authors' runs: on).
    compliance_probability : float
        Probability that an assigned EV accepts its assignment (1: always).
    redispatch_declined : bool
        A declined ride is offered again in the next minute (else missed).
    autonomous_fleet : bool
        No EV incentive player (ride incentives fixed at 0).
    interrupt_charging : bool
        Charging EVs are ride candidates and stop charging when assigned.
    sharing_rule : {"detour", "first_half", "authors"}
        Ride-sharing pickup rule (see :func:`ridecharge.fleet.sharing_pickup`):
        ours (pickups ahead free, back to the area being left for ``2e <= 4``
        min) or the authors' code's (only in the first half of the current
        edge, and only if the new rider's pickup path followed by the trip is
        the EV's remaining route exactly) or the authors' code's as issue 12
        describes it (``"authors"``: any EV holding a ride, within half an
        edge of its last move, takes riders where it is; see
        :data:`AUTHORS_CODE`).
    max_detour_minutes : float
        Largest extra time a shared pickup may cost [min] (paper: 4).
    edge_minutes : int
        Minutes to cross one edge [min] (paper: 10).
    network_edges : tuple of (int, int) or None
        Undirected edges (0-based areas) of a custom network; ``None`` is the
        paper's 9-area graph.
    demand_seed : int
        Seed of the embedded synthetic demand.
    demand_from_seed : bool
        Derive the synthetic demand's seed from ``seed`` instead (a new demand
        day per Monte Carlo seed).
    demand_end_minute : int or None
        End (exclusive, absolute minute) of the embedded synthetic demand.
        ``None``: ``end_minute`` cut back to the last midnight inside the
        window (the default 06:00-24:15 run has requests 06:00-24:00, like the
        paper's TLC day, and 15 minutes for the last trips), or ``end_minute``
        when the window crosses no midnight.
    slot_method : {"gauss-seidel", "jacobi"}
        Best-response scheme of the per-slot game.
    slot_maxiter : int
        Iteration cap of the per-slot game.
    slot_tol : float
        Tolerance passed to :func:`ridecharge.slot.solve_slot`.
    certificate : {"ni", "merit", "none"}
        Per-slot certificate (always of the paper's game, see
        :func:`ridecharge.slot.solve_slot`).
    slot_proximal : float
        Proximal weight ``tau >= 0`` on the PUC's incentives (0: plain best
        responses, the paper's Algorithm 1).
    slot_damping : float
        Step ``theta in (0, 1]`` on the incentives (1: undamped, the paper's).
    puc_loss : {"squared", "linear"}
        PUC objective: the paper's ``sum_s (L_s - rho_s)^2`` or the authors'
        code's ``L_s c_RER - sum y_ij x_ij^2`` (see :data:`AUTHORS_CODE`).
    fixed_passes : int or None
        ``None``: iterate to the stop rule (paper); an integer ``n``: exactly
        ``n`` Gauss--Seidel passes, no convergence test, the last assignment
        dispatched (authors' code: 2). Overrides ``slot_maxiter``.
    slot_start : {"best-response", "uniform"}
        Start of Algorithm 1: ``x(0) = RSP(y(0))`` (SPEC) or the authors'
        fractional ``x(0) = 1 / n_evs`` on every feasible pair.
    rsp_variant : {"lexicographic", "padded-1e5"}
        RSP assignment: ours (SPEC, lexicographic big-M) or the authors'
        square-padded program with cost ``1e5`` on infeasible pairs and the
        ``1e4`` "unserved" threshold.
    charge_start_delay_minutes : int
        Minutes between the end of the fixed minutes at a PV station and the
        first charging minute [min] (0; the authors' code: 1).
    tie_break : {"index", "random"}
        Equal-cost assignments go to the lowest-index EV, or (``"random"``)
        the candidate EVs are put in a random order each minute, drawn from
        the run's own stream (seeded).
    count_last_charging_minute : bool
        Count the power of an EV's last (partial) charging minute in the
        station draw of the PV metrics (True); the authors' PL leaves it out.
        The energy itself is charged either way.
    round_surplus : bool
        Round the PV surplus to whole kW before dividing it by the request
        size (the authors' code); False: ``floor(surplus / unit)`` exactly.

    Raises
    ------
    gnep.exceptions.InvalidInputError
        If a field is invalid; the message names the field, the bad value
        and the fix.
    """

    case: str = "case1"
    weather: str = "sunny"
    willingness: float = 1.0
    seed: int = 0
    start_minute: int = 360
    end_minute: int = 1455
    fleet: FleetParams = field(default_factory=FleetParams)
    charging: ChargingParams = field(default_factory=ChargingParams)
    stations: StationParams = field(default_factory=StationParams)
    incentives: IncentiveSchedule = field(default_factory=IncentiveSchedule)
    inputs: InputParams = field(default_factory=InputParams)
    bernoulli_gate: bool = True
    compliance_probability: float = 1.0
    redispatch_declined: bool = False
    autonomous_fleet: bool = False
    interrupt_charging: bool = False
    sharing_rule: str = "detour"
    max_detour_minutes: float = 4.0
    edge_minutes: int = 10
    network_edges: tuple[tuple[int, int], ...] | None = None
    demand_seed: int = 0
    demand_from_seed: bool = False
    demand_end_minute: int | None = None
    slot_method: str = "gauss-seidel"
    slot_maxiter: int = 50
    slot_tol: float = 1e-9
    certificate: str = "ni"
    slot_proximal: float = 0.0
    slot_damping: float = 1.0
    puc_loss: str = "squared"
    fixed_passes: int | None = None
    slot_start: str = "best-response"
    rsp_variant: str = "lexicographic"
    charge_start_delay_minutes: int = 0
    tie_break: str = "index"
    count_last_charging_minute: bool = True
    round_surplus: bool = False

    def __post_init__(self) -> None:
        o = "Scenario"
        _as_choice(self, "case", o, CASES)
        _as_choice(self, "weather", o, WEATHERS)
        w = _as_float(self, "willingness", o)
        if not 0 <= w <= 1:
            _fail(f"{o}.willingness", w, "a probability in [0, 1] (e.g. 0.75 for 75 %).")
        if _as_int(self, "seed", o) < 0:
            _fail(f"{o}.seed", self.seed, "seeds must be >= 0.")
        start = _as_int(self, "start_minute", o)
        end = _as_int(self, "end_minute", o)
        if not 0 <= start < end:
            _fail(f"{o}.start_minute/end_minute", (start, end),
                  "need 0 <= start_minute < end_minute (absolute minutes, 0 = 00:00 day 0).")
        for name, cls in PARAMETER_GROUPS.items():
            value = getattr(self, name)
            if isinstance(value, Mapping):
                value = _build(cls, value, f"{o}.{name}")
                object.__setattr__(self, name, value)
            if not isinstance(value, cls):
                _fail(f"{o}.{name}", value, f"expected a {cls.__name__}.")
        for name in ("bernoulli_gate", "redispatch_declined", "autonomous_fleet",
                     "interrupt_charging"):
            _as_bool(self, name, o)
        c = _as_float(self, "compliance_probability", o)
        if not 0 <= c <= 1:
            _fail(f"{o}.compliance_probability", c, "a probability in [0, 1].")
        _as_choice(self, "sharing_rule", o, SHARING_RULES)
        if _as_float(self, "max_detour_minutes", o) < 0:
            _fail(f"{o}.max_detour_minutes", self.max_detour_minutes, "must be >= 0 min.")
        if _as_int(self, "edge_minutes", o) < 1:
            _fail(f"{o}.edge_minutes", self.edge_minutes, "must be a positive integer [min].")
        if self.network_edges is not None:
            try:
                edges = tuple((int(a), int(b)) for a, b in self.network_edges)
            except (TypeError, ValueError):
                _fail(f"{o}.network_edges", self.network_edges, "expected pairs of area indices.")
            if not edges or any(a < 0 or b < 0 or a == b for a, b in edges):
                _fail(f"{o}.network_edges", self.network_edges,
                      "expected a non-empty list of pairs of distinct non-negative areas.")
            object.__setattr__(self, "network_edges", edges)
        n_areas = self.n_areas
        if any(a >= n_areas for a in self.stations.areas):
            _fail(f"{o}.stations.areas", self.stations.areas,
                  f"station areas must be < the number of areas ({n_areas}).")
        if _as_int(self, "demand_seed", o) < 0:
            _fail(f"{o}.demand_seed", self.demand_seed, "seeds must be >= 0.")
        _as_bool(self, "demand_from_seed", o)
        if self.demand_end_minute is not None and not (
            start < _as_int(self, "demand_end_minute", o) <= end
        ):
            _fail(f"{o}.demand_end_minute", self.demand_end_minute,
                  "must lie in (start_minute, end_minute] (or None).")
        _as_choice(self, "slot_method", o, SLOT_METHODS)
        if _as_int(self, "slot_maxiter", o) < 1:
            _fail(f"{o}.slot_maxiter", self.slot_maxiter, "need at least one iteration.")
        if _as_float(self, "slot_tol", o) <= 0:
            _fail(f"{o}.slot_tol", self.slot_tol, "must be > 0.")
        _as_choice(self, "certificate", o, CERTIFICATES)
        if _as_float(self, "slot_proximal", o) < 0:
            _fail(f"{o}.slot_proximal", self.slot_proximal, "must be >= 0 (0: no proximal term).")
        if not 0 < _as_float(self, "slot_damping", o) <= 1:
            _fail(f"{o}.slot_damping", self.slot_damping, "must lie in (0, 1] (1: undamped).")
        _as_choice(self, "puc_loss", o, PUC_LOSSES)
        if self.fixed_passes is not None and _as_int(self, "fixed_passes", o) < 1:
            _fail(f"{o}.fixed_passes", self.fixed_passes,
                  "need at least one pass (or None: iterate to the stop rule).")
        _as_choice(self, "slot_start", o, SLOT_STARTS)
        _as_choice(self, "rsp_variant", o, RSP_VARIANTS)
        _as_choice(self, "tie_break", o, TIE_BREAKS)
        if _as_int(self, "charge_start_delay_minutes", o) < 0:
            _fail(f"{o}.charge_start_delay_minutes", self.charge_start_delay_minutes,
                  "must be >= 0 [min] (authors' code: 1).")
        _as_bool(self, "count_last_charging_minute", o)
        _as_bool(self, "round_surplus", o)

    # ------------------------------------------------------------------ derived
    @property
    def n_areas(self) -> int:
        """Number of areas of the network."""
        if self.network_edges is None:
            return 9
        return 1 + max(max(e) for e in self.network_edges)

    @property
    def n_minutes(self) -> int:
        """Number of simulated minutes."""
        return self.end_minute - self.start_minute

    @property
    def demand_window(self) -> tuple[int, int]:
        """Window ``[start, end)`` of the embedded synthetic demand [absolute min]."""
        if self.demand_end_minute is not None:
            return self.start_minute, self.demand_end_minute
        midnight = (self.end_minute // 1440) * 1440
        return self.start_minute, midnight if midnight > self.start_minute else self.end_minute

    @property
    def grid_charge_when_low(self) -> bool:
        """Whether low idle EVs grid-charge (explicit setting or case default)."""
        value = self.charging.grid_charge_when_low
        return self.case == "bau" if value is None else value

    @property
    def weather_label(self) -> str:
        """What the PV profile is: the weather preset, ``pvlib:<weather>`` or ``<file>:<column>``."""
        pv = self.inputs.pv
        if pv == "preset":
            return self.weather
        if pv == "pvlib":
            return f"pvlib:{self.weather}"
        return f"{Path(pv).name}:{self.inputs.pv_column}"

    @property
    def uses_energy(self) -> bool:
        """False for the fossil fleet (no energy limits, no charging)."""
        return self.case != "fossil"

    @property
    def issues_charge_requests(self) -> bool:
        """Case 1 and case 2 run the PUC's charge requests."""
        return self.case in ("case1", "case2")

    @property
    def ride_sharing(self) -> bool:
        """Case 2 enables ride-sharing."""
        return self.case == "case2"

    # ---------------------------------------------------------- (de)serialize
    def to_dict(self) -> dict[str, Any]:
        """Plain nested dict (TOML-ready: ``None`` values are left out).

        Areas are written as the paper's labels ``1..n`` (``stations.areas``,
        ``network_edges``), as every file shown to users; the dataclass
        holds 0-based indices. :meth:`from_dict` converts back.
        """
        return _to_dict(self)

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> Scenario:
        """Build from a nested mapping (as :meth:`to_dict` returns: area labels ``1..n``).

        Raises
        ------
        gnep.exceptions.InvalidInputError
            On an unknown key (named in the message), an area label below 1
            or an invalid value.
        """
        built: Scenario = _build(cls, _labels_to_indices(data), "Scenario", PARAMETER_GROUPS)
        return built

    def to_toml(self, path: str | Path) -> Path:
        """Write the scenario as TOML to ``path`` (atomically) and return the path."""
        return _write_toml(self.to_dict(), path)

    @classmethod
    def from_toml(cls, path: str | Path) -> Scenario:
        """Read a scenario from a TOML file (missing keys take defaults).

        Raises
        ------
        gnep.exceptions.InvalidInputError
            On an unknown key, an invalid value or malformed TOML.
        """
        return cls.from_dict(_read_toml(path))

    def replace(self, **changes: Any) -> Scenario:
        """Copy with changes (top-level, ``group__field`` or unique nested names).

        Raises
        ------
        gnep.exceptions.InvalidInputError
            On an unknown or ambiguous name, or an invalid value.
        """
        top: dict[str, Any] = {}
        nested: dict[str, dict[str, Any]] = {}
        top_names = {f.name for f in fields(Scenario)}
        for key, value in changes.items():
            if key in top_names:
                top[key] = value
                continue
            if "__" in key:
                group, _, name = key.partition("__")
                known = group in PARAMETER_GROUPS and name in _field_names(PARAMETER_GROUPS[group])
                if not known:
                    raise InvalidInputError(
                        f"unknown scenario option {key!r}: {group!r}.{name!r} does not exist.")
                nested.setdefault(group, {})[name] = value
                continue
            owners = [g for g, c in PARAMETER_GROUPS.items() if key in _field_names(c)]
            if len(owners) != 1:
                hint = "it is ambiguous" if owners else "no such field"
                raise InvalidInputError(
                    f"unknown scenario option {key!r} ({hint}); valid top-level options: "
                    f"{', '.join(sorted(top_names))}; nested ones as group__field.")
            nested.setdefault(owners[0], {})[key] = value
        for group, values in nested.items():
            base = top.get(group, getattr(self, group))
            top[group] = dataclasses.replace(base, **values)
        return dataclasses.replace(self, **top)
