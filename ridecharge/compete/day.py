"""A simulated day of ``K`` operators sharing the stations' chargers: :func:`simulate_compete`.

One :class:`ridecharge.simulation.Simulation` per operator (its fleet, its
share of the demand, its seeds: :mod:`ridecharge.compete.scenario`), stepped
in lockstep through the simulation's public phases. Each minute:

1. every fleet advances (:meth:`~ridecharge.simulation.Simulation.begin_minute`);
2. the one utility issues charge requests from the **combined** committed
   EVs of all fleets (the first fleet's PV, gate and bounds: every fleet
   has the same PV profile and, with ``K = 1``, this is the single run);
   the loss targets use the combined charging EVs, the station bounds
   ``b_min,s``, ``b_max,s`` are the first fleet's draws (one utility);
3. the free chargers of each station are ``chargers_s`` minus the EVs of
   all fleets charging at or driving to ``s``;
4. each fleet builds its slot (all request columns, no reduction, when
   ``K >= 2`` so that the charge columns are common), and one joint slot is
   solved and certified (:func:`ridecharge.compete.solve_compete_slot`);
5. each fleet dispatches its part (:meth:`~ridecharge.simulation.Simulation.finish_slot`)
   and records its minute.

A fleet without a usable EV in some minute sits that slot out (its rides
are missed, as in a single run). The per-operator outputs are ordinary
:class:`~ridecharge.simulation.SimulationResult` objects (same series,
slots, rides and summary schema); :attr:`CompeteDayResult.slots` has one
row per joint slot (prices, capacity, verdicts, the schemes' agreement).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd

from gnep.exceptions import InvalidInputError
from ridecharge.compete.instance import CompeteInstance
from ridecharge.compete.scenario import CompeteScenario, split_demand_indices
from ridecharge.compete.solve import CompeteSlotResult, solve_compete_slot
from ridecharge.metrics import power_loss, quality_of_service

__all__ = ["CompeteDayResult", "simulate_compete"]

#: Scenario options the competing game supports at their paper values only.
_PAPER_OPTIONS: dict[str, Any] = {
    "puc_loss": "squared", "fixed_passes": None, "slot_start": "best-response",
    "rsp_variant": "lexicographic", "slot_proximal": 0.0, "slot_damping": 1.0,
    "autonomous_fleet": False, "certificate": "ni",
}


@dataclass(frozen=True, eq=False)
class CompeteDayResult:
    """Outcome of :func:`simulate_compete`.

    Attributes
    ----------
    scenario : CompeteScenario
    results : tuple of SimulationResult
        Per operator, in :attr:`CompeteScenario.names` order.
    slots : pandas.DataFrame
        One row per joint slot (columns: :func:`slot_row`).
    method : str
        The scheme dispatched.
    """

    scenario: CompeteScenario
    results: tuple[Any, ...]
    slots: pd.DataFrame
    method: str

    def summary(self) -> pd.DataFrame:
        """Per operator and for all together: requests, served, QoS [%], PL [%], slots.

        PL of the operators together is the paper's PL of the combined draw
        at the stations against the (shared) PV; an operator's own PL uses
        its own draw only (so it is large when the other operator charges).
        """
        rows = []
        labels = self.results[0].metrics.pl_by_station.keys()
        pv: np.ndarray | None = None
        draw: np.ndarray | None = None
        for name, res in zip(self.scenario.names, self.results, strict=True):
            m = res.metrics
            s = res.series
            d = s[[f"draw_kw_{lab}" for lab in labels]].to_numpy(dtype=float)
            pv = s[[f"pv_kw_{lab}" for lab in labels]].to_numpy(dtype=float)
            draw = d if draw is None else draw + d
            rows.append({"operator": name, "n_evs": res.scenario.fleet.n_evs,
                         "ride_requests": m.ride_requests, "rides_served": m.rides_served,
                         "qos_percent": 100.0 * m.qos, "pl_percent": 100.0 * m.pl_total,
                         "charges": int(s["charges_assigned"].sum())
                         if "charges_assigned" in s else None,
                         "slots": m.slots_total, "slots_certified": m.slots_certified})
        req = sum(r["ride_requests"] for r in rows)
        served = sum(r["rides_served"] for r in rows)
        sl = self.slots
        rows.append({
            "operator": "all", "n_evs": sum(r["n_evs"] for r in rows),
            "ride_requests": req, "rides_served": served,
            "qos_percent": 100.0 * quality_of_service(served, req),
            "pl_percent": 100.0 * power_loss(pv, draw)
            if pv is not None and draw is not None else float("nan"),
            "charges": sum(r["charges"] or 0 for r in rows),
            "slots": len(sl), "slots_certified": int(sl["certified"].sum()) if len(sl) else 0,
        })
        return pd.DataFrame(rows)


def _check_base(cs: CompeteScenario) -> None:
    for name, value in _PAPER_OPTIONS.items():
        if getattr(cs.base, name) != value:
            raise InvalidInputError(
                f"CompeteScenario.base.{name} = {getattr(cs.base, name)!r}: the competing game "
                f"supports {value!r} only; set it back")


def slot_row(minute: int, res: CompeteSlotResult, names: Sequence[str],
             labels: Sequence[str], charge_requests: int) -> dict[str, Any]:
    """One row of :attr:`CompeteDayResult.slots` for a joint slot.

    Columns: ``minute``, ``n_operators`` (in the game), ``charge_requests``,
    ``scheme``, ``status``, ``nit``, ``fallback``, ``status_gauss_seidel``,
    ``status_jacobi``, ``schemes_agree``, ``certified``, ``verdict``,
    ``variational``, ``verdict_operators``, ``variational_operators``,
    ``vi_residual_operators``, ``potential``, ``ve_value``, ``ve_gap``
    (``potential - ve_value`` >= 0), ``prices_equal``, ``big_m``,
    ``prices_equal_verify``; per
    station label ``s``: ``free_s``, ``used_s``, ``ve_price_s``; per
    operator ``o`` in the game and station: ``used_o_s``, ``ve_used_o_s``
    (its chargers at the variational equilibrium), ``price_o_s``,
    ``price_requests_o_s``, ``price_net_o_s`` (and with ``shared_prices``
    ``price_lower_o_s``, ``price_upper_o_s``); per player ``gain_<player>``.
    """
    row: dict[str, Any] = {
        "minute": minute, "n_operators": len(res.names), "charge_requests": charge_requests,
        "scheme": res.scheme, "status": res.status, "nit": res.nit, "fallback": res.fallback,
        "status_gauss_seidel": res.statuses.get("gauss-seidel"),
        "status_jacobi": res.statuses.get("jacobi"), "schemes_agree": res.schemes_agree,
        "certified": res.certified, "verdict": res.verdict, "variational": res.variational,
        "verdict_operators": res.verdict_operators,
        "variational_operators": res.variational_operators,
        "vi_residual_operators": res.vi_residual_operators,
        "potential": res.potential, "ve_value": res.ve_value,
        "ve_gap": res.potential - res.ve_value, "prices_equal": res.prices_equal,
        "big_m": res.big_m, "prices_equal_verify": res.prices_equal_verify,
    }
    for j, lab in enumerate(labels):
        row[f"free_{lab}"] = res.free_chargers[j]
        row[f"used_{lab}"] = int(res.capacity_used[j])
        row[f"ve_price_{lab}"] = res.ve_prices[j] if res.ve_prices.size else np.nan
    for name in names:
        k = res.names.index(name) if name in res.names else None
        for j, lab in enumerate(labels):
            if k is None:
                row[f"used_{name}_{lab}"] = 0
                row[f"ve_used_{name}_{lab}"] = 0
                row[f"price_{name}_{lab}"] = np.nan
                row[f"price_requests_{name}_{lab}"] = np.nan
                row[f"price_net_{name}_{lab}"] = np.nan
                continue
            row[f"used_{name}_{lab}"] = int(res.capacity_by_operator[k, j])
            if res.ve_capacity_by_operator.size:
                row[f"ve_used_{name}_{lab}"] = int(res.ve_capacity_by_operator[k, j])
            if res.price_lower.size:
                row[f"price_lower_{name}_{lab}"] = res.price_lower[k, j]
                row[f"price_upper_{name}_{lab}"] = res.price_upper[k, j]
            if res.prices.size:
                row[f"price_{name}_{lab}"] = res.prices[k, j]
                row[f"price_requests_{name}_{lab}"] = res.price_requests[k, j]
                row[f"price_net_{name}_{lab}"] = res.price_net[k, j]
    for player, gain in res.gains.items():
        row[f"gain_{player}"] = gain
    return row


def simulate_compete(
    scenario: CompeteScenario,
    *,
    demand: Any = None,
    pv: np.ndarray | None = None,
    method: str | None = None,
    certificate: str = "verify",
    compare: bool = True,
    order: Sequence[int] | None = None,
    progress: Callable[[int], Any] | None = None,
    shared_prices: bool = False,
) -> CompeteDayResult:
    """Simulate the day of :class:`CompeteScenario` (module docstring).

    Parameters
    ----------
    scenario : CompeteScenario
    demand : Demand, optional
        All operators' ride requests (default: the base scenario's own
        demand, the built-in synthetic day); split by market share.
    pv : ndarray, optional
        PV profile (as :class:`~ridecharge.simulation.Simulation`).
    method : {"gauss-seidel", "jacobi"}, optional
        Scheme to dispatch (default: ``base.slot_method``).
    certificate : {"verify", "fast", "none"}, default "verify"
        Per slot (:func:`ridecharge.compete.solve_compete_slot`).
    compare : bool, default True
        Run both schemes on every slot (to record whether they agree).
    order : sequence of int, optional
        Operators' order in Gauss–Seidel sweeps (default: as listed).
    progress : callable, optional
        ``progress(minutes_done)`` after each minute (e.g. a tqdm update).
    shared_prices : bool, default False
        :func:`ridecharge.compete.solve_compete_slot`'s option (verify's
        price ranges and equal-prices answer on every slot; slower).

    Returns
    -------
    CompeteDayResult

    Raises
    ------
    InvalidInputError
        If the base scenario uses an option the competing game does not
        support (named), or the demand does not fit.
    RuntimeError
        If the fleets' occupancy ever exceeds a station's chargers (an
        invariant; never expected).
    """
    from ridecharge.demand import Demand
    from ridecharge.simulation import Simulation

    _check_base(scenario)
    base = scenario.base
    method = base.slot_method if method is None else method
    scenarios = scenario.operator_scenarios()
    K = len(scenarios)
    if K == 1:
        sims = [Simulation(scenarios[0], demand=demand, pv=pv)]
    else:
        if demand is None:
            probe = Simulation(base.replace(fleet__n_evs=0), pv=pv)
            demand = Demand(probe.ride_minute, probe.ride_origin, probe.ride_dest,
                            source="base scenario's demand")
        seed = base.seed if scenario.split_seed is None else scenario.split_seed
        owner = split_demand_indices(len(demand.minute), [op.share for op in scenario.operators],
                                     seed)
        sims = []
        for k, sc in enumerate(scenarios):
            keep = owner == k
            part = Demand(demand.minute[keep], demand.origin[keep], demand.destination[keep],
                          source=f"{demand.source} ({scenario.names[k]}'s share)")
            sims.append(Simulation(sc, demand=part, pv=pv))
    chargers = scenario.charger_counts
    names = scenario.names
    labels = sims[0].station_labels
    S = labels.__len__()
    reduce = None if K == 1 else False
    rows = []
    done = 0
    while not sims[0].done:
        states = [s.begin_minute() for s in sims]
        v_ch: np.ndarray | None = None
        if base.issues_charge_requests:
            counts = [s.station_counts() for s in sims]
            committed = np.sum([c for c, _ in counts], axis=0)
            v_ch = np.sum([v for _, v in counts], axis=0)
            req = sims[0].charge_requests(committed)
        else:
            req = np.zeros(0, dtype=np.int64)
        occupied = np.zeros(S)
        for s in sims:
            st = s.fleet.station
            occupied += np.bincount(st[st >= 0], minlength=S)
        free = chargers - occupied
        if (free < 0).any():
            raise RuntimeError(
                f"minute {states[0].minute}: the fleets occupy {occupied.tolist()} chargers, "
                f"more than the stations' {chargers.tolist()}")
        drafts = [s.build_slot(st, req, v_ch, reduce=reduce) for s, st in zip(sims, states,
                                                                               strict=True)]
        present = [k for k, d in enumerate(drafts) if d is not None]
        if present:
            instances = [d.instance for d in drafts if d is not None]
            if K > 1 and any(not np.array_equal(i.charge_station, req) for i in instances):
                raise RuntimeError("build_slot dropped charge-request columns with reduce=False")
            if K > 1:
                # one utility: its bounds b_min,s, b_max,s are the first fleet's draws
                # (L_s is the same for every fleet: same PV, schedule and combined v_ch)
                rho_min, rho_max = sims[0].charge_incentive_bounds()
                loss = sims[0].loss_target(v_ch)
                instances = [dataclasses.replace(i, loss_target=loss, rho_min=rho_min,
                                                 rho_max=rho_max) for i in instances]
            inst = CompeteInstance(tuple(instances), free, tuple(names[k] for k in present))
            res = solve_compete_slot(
                inst, method=method, maxiter=base.slot_maxiter, tol=base.slot_tol,
                incentives=base.issues_charge_requests, certificate=certificate,
                compare=compare, shared_prices=shared_prices,
                order=None if order is None else [present.index(k) for k in order
                                                  if k in present])
            row = slot_row(states[0].minute, res, names, labels, int(req.size))
            rows.append(row)
            for j, k in enumerate(present):
                sims[k].finish_slot(states[k], drafts[k], res.operators[j])
        for k, (sim, state) in enumerate(zip(sims, states, strict=True)):
            if k not in present:
                sim.finish_slot(state, None, None)
            sim.end_minute(state)
        done += 1
        if progress is not None:
            progress(done)
    return CompeteDayResult(scenario, tuple(s.result() for s in sims), pd.DataFrame(rows),
                            method)
