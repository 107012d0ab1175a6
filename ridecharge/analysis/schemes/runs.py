"""Running the schemes: slot instances collected from simulated days or drawn at random.

:class:`SlotComparisonRun` simulates a day, collects each
:class:`~ridecharge.slot.SlotInstance` through ``simulate(on_slot=...)`` and
re-solves it with every scheme (:func:`compare_instance`);
:func:`comparison_grid` and :func:`load_slot_rows` make and read its sweep.
:func:`stress_instances` and :func:`compare_stress` do the same on random
slots whose loss targets take both signs; :func:`day_grid` is the whole-day
sweep with each scheme set through the scenario.
"""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pandas as pd

from ridecharge.analysis.schemes.definitions import DAY_CONFIGS, SCHEMES, Scheme
from ridecharge.analysis.schemes.interleaving import crossed_start, interleaving_check
from ridecharge.analysis.sweep import RunSpec, flat_summary
from ridecharge.analysis.table import TableConfig, table_grid

if TYPE_CHECKING:
    from ridecharge.slot import SlotInstance, SlotResult

__all__ = [
    "SlotComparisonRun",
    "compare_instance",
    "compare_stress",
    "comparison_grid",
    "day_grid",
    "load_slot_rows",
    "stress_instances",
]


def _negative_loss(instance: SlotInstance) -> bool:
    """Some station with a charge request has ``L_s < 0`` (the PUC deters)."""
    if instance.n_charges == 0:
        return False
    stations = np.unique(instance.charge_station)
    return bool((instance.loss_target[stations] < 0).any())


def _dispatch(result: SlotResult) -> np.ndarray:
    return np.concatenate([result.ride_ev, result.charge_ev])


def compare_instance(
    instance: SlotInstance,
    schemes: Sequence[Scheme] = SCHEMES,
    *,
    maxiter: int = 50,
    merit: bool = False,
    check_cycles: bool = True,
    ev_player: bool = True,
) -> list[dict[str, Any]]:
    """Solve one slot with every scheme and tabulate the outcomes.

    Parameters
    ----------
    instance : ridecharge.slot.SlotInstance
        The slot.
    schemes : sequence of Scheme
        The first is the reference of ``same_dispatch``.
    maxiter : int
        Sweeps per scheme.
    merit : bool
        Also compute Fukushima's merit of each dispatched point (one QP per
        scheme).
    check_cycles : bool
        Run :func:`interleaving_check` on every Jacobi cycle.
    ev_player : bool
        As in :func:`ridecharge.slot.solve_slot`. The other options are
        :func:`~ridecharge.slot.solve_slot`'s defaults: the paper's game
        (squared PUC loss, start ``x(0) = RSP(y(0))``).

    Returns
    -------
    list of dict
        One row per scheme: ``scheme``, ``n_evs``, ``n_rides``,
        ``n_charges``, ``n_charge_pairs``, ``negative_loss``, ``nit``,
        ``status``, ``cycle_length`` (0: none), ``ni_gap``, ``gain_rsp``,
        ``gain_evs``, ``gain_puc``, ``violation``, ``scale``, ``certified``,
        ``merit`` and ``merit_tol`` (nan unless ``merit``), ``merit_zero``,
        ``same_dispatch`` (assignment equal to the reference's),
        ``moved_from_start`` (assignment differs from ``x(0) = RSP(clip(w),
        0)``, the RSP's answer before any charge incentive) and
        ``cycle_kind`` (:data:`CYCLE_KINDS`; ``""`` for Gauss–Seidel and
        unchecked cycles).
    """
    rows: list[dict[str, Any]] = []
    reference: np.ndarray | None = None
    common = {
        "n_evs": instance.n_evs,
        "n_rides": instance.n_rides,
        "n_charges": instance.n_charges,
        "n_charge_pairs": int(np.count_nonzero(instance.charge_feasible)),
        "negative_loss": _negative_loss(instance),
    }
    from ridecharge.slot import slot_start

    start = slot_start(instance, ev_player=ev_player)[0]
    for scheme in schemes:
        result = scheme.solve(instance, maxiter=maxiter, certificate="merit" if merit else "ni",
                              ev_player=ev_player)  # fmt: skip
        dispatch = _dispatch(result)
        if reference is None:
            reference = dispatch
        kind = ""
        if scheme.method == "jacobi":
            kind = "none"
            if result.status == "cycle" and check_cycles:
                kind = interleaving_check(instance, proximal=scheme.proximal,
                                          damping=scheme.damping, maxiter=maxiter,
                                          ev_player=ev_player).kind  # fmt: skip
        value = math.nan if result.merit is None else float(result.merit)
        merit_tol = math.nan if result.merit_tol is None else float(result.merit_tol)
        rows.append({
            "scheme": scheme.name, **common,
            "nit": int(result.nit), "status": result.status,
            "cycle_length": int(result.cycle_length or 0),
            "ni_gap": float(result.ni_gap), "gain_rsp": float(result.ni_gains["rsp"]),
            "gain_evs": float(result.ni_gains["evs"]), "gain_puc": float(result.ni_gains["puc"]),
            "violation": float(result.violation), "scale": float(result.scale),
            "certified": bool(result.certified),
            "merit": value, "merit_tol": merit_tol,
            "merit_zero": bool(result.merit_zero) if merit else False,
            "same_dispatch": bool(np.array_equal(dispatch, reference)),
            "moved_from_start": not np.array_equal(dispatch, start),
            "cycle_kind": kind,
        })  # fmt: skip
    return rows


