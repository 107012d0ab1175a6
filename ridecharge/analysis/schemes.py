"""Best-response schemes compared slot by slot: does Algorithm 1 reach a Nash equilibrium?

The paper solves, at every minute, the three-player game RSP / EVs / PUC by
Gauss–Seidel best responses (Algorithm 1) and claims a Nash equilibrium at
every slot. This module checks that claim on our runs and compares the
schemes :func:`ridecharge.slot.solve_slot` offers (:data:`SCHEMES`):

1. **Per slot, identical instances** (:class:`SlotComparisonRun`,
   :func:`summarize_slots`): a day is simulated with the paper's scheme; every
   :class:`~ridecharge.slot.SlotInstance` is collected through
   ``simulate(on_slot=...)`` and re-solved by each scheme. Tabulated per
   scheme: sweeps, converged / cycled / maxiter shares, the Nikaido–Isoda gap
   of the dispatched point (quantiles), whether that point is certified
   (gap and violation ``<= 1e-8 * scale``), Fukushima's merit on a seeded
   sample of slots (:attr:`SlotComparisonRun.merit_slots` per run: the merit
   is one QP, about 12 ms a slot), and whether the scheme dispatches the same
   assignment as the paper's.
2. **Whole day** (:func:`day_grid`, :func:`summarize_days`): sweeps with each
   scheme set through the scenario fields ``slot_method``,
   ``slot_proximal``, ``slot_damping``; QoS and PL as mean with Student-t
   intervals over seeds, plus the paired difference to the paper's scheme
   (common random numbers: replicate ``r`` has the same seed in every
   scheme).
3. **The claim** (:func:`paper_claim`): in how many slots the point the
   paper's scheme dispatches is an equilibrium, and where it is not.
4. **Off the paper's data** (:func:`stress_instances`): random slots whose
   loss targets ``L_s`` take both signs. A negative ``L_s`` makes the PUC
   deter the EV assigned at its station; the RSP moves it elsewhere, the
   canonical PUC response (0 on unassigned pairs, SPEC) drops the deterrent,
   and the RSP moves back: Algorithm 1 cycles and dispatches a point that is
   not an equilibrium. Equilibria exist all the same: the PUC may keep a
   negative incentive on a pair it does not want assigned, at no cost to
   itself (its minimisers are not unique), and the proximal scheme, which
   leaves incentives on unassigned pairs where they were, finds such
   "threat" equilibria.

Jacobi versus Gauss–Seidel
--------------------------
The EVs' best response ``clip(w)`` does not depend on ``x``, so the game has
two effective blocks, the assignment ``x`` (RSP) and the charge incentives
``y`` (PUC). Undamped Jacobi from ``z(0) = (x(0), y(0))`` then splits into
two independent chains: ``x(0), y(1), x(2), y(3), ...`` is Gauss–Seidel with
the paper's order (PUC first) from ``x(0)``, and ``y(0), x(1), y(2), ...`` is
Gauss–Seidel with the RSP first from ``y(0)``. Jacobi iterate ``k`` takes its
blocks from the two runs::

    x_J(2n) = x_E(n),      y_J(2n) = y_O(n),
    x_J(2n+1) = x_O(n+1),  y_J(2n+1) = y_E(n+1)

(``E``: PUC first, ``O``: RSP first). If both runs converge to *different*
equilibria, Jacobi 2-cycles between points that mix their blocks: the cycle
is an artefact of the interleaving, not a sign that the game has no
equilibrium. :func:`interleaving_check` tests the identity on the solver's
iterates and classifies a Jacobi cycle (:data:`CYCLE_KINDS`). From the
SPEC's start ``x(0) = RSP(y(0))`` the RSP-first run reproduces ``x(0)`` in
its first step, so the two runs are the same run shifted by half a sweep:
undamped Jacobi then cannot produce an artefact 2-cycle, and each of its
cycles is a Gauss–Seidel cycle of half the length. Damping or a proximal
term couples the two chains (the new ``y`` depends on the old ``y``), and
the identity no longer holds.

Outputs of :func:`schemes_command` (``ridecharge schemes``): ``schemes.md``
(the findings, with the command), ``schemes.csv`` (per-slot summary),
``days.csv`` (whole-day QoS/PL), ``slots.csv`` (one row per slot and
scheme), ``stress.csv`` and the histograms ``nit_hist.png`` and
``gap_hist.png``.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from ridecharge.analysis.commands import (
    UsageError,
    add_sweep_options,
    check_at_least,
    command_line,
    failed_run_ids,
    output_folder,
    parse_overrides,
    run_command,
    run_main,
    sweep_options,
    write_text_atomic,
)
from ridecharge.analysis.sweep import RunSpec, load_results, make_grid, run_sweep
from ridecharge.analysis.table import TableConfig, mean_ci

__all__ = [
    "CYCLE_KINDS",
    "DAY_CONFIGS",
    "REFERENCE",
    "SCHEMES",
    "InterleavingCheck",
    "Scheme",
    "SlotComparisonRun",
    "add_schemes_arguments",
    "claim_sentence",
    "compare_instance",
    "compare_stress",
    "comparison_grid",
    "crossed_start",
    "day_grid",
    "interleaving_check",
    "load_slot_rows",
    "main_schemes",
    "paper_claim",
    "plot_histograms",
    "schemes_command",
    "stress_instances",
    "summarize_days",
    "summarize_slots",
    "to_markdown",
]


@dataclass(frozen=True)
class Scheme:
    """A best-response scheme of :func:`ridecharge.slot.solve_slot`.

    Parameters
    ----------
    name : str
        Label used in every table.
    method : {"gauss-seidel", "jacobi"}
        Sweep order.
    proximal : float, default 0.0
        Proximal weight on the PUC's incentives (``>= 0``).
    damping : float, default 1.0
        Step on the incentives, in ``(0, 1]``.

    Raises
    ------
    ValueError
        On an unknown method, a negative proximal weight or a damping
        outside ``(0, 1]``.
    """

    name: str
    method: str
    proximal: float = 0.0
    damping: float = 1.0

    def __post_init__(self) -> None:
        from ridecharge.slot import METHODS

        if self.method not in METHODS:
            raise ValueError(f"Scheme.method = {self.method!r} is invalid: choose one of {METHODS}.")
        if not (math.isfinite(self.proximal) and self.proximal >= 0):
            raise ValueError(f"Scheme.proximal = {self.proximal!r} is invalid: need >= 0.")
        if not 0 < self.damping <= 1:
            raise ValueError(f"Scheme.damping = {self.damping!r} is invalid: need 0 < damping <= 1.")

    @property
    def plain(self) -> bool:
        """Undamped, without proximal term (exact best responses)."""
        return self.proximal == 0.0 and self.damping == 1.0

    def overrides(self) -> dict[str, Any]:
        """Scenario fields that make a simulation use this scheme."""
        return {"slot_method": self.method, "slot_proximal": float(self.proximal),
                "slot_damping": float(self.damping)}  # fmt: skip

    def solve(self, instance: Any, *, maxiter: int = 50, certificate: str = "ni",
              incentives: bool = True, ev_player: bool = True) -> Any:
        """Solve one slot with this scheme (:func:`ridecharge.slot.solve_slot`)."""
        from ridecharge.slot import solve_slot

        return solve_slot(instance, method=self.method, proximal=self.proximal,
                          damping=self.damping, maxiter=maxiter, certificate=certificate,
                          incentives=incentives, ev_player=ev_player)  # fmt: skip


#: The compared schemes; the first is the paper's Algorithm 1 (the reference).
SCHEMES: tuple[Scheme, ...] = (
    Scheme("gauss-seidel", "gauss-seidel"),
    Scheme("jacobi", "jacobi"),
    Scheme("gauss-seidel proximal 0.5", "gauss-seidel", proximal=0.5),
    Scheme("jacobi damped 0.5", "jacobi", damping=0.5),
)
#: Name of the paper's scheme.
REFERENCE: str = SCHEMES[0].name
#: Day configurations of the comparison: case 1 sunny, case 2 sunny at 75 %.
DAY_CONFIGS: tuple[TableConfig, ...] = (
    TableConfig("case1", "sunny"),
    TableConfig("case2", "sunny", 0.75),
)
#: Kinds of a Jacobi cycle (:func:`interleaving_check`).
CYCLE_KINDS: tuple[str, ...] = ("none", "artefact", "inherited", "not-interleaved")

_QUANTILES = (0.5, 0.9, 0.99)


# ------------------------------------------------------------------ interleaving
@dataclass(frozen=True)
class InterleavingCheck:
    """Whether a Jacobi run is the interleaving of two Gauss–Seidel runs.

    Attributes
    ----------
    kind : str
        ``"none"`` (Jacobi did not cycle); ``"artefact"`` (it cycles, its
        iterates are the interleaving, and both Gauss–Seidel runs converge:
        the cycle alternates blocks of two equilibria); ``"inherited"``
        (interleaving, and a Gauss–Seidel run cycles: the Jacobi cycle is a
        Gauss–Seidel cycle); ``"not-interleaved"`` (the identity fails,
        e.g. with damping).
    interleaved : bool
        Every Jacobi iterate ``z_J(k)`` has the blocks the identity of the
        module docstring gives (within ``tol``), so every state of a Jacobi
        cycle is made of Gauss–Seidel iterates of the two player orders.
    jacobi_status, puc_first_status, rsp_first_status : str
        Statuses of the three :func:`gnep.solve` runs.
    jacobi_cycle_length : int or None
        Period of the Jacobi cycle.
    distinct_limits : bool
        The two Gauss–Seidel runs end at different points.
    jacobi_nit : int
        Jacobi sweeps.
    """

    kind: str
    interleaved: bool
    jacobi_status: str
    puc_first_status: str
    rsp_first_status: str
    jacobi_cycle_length: int | None
    distinct_limits: bool
    jacobi_nit: int


def _iterate(result: Any, n: int) -> np.ndarray:
    """Iterate ``n`` of a run, continued past its stop (constant or periodic)."""
    history = result.history
    last = len(history) - 1
    if n <= last:
        return history[n]
    if result.status == "cycle" and result.cycle_length:
        period = int(result.cycle_length)
        first = last - period
        return history[first + (n - first) % period]
    if result.status == "converged":
        return history[last]
    raise ValueError(f"iterate {n} is beyond a run that stopped with status {result.status!r}")


def interleaving_check(
    instance: Any,
    z0: np.ndarray | None = None,
    *,
    proximal: float = 0.0,
    damping: float = 1.0,
    maxiter: int = 50,
    tol: float = 1e-9,
    ev_player: bool = True,
) -> InterleavingCheck:
    """Test whether Jacobi on a slot is two interleaved Gauss–Seidel runs.

    Runs :func:`gnep.solve` on :func:`ridecharge.slot.slot_game` three times
    from the same start: Jacobi, Gauss–Seidel with the paper's order (PUC,
    EVs, RSP) and Gauss–Seidel with the RSP first (RSP, PUC, EVs), with the
    same proximal weight and damping on the incentive players, and checks the
    identity of the module docstring on every Jacobi iterate.

    Parameters
    ----------
    instance : ridecharge.slot.SlotInstance
        The slot (with at least one feasible pair).
    z0 : ndarray, optional
        Start in :func:`ridecharge.slot.slot_game`'s layout; default the
        SPEC's start ``(x(0) = RSP(y(0)), y(0) = (clip(w), 0))``.
    proximal, damping : float
        As in :func:`ridecharge.slot.solve_slot`.
    maxiter : int
        Sweeps of each run.
    tol : float
        Stop rule of the runs and tolerance of the block comparison
        (``tol * max(1, ||z||_inf)``).
    ev_player : bool
        As in :func:`ridecharge.slot.solve_slot` (``False``: autonomous
        fleet, no EV player).

    Returns
    -------
    InterleavingCheck

    Raises
    ------
    gnep.exceptions.InvalidInputError
        If the slot has no feasible pair or ``z0`` has the wrong shape.
    """
    import gnep
    from ridecharge.slot import slot_game, slot_start, slot_vector

    game = slot_game(instance, ev_player=ev_player)
    names = list(game.names)
    if z0 is None:
        z0 = slot_vector(instance, *slot_start(instance, ev_player=ev_player),
                         ev_player=ev_player)  # fmt: skip
    incentive = [name != "rsp" for name in names]
    options = {
        "tol": tol,
        "maxiter": maxiter,
        "proximal": [proximal if flag else 0.0 for flag in incentive],
        "damping": [damping if flag else 1.0 for flag in incentive],
        "keep_history": True,
    }
    puc_first = [names.index(n) for n in ("puc", "evs", "rsp") if n in names]
    rsp_first = [names.index(n) for n in ("rsp", "puc", "evs") if n in names]
    jac = gnep.solve(game, z0, "jacobi", **options)
    even = gnep.solve(game, z0, "gauss-seidel", order=puc_first, **options)
    odd = gnep.solve(game, z0, "gauss-seidel", order=rsp_first, **options)
    xs = game.slices[names.index("rsp")]
    is_x = np.zeros(game.n, dtype=bool)
    is_x[xs] = True

    def close(a: np.ndarray, b: np.ndarray) -> bool:
        return bool(np.max(np.abs(a - b), initial=0.0) <= tol * max(1.0, float(np.max(
            np.abs(a), initial=0.0))))  # fmt: skip

    interleaved = True
    for k, z in enumerate(jac.history):
        n = k // 2
        if k % 2 == 0:
            x_from, y_from = _iterate(even, n), _iterate(odd, n)
        else:
            x_from, y_from = _iterate(odd, n + 1), _iterate(even, n + 1)
        if not (close(z[is_x], x_from[is_x]) and close(z[~is_x], y_from[~is_x])):
            interleaved = False
            break
    distinct = not close(even.z, odd.z)
    if jac.status != "cycle":
        kind = "none"
    elif not interleaved:
        kind = "not-interleaved"
    elif even.status == "converged" and odd.status == "converged":
        kind = "artefact"
    else:
        kind = "inherited"
    return InterleavingCheck(kind, interleaved, jac.status, even.status, odd.status,
                             jac.cycle_length, distinct, jac.nit)  # fmt: skip


# ------------------------------------------------------------------ per slot
def _negative_loss(instance: Any) -> bool:
    """Some station with a charge request has ``L_s < 0`` (the PUC deters)."""
    if instance.n_charges == 0:
        return False
    stations = np.unique(instance.charge_station)
    return bool((instance.loss_target[stations] < 0).any())


def _dispatch(result: Any) -> np.ndarray:
    return np.concatenate([result.ride_ev, result.charge_ev])


def compare_instance(
    instance: Any,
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

        collected: list[tuple[int, Any, Any]] = []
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
        metrics = _flat_summary(result.summary())
        metrics["reference_reproduced"] = reproduced
        metrics["slots_compared"] = len(collected) if incentives else 0
        return metrics, pd.DataFrame(frames)


def _flat_summary(summary: Mapping[str, Any]) -> dict[str, Any]:
    """Scalar metrics as :func:`ridecharge.analysis.sweep.simulate_run` stores them (None -> nan)."""
    out: dict[str, Any] = {}
    for key, value in summary.items():
        if isinstance(value, Mapping):
            prefix = "pl_station" if key == "pl_by_station" else key
            out.update({f"{prefix}_{sub}": v for sub, v in value.items()})
        else:
            out[key] = value
    return {k: (math.nan if v is None else v) for k, v in out.items()}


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
    if isinstance(n_seeds, bool) or not isinstance(n_seeds, int) or n_seeds < 1:
        raise ValueError(f"n_seeds = {n_seeds!r} is invalid: expected an integer >= 1.")
    specs: list[RunSpec] = []
    for config in configs:
        specs += make_grid(config.case, config.weather, config.willingness, seeds=n_seeds,
                           base_seed=base_seed, fixed=dict(fixed or {}))  # fmt: skip
    return specs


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


def summarize_slots(rows: pd.DataFrame, *, by: Sequence[str] = ("config", "scheme"),
                    schemes: Sequence[Scheme] = SCHEMES) -> pd.DataFrame:
    """Per-scheme statistics of per-slot rows (:func:`compare_instance` columns).

    Parameters
    ----------
    rows : DataFrame
        One row per slot and scheme.
    by : sequence of str
        Grouping columns (each group one table row), in order; schemes in
        the order of ``schemes``.
    schemes : sequence of Scheme
        Sets the order of the scheme rows.

    Returns
    -------
    DataFrame
        Columns ``by`` then ``slots``, ``nit_mean``, ``nit_max``,
        ``converged_pct``, ``cycle_pct``, ``maxiter_pct``, ``n_cycle``,
        ``n_maxiter`` (counts), ``certified_pct``,
        ``not_certified`` (count), ``gap_p50``, ``gap_p90``, ``gap_p99``,
        ``gap_max`` [cost units], ``merit_n`` (slots with the merit),
        ``merit_max``, ``merit_nonzero`` (a block's merit above its own tolerance),
        ``same_dispatch_pct``, ``cycles_len2`` (cycles of period 2),
        ``jacobi_artefact`` (Jacobi cycles classified ``"artefact"``),
        ``negative_loss_pct`` (slots with some ``L_s < 0``), ``moved_pct``
        (dispatched assignment differs from ``x(0)``). Percentages in [%].
    """
    order = {s.name: i for i, s in enumerate(schemes)}
    out = []
    by = list(by)
    for key, group in rows.groupby(by, sort=False):
        key = key if isinstance(key, tuple) else (key,)
        n = len(group)
        gap = group["ni_gap"].to_numpy(dtype=float)
        quant = np.quantile(gap, _QUANTILES) if n else [math.nan] * len(_QUANTILES)
        merit_rows = group[group["merit"].notna()] if "merit" in group else group.iloc[:0]
        out.append({
            **dict(zip(by, key, strict=True)),
            "slots": n,
            "nit_mean": float(group["nit"].mean()),
            "nit_max": int(group["nit"].max()),
            "converged_pct": 100.0 * float((group["status"] == "converged").mean()),
            "cycle_pct": 100.0 * float((group["status"] == "cycle").mean()),
            "maxiter_pct": 100.0 * float((group["status"] == "maxiter").mean()),
            "n_cycle": int((group["status"] == "cycle").sum()),
            "n_maxiter": int((group["status"] == "maxiter").sum()),
            "certified_pct": 100.0 * float(group["certified"].mean()),
            "not_certified": int((~group["certified"].astype(bool)).sum()),
            "gap_p50": float(quant[0]), "gap_p90": float(quant[1]), "gap_p99": float(quant[2]),
            "gap_max": float(gap.max()) if n else math.nan,
            "merit_n": len(merit_rows),
            "merit_max": float(merit_rows["merit"].max()) if len(merit_rows) else math.nan,
            "merit_nonzero": int((~merit_rows["merit_zero"].astype(bool)).sum()),
            "same_dispatch_pct": 100.0 * float(group["same_dispatch"].mean()),
            "cycles_len2": int((group["cycle_length"] == 2).sum()),
            "jacobi_artefact": int((group["cycle_kind"] == "artefact").sum()),
            "negative_loss_pct": 100.0 * float(group["negative_loss"].mean()),
            "moved_pct": 100.0 * float(group["moved_from_start"].mean())
            if "moved_from_start" in group else math.nan,
        })  # fmt: skip
    table = pd.DataFrame(out)
    if "scheme" in by and len(table):
        others = [c for c in by if c != "scheme"]
        # groups in order of first appearance, schemes in the order of `schemes`
        group_rank = table.groupby(others, sort=False).ngroup() if others else 0
        scheme_rank = table["scheme"].map(lambda s: order.get(s, len(order)))
        table = table.assign(_a=group_rank, _b=scheme_rank)
        table = table.sort_values(["_a", "_b"], kind="stable").drop(columns=["_a", "_b"])
    return table.reset_index(drop=True)


def paper_claim(rows: pd.DataFrame, *, scheme: str = REFERENCE) -> dict[str, Any]:
    """How often the paper's scheme dispatches a Nash equilibrium, and where not.

    Parameters
    ----------
    rows : DataFrame
        Per-slot rows (:func:`compare_instance` columns, with ``config``,
        ``seed`` and ``minute`` where available).
    scheme : str
        The scheme whose dispatched points are judged.

    Returns
    -------
    dict
        ``slots``, ``with_puc`` (slots with a feasible charge pair, where the
        PUC has a variable; -1 if unknown), ``certified`` (NI gap and
        violation ``<= 1e-8 scale``),
        ``converged``, ``cycle``, ``maxiter``, ``gap_max``, ``holds``
        (every dispatched point certified) and ``failures``: a list of dicts
        (``config``, ``seed``, ``minute``, ``status``, ``ni_gap``, gains) for
        the slots that are not certified.
    """
    sub = rows[rows["scheme"] == scheme]
    bad = sub[~sub["certified"].astype(bool)]
    cols = [c for c in ("config", "seed", "minute", "status", "nit", "ni_gap", "gain_rsp",
                        "gain_evs", "gain_puc", "negative_loss") if c in sub]  # fmt: skip
    failures = [{k: (v.item() if isinstance(v, np.generic) else v) for k, v in rec.items()}
                for rec in bad[cols].to_dict("records")]  # fmt: skip
    return {
        "scheme": scheme,
        "slots": len(sub),
        "with_puc": int((sub["n_charge_pairs"] > 0).sum()) if "n_charge_pairs" in sub else -1,
        "certified": int(sub["certified"].astype(bool).sum()),
        "converged": int((sub["status"] == "converged").sum()),
        "cycle": int((sub["status"] == "cycle").sum()),
        "maxiter": int((sub["status"] == "maxiter").sum()),
        "gap_max": float(sub["ni_gap"].max()) if len(sub) else math.nan,
        "holds": bool(len(sub) and bad.empty),
        "failures": failures,
    }


# ------------------------------------------------------------------ stress set
def stress_instances(n: int, seed: int = 0, *, n_evs: int = 30, n_rides: int = 6,
                     n_charges: int = 6, loss_range: tuple[float, float] = (-2.0, 2.0)) -> list[Any]:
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


def crossed_start(instance: Any) -> np.ndarray:
    """A start that is not ``x(0) = RSP(y(0))``: ``x(0)`` answers charge incentives ``l_max``.

    ``y(0)`` is the SPEC's ``(clip(w), 0)``; ``x(0)`` is the RSP's best
    response to ``(clip(w), l_max)`` on every charge pair (it favours the
    charge requests). From such a start the two Gauss–Seidel runs hidden in
    Jacobi can differ (:func:`interleaving_check`).

    Parameters
    ----------
    instance : ridecharge.slot.SlotInstance
        The slot (with at least one feasible pair).

    Returns
    -------
    ndarray
        The start in :func:`ridecharge.slot.slot_game`'s layout.
    """
    from ridecharge.slot import slot_game, slot_start, slot_vector

    request_ev, y_ride, y_charge = slot_start(instance)
    game = slot_game(instance)
    names = list(game.names)
    z = slot_vector(instance, request_ev, y_ride, y_charge)
    if "puc" not in names:
        return z
    favour = game.with_block(z, names.index("puc"),
                             np.full(game.players[names.index("puc")].size,
                                     instance.charge_bounds[1]))  # fmt: skip
    rsp = names.index("rsp")
    return game.with_block(z, rsp, game.best_response(rsp, favour).v)


def compare_stress(instances: Sequence[Any], schemes: Sequence[Scheme] = SCHEMES, *,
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


# ------------------------------------------------------------------ whole day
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


def _scheme_of(overrides: str, schemes: Sequence[Scheme]) -> str:
    values = json.loads(overrides or "{}")
    for scheme in schemes:
        if all(values.get(k) == v for k, v in scheme.overrides().items()):
            return scheme.name
    return "other"


def summarize_days(results: pd.DataFrame, *, schemes: Sequence[Scheme] = SCHEMES,
                   configs: Sequence[TableConfig] = DAY_CONFIGS,
                   confidence: float = 0.95) -> pd.DataFrame:
    """QoS and PL per configuration and scheme, with paired differences.

    Parameters
    ----------
    results : DataFrame
        Rows of :func:`ridecharge.analysis.sweep.load_results` for :func:`day_grid`.
    schemes, configs : sequences
        Row order; the first scheme is the reference of the differences.
    confidence : float
        Level of the Student-t intervals.

    Returns
    -------
    DataFrame
        One row per (configuration, scheme): ``config``, ``scheme``,
        ``n_seeds``, ``qos_mean``, ``qos_half_width``, ``pl_mean``,
        ``pl_half_width`` [%], ``dqos_mean``, ``dqos_half_width``,
        ``dpl_mean``, ``dpl_half_width`` (paired difference to the reference
        over common replicates) [percentage points], and the day's slot
        counts summed over seeds: ``slots_total``, ``slots_certified``,
        ``slots_cycled``, ``slots_maxiter``.
    """
    frame = results.copy()
    frame["scheme"] = [_scheme_of(o, schemes) for o in frame["overrides"]]
    frame["_key"] = list(zip(frame["case"], frame["weather"],
                             np.round(frame["willingness"].astype(float), 9), strict=True))
    rows = []
    for config in configs:
        sub = frame[frame["_key"] == config.key]
        ref = sub[sub["scheme"] == schemes[0].name].set_index("replicate")
        for scheme in schemes:
            own = sub[sub["scheme"] == scheme.name].set_index("replicate")
            qos = mean_ci(100.0 * own["qos"].astype(float), confidence)
            pl = mean_ci(100.0 * own["pl_total"].astype(float), confidence)
            common = own.index.intersection(ref.index)
            dq = mean_ci(100.0 * (own.loc[common, "qos"] - ref.loc[common, "qos"]), confidence)
            dp = mean_ci(100.0 * (own.loc[common, "pl_total"] - ref.loc[common, "pl_total"]),
                         confidence)  # fmt: skip
            counts = {c: int(own[c].sum()) if c in own else 0
                      for c in ("slots_total", "slots_certified", "slots_cycled", "slots_maxiter")}
            rows.append({
                "config": config.label, "scheme": scheme.name, "n_seeds": len(own),
                "qos_mean": qos.mean, "qos_half_width": qos.half_width,
                "pl_mean": pl.mean, "pl_half_width": pl.half_width,
                "dqos_mean": dq.mean, "dqos_half_width": dq.half_width,
                "dpl_mean": dp.mean, "dpl_half_width": dp.half_width, **counts,
            })  # fmt: skip
    return pd.DataFrame(rows)


# ------------------------------------------------------------------ figures
def plot_histograms(rows: pd.DataFrame, outdir: str | Path, *,
                    stress: pd.DataFrame | None = None,
                    schemes: Sequence[Scheme] = SCHEMES) -> list[Path]:
    """Histograms of sweeps per slot and of the NI gap, one bar set per scheme.

    Parameters
    ----------
    rows : DataFrame
        Per-slot rows (``scheme``, ``nit``, ``ni_gap``).
    outdir : str or Path
        Folder of ``nit_hist.png`` and ``gap_hist.png``.
    stress : DataFrame, optional
        Per-slot rows of the stress set, drawn beside the day runs in the
        gap histogram (one panel per scheme).
    schemes : sequence of Scheme
        Order of the bars.

    Returns
    -------
    list of Path
        The two PNG files.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    outdir = Path(outdir)
    names = [s.name for s in schemes if (rows["scheme"] == s.name).any()]
    paths = []

    fig = Figure(figsize=(8.0, 3.6), layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    top = int(rows["nit"].max()) if len(rows) else 1
    edges = np.arange(0.5, top + 1.5)
    width = 0.8 / max(len(names), 1)
    for i, name in enumerate(names):
        counts, _ = np.histogram(rows.loc[rows["scheme"] == name, "nit"], bins=edges)
        share = 100.0 * counts / max(counts.sum(), 1)
        ax.bar(np.arange(1, top + 1) - 0.4 + width * (i + 0.5), share, width=width, label=name)
    ax.set_ylim(0.01, 150)
    ax.set_yscale("log")
    ax.set_xlabel("sweeps per slot")
    ax.set_ylabel("share of slots [%]")
    ax.set_title("Best-response sweeps per slot (identical instances)")
    ax.legend(fontsize="small")
    paths.append(outdir / "nit_hist.png")
    fig.savefig(paths[-1], dpi=120)

    floor = 1e-20
    sets = [("day runs", rows)] + ([("stress slots", stress)] if stress is not None
                                   and len(stress) else [])  # fmt: skip
    logs = {label: np.log10(np.maximum(frame["ni_gap"].to_numpy(dtype=float), floor))
            for label, frame in sets}  # fmt: skip
    high = max([1.0, *(float(v.max(initial=0.0)) for v in logs.values())])
    bins = np.linspace(math.log10(floor) - 0.25, high + 0.25, 46)
    fig = Figure(figsize=(8.0, 1.9 * max(len(names), 1) + 0.6), layout="constrained")
    FigureCanvasAgg(fig)
    axes = np.atleast_1d(fig.subplots(max(len(names), 1), 1, sharex=True))
    for ax, name in zip(axes, names, strict=False):
        for label, frame in sets:
            values = logs[label][(frame["scheme"] == name).to_numpy()]
            ax.hist(values, bins=bins, histtype="step", linewidth=1.5, label=label,
                    weights=np.full(values.size, 100.0 / max(values.size, 1)))  # fmt: skip
        ax.set_ylim(0.01, 150)  # one slot in 10 000 still shows
        ax.set_yscale("log")
        ax.set_ylabel("slots [%]")
        ax.set_title(name, fontsize="medium", loc="left")
    axes[0].legend(fontsize="small", loc="upper center")
    axes[-1].set_xlabel(f"log10 NI gap of the dispatched point (gap 0 drawn at {floor:g})")
    fig.suptitle("Nikaido–Isoda gap per slot")
    paths.append(outdir / "gap_hist.png")
    fig.savefig(paths[-1], dpi=120)
    return paths


# ------------------------------------------------------------------ report
def _num(value: float, digits: int = 2) -> str:
    if value is None or not math.isfinite(value):
        return "—"
    return f"{value:.{digits}f}"


def _sci(value: float) -> str:
    if value is None or not math.isfinite(value):
        return "—"
    return "0" if value == 0 else f"{value:.1e}"


def _ci(mean: float, half: float, digits: int = 2) -> str:
    if not math.isfinite(mean):
        return "not run"
    return _num(mean, digits) if not math.isfinite(half) else \
        f"{mean:.{digits}f} ± {half:.{digits}f}"


def _slot_table_lines(table: pd.DataFrame, first: str) -> list[str]:
    lines = [
        f"| {first} | scheme | slots | mean sweeps | max | converged % | cycle % (n) "
        "| maxiter % (n) "
        "| certified % | NI gap p50 | p99 | max | merit (n, max, > tol) | same dispatch % "
        "| x ≠ x(0) % | L_s < 0 % |",
        "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|---:|---:|---:|",
    ]
    for row in table.itertuples(index=False):
        merit = (f"{row.merit_n}, {_sci(row.merit_max)}, {row.merit_nonzero}" if row.merit_n
                 else "—")  # fmt: skip
        lines.append(
            f"| {getattr(row, first)} | {row.scheme} | {row.slots} | {row.nit_mean:.2f} "
            f"| {row.nit_max} | {row.converged_pct:.2f} | {row.cycle_pct:.2f} ({row.n_cycle}) "
            f"| {row.maxiter_pct:.2f} ({row.n_maxiter}) | {row.certified_pct:.2f} "
            f"| {_sci(row.gap_p50)} "
            f"| {_sci(row.gap_p99)} | {_sci(row.gap_max)} | {merit} "
            f"| {row.same_dispatch_pct:.1f} | {_num(row.moved_pct, 1)} "
            f"| {row.negative_loss_pct:.1f} |"
        )
    return lines


def claim_sentence(claim: Mapping[str, Any], where: str) -> str:
    """The plain statement of :func:`paper_claim` (one paragraph of Markdown)."""
    n, ok = claim["slots"], claim["certified"]
    share = 100.0 * ok / n if n else math.nan
    text = (f"**{where}: the point dispatched by the paper's scheme ({claim['scheme']}) is a "
            f"Nash equilibrium (each player's gain and the violation <= 1e-8 x that player's "
            f"own scale) in {ok} of {n} slots "
            f"({share:.2f} %).**"
            + (f" {claim['with_puc']} of the slots have a feasible charge pair (the PUC plays; in "
               "the others the game reduces to the RSP's assignment)." if claim.get("with_puc", -1)
               >= 0 else "")
            + f" Status: {claim['converged']} converged, {claim['cycle']} "
            f"cycled, {claim['maxiter']} hit maxiter; largest NI gap {_sci(claim['gap_max'])}.")
    if claim["holds"]:
        text += " The claim holds in every slot."
    else:
        bad = claim["failures"]
        by_status: dict[str, int] = {}
        for rec in bad:
            by_status[rec.get("status", "?")] = by_status.get(rec.get("status", "?"), 0) + 1
        parts = ", ".join(f"{v} {k}" for k, v in sorted(by_status.items()))
        text += f" It fails in {len(bad)} slots ({parts})"
        if bad and "negative_loss" in bad[0]:
            neg = sum(bool(r["negative_loss"]) for r in bad)
            text += f"; {neg} of them have a station with L_s < 0"
        text += "."
    return text


def to_markdown(
    slot_table: pd.DataFrame,
    claim: Mapping[str, Any],
    day_table: pd.DataFrame | None = None,
    stress_table: pd.DataFrame | None = None,
    stress_claim: Mapping[str, Any] | None = None,
    *,
    interleaving: Mapping[str, int] | None = None,
    notes: Sequence[str] = (),
) -> str:
    """The findings page: the claim, per-slot, whole-day and stress tables.

    Parameters
    ----------
    slot_table : DataFrame
        :func:`summarize_slots` of the day runs (by config and scheme).
    claim : mapping
        :func:`paper_claim` of the day runs.
    day_table : DataFrame, optional
        :func:`summarize_days`.
    stress_table : DataFrame, optional
        :func:`summarize_slots` of the stress set (by scheme).
    stress_claim : mapping, optional
        :func:`paper_claim` of the stress set.
    interleaving : mapping of str to int, optional
        Counts of the stress set's Jacobi cycle kinds
        (``"spec <kind>"`` and ``"crossed <kind>"`` keys).
    notes : sequence of str
        Extra bullet points (command, seeds, demand).

    Returns
    -------
    str
    """
    lines = ["# Best-response schemes: is every slot a Nash equilibrium?", ""]
    lines += [f"- {note}" for note in notes]
    lines += ["", "## The paper's claim", "", claim_sentence(claim, "Our day runs"), ""]
    if stress_claim is not None:
        lines += [claim_sentence(stress_claim, "Random stress slots with L_s of both signs"), ""]
    lines += [
        "A Gauss–Seidel fixed point of this game is an equilibrium by construction (the EVs' "
        "response does not depend on the assignment, assignments are integral), so a zero NI "
        "gap at convergence checks the code; the informative slots are those that cycle or hit "
        "maxiter, and those are where the claim can fail.",
        "",
        "## Per slot, identical instances",
        "",
        "Every slot of each day run was re-solved with every scheme. *certified*: NI gap and "
        "station-bound violation <= 1e-8 x (1 + |RSP cost| + EV cost + PUC cost). *merit*: "
        "Fukushima's regularized gap (H = I) on the sampled slots, with the number above its "
        "tolerance (values of order -1e-13 are round-off). *same dispatch*: same assignment "
        "as Gauss–Seidel. *x ≠ x(0)*: the dispatched assignment differs from the RSP's answer "
        "to the EVs' incentives alone, i.e. the charge incentives changed it. *L_s < 0*: some "
        "station with a charge request has a negative loss target.",
        "",
        *_slot_table_lines(slot_table, "config"),
        "",
        "![sweeps per slot](nit_hist.png)",
        "",
        "![NI gap per slot](gap_hist.png)",
        "",
    ]
    if day_table is not None and len(day_table):
        level = 95
        lines += [
            "## Whole day: effect on QoS and PL",
            "",
            f"Mean ± {level} % Student-t half-width over seeds; Δ is the paired difference to "
            "Gauss–Seidel over the same seeds (common random numbers) [percentage points]. "
            "Slot counts are summed over seeds.",
            "",
            "| config | scheme | seeds | QoS [%] | ΔQoS | PL [%] | ΔPL | slots | certified "
            "| cycled | maxiter |",
            "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
        ]
        for row in day_table.itertuples(index=False):
            lines.append(
                f"| {row.config} | {row.scheme} | {row.n_seeds} "
                f"| {_ci(row.qos_mean, row.qos_half_width)} "
                f"| {_ci(row.dqos_mean, row.dqos_half_width, 3)} "
                f"| {_ci(row.pl_mean, row.pl_half_width)} "
                f"| {_ci(row.dpl_mean, row.dpl_half_width, 3)} | {row.slots_total} "
                f"| {row.slots_certified} | {row.slots_cycled} | {row.slots_maxiter} |"
            )
        lines.append("")
    if stress_table is not None and len(stress_table):
        lines += [
            "## Off the paper's data: random slots with L_s of both signs",
            "",
            "Random slots (`ridecharge.analysis.schemes.stress_instances`: 30 EVs, 6 rides, 6 charge "
            "requests, continuous costs, L_s ~ U(-2, 2)). With L_s < 0 the PUC deters the EV "
            "the RSP assigns at its station; the RSP moves it, the canonical PUC response (0 on "
            "unassigned pairs) drops the deterrent, the RSP moves back: Algorithm 1 cycles and "
            "dispatches a point that is not an equilibrium.",
            "",
            *_slot_table_lines(stress_table.assign(set="stress"), "set"),
            "",
        ]
        prox = stress_table[stress_table["scheme"] != REFERENCE]
        if len(prox):
            best = prox.loc[prox["certified_pct"].idxmax()]
            lines += [
                f"Equilibria exist in these slots all the same: *{best['scheme']}* dispatches a "
                f"certified point in {best['certified_pct']:.1f} % of them. The PUC may keep a "
                "negative incentive on a pair it does not want assigned at no cost to itself "
                "(its minimisers are not unique); a proximal step leaves incentives on "
                "unassigned pairs where they were and so reaches these threat equilibria, "
                "which the canonical response of Algorithm 1 throws away.",
                "",
            ]
    if interleaving:
        spec = {k[5:]: v for k, v in interleaving.items() if k.startswith("spec ")}
        crossed = {k[8:]: v for k, v in interleaving.items() if k.startswith("crossed ")}
        lines += [
            "## Jacobi cycles and the two interleaved Gauss–Seidel runs",
            "",
            "Undamped Jacobi splits into Gauss–Seidel with the PUC first from x(0) and "
            "Gauss–Seidel with the RSP first from y(0) (`ridecharge.analysis.schemes.interleaving_check` "
            "verifies the identity on every Jacobi iterate). *artefact*: both runs converge and "
            "Jacobi cycles between points mixing their blocks; *inherited*: the Jacobi cycle is "
            "a Gauss–Seidel cycle, run twice as slowly.",
            "",
            "| start | " + " | ".join(CYCLE_KINDS) + " |",
            "|---|" + "---:|" * len(CYCLE_KINDS),
            "| SPEC start x(0) = RSP(y(0)) | " + " | ".join(str(spec.get(k, 0))
                                                         for k in CYCLE_KINDS) + " |",
            "| crossed start (x(0) answers y_C = l_max) | " + " | ".join(
                str(crossed.get(k, 0)) for k in CYCLE_KINDS) + " |",
            "",
        ]
    return "\n".join(lines) + "\n"


# ------------------------------------------------------------------ command
def add_schemes_arguments(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """Add the options of ``ridecharge schemes`` to ``parser`` and return it.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        Usually ``subparsers.add_parser("schemes", ...)``; then set
        ``parser.set_defaults(handler=schemes_command)``.

    Returns
    -------
    argparse.ArgumentParser
    """
    def own(parser: argparse.ArgumentParser) -> None:
        parser.add_argument("--merit-slots", type=int, default=40, metavar="K",
                            help="slots per day run whose dispatched points also get the merit "
                                 "(a QP each, about 12 ms; default: 40)")
        parser.add_argument("--stress", type=int, default=200, metavar="N",
                            help="random stress slots with L_s of both signs (0: none; "
                                 "default: 200)")
        parser.add_argument("--maxiter", type=int, default=50, metavar="N",
                            help="sweeps per slot when re-solving the collected slots (the "
                                 "simulations use the scenario's slot_maxiter; default: 50)")

    return add_sweep_options(
        parser, seeds_default=5,
        seeds_help="seeds per day configuration (and scheme, for the whole-day sweep) "
                   "(default: 5)",
        out_default="runs/schemes",
        out_help="folder of schemes.md, the CSV files, the PNG histograms and the sweeps' "
                 "results folders (default: runs/schemes)",
        fleet=False, demand=False, results_help=None, scheduler=False, confidence_help=None,
        faults=True,
        set_help="scenario override for every run, VALUE parsed as JSON "
                 "(e.g. --set end_minute=720); repeatable",
        quiet_help="no progress bars", after={"--workers": own})  # fmt: skip


def _atomic_csv(path: Path, frame: pd.DataFrame) -> Path:
    return write_text_atomic(path, frame.to_csv(index=False, float_format="%.6g"))


def schemes_command(args: argparse.Namespace) -> int:
    """Run the scheme comparison and write ``schemes.md`` with its tables and figures.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed options of :func:`add_schemes_arguments`.

    Returns
    -------
    int
        0 if every run finished, 1 if some failed (the pages are written from
        the finished ones), 2 on bad input (a one-line message on stderr).
    """
    return run_command("schemes", _schemes_command, args)


def _schemes_command(args: argparse.Namespace) -> int:
    from gnep.exceptions import InvalidInputError

    for option, value, low in (("--seeds", args.seeds, 1), ("--base-seed", args.base_seed, 0),
                               ("--merit-slots", args.merit_slots, 0), ("--stress", args.stress, 0),
                               ("--maxiter", args.maxiter, 1)):  # fmt: skip
        check_at_least(option, value, low, f"give at least {low}")
    if args.workers is not None:
        check_at_least("--workers", args.workers, 1, "give at least 1 worker")
    overrides = parse_overrides(args.overrides)
    try:
        slot_specs = comparison_grid(args.seeds, base_seed=args.base_seed, fixed=overrides)
        day_specs = day_grid(args.seeds, base_seed=args.base_seed, fixed=overrides)
    except (InvalidInputError, ValueError) as error:
        raise UsageError("--set", str(error)) from error
    out = output_folder(args.out)
    out.mkdir(parents=True, exist_ok=True)
    progress = not args.quiet
    run_fn = SlotComparisonRun(SCHEMES, merit_slots=args.merit_slots, maxiter=args.maxiter)
    failed = 0
    # the per-slot rows depend on the comparison's settings, not only on the run's scenario
    slot_dir, day_dir = out / "slots-results" / run_fn.key(), out / "days-results"
    for label, specs, folder, fn in (("per-slot comparison", slot_specs, slot_dir, run_fn),
                                     ("whole-day sweep", day_specs, day_dir, None)):
        report = run_sweep(specs, folder, workers=args.workers, progress=progress, run_fn=fn,
                           **sweep_options(args))
        failed += len(failed_run_ids(folder, specs))
        print(f"{label} ({folder}): ran {report.completed}, skipped {report.skipped}, "
              f"failed {report.failed} in {report.elapsed_s:.1f} s", file=sys.stderr)
    rows = load_slot_rows(slot_dir, slot_specs)
    if rows.empty:
        print("ridecharge schemes: no slot was compared (every run failed or the window has "
              "no slot with incentives)", file=sys.stderr)  # fmt: skip
        return 1
    slot_table = summarize_slots(rows)
    claim = paper_claim(rows)
    day_results = load_results(day_dir, run_ids=[s.run_id for s in day_specs])
    day_table = summarize_days(day_results) if len(day_results) else None
    slot_meta = load_results(slot_dir, run_ids=[s.run_id for s in slot_specs])
    stress_table = stress_claim = stress = None
    interleaving: dict[str, int] = {}
    if args.stress:
        stress = compare_stress(stress_instances(args.stress, args.base_seed),
                                maxiter=args.maxiter)  # fmt: skip
        _atomic_csv(out / "stress.csv", stress)
        stress_table = summarize_slots(stress, by=("scheme",))
        stress_claim = paper_claim(stress)
        plain = stress[stress["scheme"] == "jacobi"]
        for kind in CYCLE_KINDS:
            interleaving[f"spec {kind}"] = int((plain["cycle_kind"] == kind).sum())
            interleaving[f"crossed {kind}"] = int((plain["crossed_kind"] == kind).sum())
    command = command_line("schemes", [
        f"--seeds {args.seeds}", f"--base-seed {args.base_seed}",
        f"--merit-slots {args.merit_slots}", f"--stress {args.stress}",
        f"--maxiter {args.maxiter}"], args.overrides)  # fmt: skip
    reproduced = int(slot_meta["reference_reproduced"].sum()) if len(slot_meta) else 0
    compared = int(slot_meta["slots_compared"].sum()) if len(slot_meta) else 0
    notes = [
        f"Command: `{command}`.",
        "Days: " + "; ".join(c.label for c in DAY_CONFIGS) + f"; {args.seeds} seeds each "
        "(replicates of `ridecharge.analysis.sweep.derive_seed`), the embedded synthetic demand day, "
        "paper parameters otherwise; scenario overrides: "
        + (json.dumps(overrides) if overrides else "none") + ".",
        "Schemes: " + "; ".join(f"{s.name} (method {s.method}, proximal {s.proximal:g}, "
                                f"damping {s.damping:g})" for s in SCHEMES)
        + f"; at most {args.maxiter} sweeps per slot.",
        f"Merit: {args.merit_slots} slots per day run, drawn with the run's seed "
        "(`numpy.random.default_rng(seed)`).",
        f"Sanity check: re-solving with Gauss–Seidel reproduced the simulation's own "
        f"assignment and status in {reproduced} of {compared} slots.",
    ]
    if failed:
        notes.append(f"{failed} runs failed and are left out (see the results folders' "
                     "failed/ directories).")  # fmt: skip
    plot_histograms(rows, out, stress=stress)
    _atomic_csv(out / "slots.csv", rows)
    _atomic_csv(out / "schemes.csv", slot_table)
    if day_table is not None:
        _atomic_csv(out / "days.csv", day_table)
    md = write_text_atomic(out / "schemes.md", to_markdown(
        slot_table, claim, day_table, stress_table, stress_claim, interleaving=interleaving,
        notes=notes))  # fmt: skip
    print(f"wrote {md}", file=sys.stderr)
    return 1 if failed else 0


def main_schemes(argv: Sequence[str] | None = None) -> int:
    """Stand-alone entry point: ``python -m ridecharge.analysis.schemes [options]``.

    Parameters
    ----------
    argv : sequence of str, optional
        Options (default ``sys.argv[1:]``).

    Returns
    -------
    int
        Exit code of :func:`schemes_command` (argparse errors: 2).
    """
    return run_main(argv, add_arguments=add_schemes_arguments, command=schemes_command,
                    prog="ridecharge schemes",
                    description="Compare best-response schemes slot by slot and over whole "
                                "days.")


if __name__ == "__main__":
    sys.exit(main_schemes())