@dataclass(frozen=True)
class SlotComparisonRun:
    """Run function of the per-slot comparison (picklable, for :func:`run_sweep`).

    Simulates the spec's day with its scenario (the paper's scheme unless
    overridden), collects every slot instance through ``on_slot``, and
    re-solves each with every scheme (:func:`compare_instance`). The
    re-solves play the paper's game; scenario overrides of the authors'-code
    options (``puc_loss``, ``fixed_passes``, ``slot_start``,
    ``rsp_variant``) change only the simulated day, and
    ``reference_reproduced`` then counts fewer slots than
    ``slots_compared``.

    Parameters
    ----------
    schemes : tuple of Scheme
        Compared schemes (the first is the reference).
    merit_slots : int
        Slots per run, drawn without replacement with
        ``np.random.default_rng(spec.seed)``, whose dispatched points also get
        the merit (each costs one QP per scheme).
    maxiter : int
        Sweeps per scheme.

    Raises
    ------
    ValueError
        If ``schemes`` is empty or ``merit_slots < 0``.
    """

    schemes: tuple[Scheme, ...] = SCHEMES
    merit_slots: int = 40
    maxiter: int = 50

    #: Version of the per-slot table's columns (part of :meth:`key`).
    FORMAT = 1

    def __post_init__(self) -> None:
        if not self.schemes:
            raise ValueError("SlotComparisonRun.schemes is empty: give at least one Scheme.")
        if self.merit_slots < 0:
            raise ValueError(f"SlotComparisonRun.merit_slots = {self.merit_slots!r} is "
                             "invalid: need >= 0.")  # fmt: skip
        object.__setattr__(self, "schemes", tuple(self.schemes))

    def key(self) -> str:
        """12 hex digits identifying the settings (results of other settings are not reused)."""
        import hashlib

        settings = {"format": self.FORMAT, "merit_slots": self.merit_slots,
                    "maxiter": self.maxiter,
                    "schemes": [dataclasses.asdict(s) for s in self.schemes]}  # fmt: skip
        text = json.dumps(settings, sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()[:12]

    def __call__(self, spec: RunSpec) -> tuple[dict[str, Any], pd.DataFrame]:
        """Simulate ``spec`` and compare the schemes on each of its slots.

        Parameters
        ----------
        spec : RunSpec
            The day run.

        Returns
        -------
        metrics : dict
            The run's flattened summary plus ``slots_compared`` and
            ``reference_reproduced`` (slots where re-solving with the first
            scheme gave the simulation's own assignment and status).
        slots : DataFrame
            One row per slot and scheme: :func:`compare_instance` columns
            plus ``minute`` and ``merit_sampled`` (empty when the case has
            no incentives, e.g. BAU).
        """
        from ridecharge.simulation import simulate

        collected: list[tuple[int, SlotInstance, SlotResult]] = []
        scenario = spec.scenario()
        result = simulate(scenario,
                          on_slot=lambda minute, inst, res: collected.append((minute, inst, res)))
        rng = np.random.default_rng(spec.seed)
        n_merit = min(self.merit_slots, len(collected))
        sampled = set(rng.choice(len(collected), size=n_merit, replace=False).tolist())
        frames: list[dict[str, Any]] = []
        reproduced = 0
        incentives = scenario.issues_charge_requests
        ev_player = not scenario.autonomous_fleet
        for i, (minute, instance, own) in enumerate(collected):
            if not incentives:
                continue
            rows = compare_instance(instance, self.schemes, maxiter=self.maxiter,
                                    merit=i in sampled, ev_player=ev_player)  # fmt: skip
            first = self.schemes[0].solve(instance, maxiter=self.maxiter, certificate="none",
                                          ev_player=ev_player)  # fmt: skip
            reproduced += int(first.status == own.status
                              and np.array_equal(_dispatch(first), _dispatch(own)))
            for row in rows:
                frames.append({"minute": int(minute), "merit_sampled": i in sampled, **row})
        metrics = flat_summary(result.summary())
        metrics["reference_reproduced"] = reproduced
        metrics["slots_compared"] = len(collected) if incentives else 0
        return metrics, pd.DataFrame(frames)


def comparison_grid(
    n_seeds: int = 5,
    *,
    configs: Sequence[TableConfig] = DAY_CONFIGS,
    base_seed: int = 0,
    fixed: Mapping[str, Any] | None = None,
) -> list[RunSpec]:
    """Runs of the per-slot comparison: each configuration x ``n_seeds``.

    Parameters
    ----------
    n_seeds : int
        Replicates per configuration.
    configs : sequence of TableConfig
        Day configurations (default :data:`DAY_CONFIGS`).
    base_seed : int
        Entropy of the seeds (:func:`ridecharge.analysis.sweep.derive_seed`).
    fixed : mapping, optional
        Scenario overrides of every run (``{"end_minute": 480}``).

    Returns
    -------
    list of RunSpec

    Raises
    ------
    ValueError
        If ``n_seeds < 1``.
    """
    # the rows of Table 2's grid, at the default fleet of 100 EVs
    return table_grid(n_seeds, base_seed=base_seed, fixed=dict(fixed or {}), configs=configs)


def _config_label(case: str, weather: str, willingness: float) -> str:
    return TableConfig(case, weather, willingness if case == "case2" else 0.0).label


def load_slot_rows(results_dir: str | Path, specs: Sequence[RunSpec]) -> pd.DataFrame:
    """The per-slot rows of a comparison sweep, with ``config``, ``replicate``, ``seed``.

    Parameters
    ----------
    results_dir : str or Path
        Results folder of :func:`run_sweep` with :class:`SlotComparisonRun`.
    specs : sequence of RunSpec
        The sweep's specs (runs without a stored table are left out).

    Returns
    -------
    DataFrame
    """
    frames = []
    for spec in specs:
        path = Path(results_dir) / "series" / f"{spec.run_id}.parquet"
        if not path.is_file():
            continue
        frame = pd.read_parquet(path)
        frame.insert(0, "config", _config_label(spec.case, spec.weather, spec.willingness))
        frame.insert(1, "replicate", spec.replicate)
        frame.insert(2, "seed", spec.seed)
        frames.append(frame)
    if not frames:
        return pd.DataFrame()
    return pd.concat(frames, ignore_index=True)


def stress_instances(n: int, seed: int = 0, *, n_evs: int = 30, n_rides: int = 6,
                     n_charges: int = 6, loss_range: tuple[float, float] = (-2.0, 2.0)) -> list[SlotInstance]:
    """Random slots with loss targets of both signs, where Algorithm 1 can cycle.

    Parameters
    ----------
    n : int
        Number of instances.
    seed : int
        Seed of :func:`ridecharge.slot.random_slot_instance`'s generator.
    n_evs, n_rides, n_charges : int
        Slot size.
    loss_range : (float, float)
        ``L_s ~ U(*loss_range)`` [USD]; the paper's slots have ``L_s >= 0``
        almost always (see the ``negative_loss`` column).

    Returns
    -------
    list of ridecharge.slot.SlotInstance
        Continuous costs ``U(0, 2)`` (no ties), charge density 0.4.
    """
    from ridecharge.slot import random_slot_instance

    rng = np.random.default_rng(seed)
    return [random_slot_instance(rng, n_evs=n_evs, n_rides=n_rides, n_charges=n_charges,
                                 integer_costs=False, charge_density=0.4, loss_range=loss_range)
            for _ in range(n)]  # fmt: skip


def compare_stress(instances: Sequence[SlotInstance], schemes: Sequence[Scheme] = SCHEMES, *,
                   maxiter: int = 50, merit_every: int = 10) -> pd.DataFrame:
    """Per-slot rows of :func:`compare_instance` on given (stress) instances.

    Every ``merit_every``-th instance also gets the merit (0: none). Each
    row also holds ``crossed_kind``: :func:`interleaving_check` of undamped
    Jacobi from :func:`crossed_start` (scheme rows of plain Jacobi only,
    ``""`` elsewhere), to show whether a start off ``x(0) = RSP(y(0))``
    produces artefact cycles.

    Returns
    -------
    DataFrame
        With an ``instance`` column (index in ``instances``).
    """
    rows = []
    for i, instance in enumerate(instances):
        merit = bool(merit_every) and i % merit_every == 0
        for row in compare_instance(instance, schemes, maxiter=maxiter, merit=merit):
            scheme = next(s for s in schemes if s.name == row["scheme"])
            crossed = ""
            if scheme.method == "jacobi" and scheme.plain:
                crossed = interleaving_check(instance, crossed_start(instance),
                                             maxiter=maxiter).kind
            rows.append({"instance": i, "merit_sampled": merit, **row, "crossed_kind": crossed})
    return pd.DataFrame(rows)


def day_grid(
    n_seeds: int = 5,
    *,
    schemes: Sequence[Scheme] = SCHEMES,
    configs: Sequence[TableConfig] = DAY_CONFIGS,
    base_seed: int = 0,
    fixed: Mapping[str, Any] | None = None,
) -> list[RunSpec]:
    """Whole-day runs with each scheme set through the scenario fields.

    Parameters
    ----------
    n_seeds : int
        Replicates per configuration and scheme (common random numbers:
        replicate ``r`` has the same seed for every scheme, so differences
        are paired).
    schemes, configs : sequences
        Schemes (:meth:`Scheme.overrides`) and day configurations.
    base_seed : int
        Entropy of the seeds.
    fixed : mapping, optional
        Further scenario overrides of every run.

    Returns
    -------
    list of RunSpec

    Raises
    ------
    ValueError
        If ``n_seeds < 1`` or ``fixed`` sets a scheme field.
    """
    fixed = dict(fixed or {})
    clash = sorted(set(fixed) & set(SCHEMES[0].overrides()))
    if clash:
        raise ValueError(f"fixed sets {clash}: these fields are the compared schemes.")
    specs: list[RunSpec] = []
    for scheme in schemes:
        specs += comparison_grid(n_seeds, configs=configs, base_seed=base_seed,
                                 fixed={**fixed, **scheme.overrides()})  # fmt: skip
    return specs
