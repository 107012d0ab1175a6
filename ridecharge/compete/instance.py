"""One slot of the competing-operators game: :class:`CompeteInstance` and random instances.

The slot of ``K`` ride-service operators (RSPs) sharing the PV stations is
given by one :class:`ridecharge.slot.SlotInstance` per operator (its EVs are
the rows, its ride requests and *all* the minute's charge requests the
columns) and the number of free chargers per station. The charge side
(stations of the charge requests, ``L_s``, ``b_min,s``, ``b_max,s``, the
charge incentive bounds) is the one power utility's and must be the same in
every operator's instance; the ride side is each operator's own.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property
from typing import Any

import numpy as np

from gnep.exceptions import InvalidInputError
from ridecharge.slot import SlotInstance, random_slot_instance
from ridecharge.slot.instance import _kernel

__all__ = ["CompeteInstance", "random_compete_instance"]


def _as_free(value: Any, n_stations: int) -> np.ndarray:
    if value is None:
        return np.full(n_stations, np.inf)
    try:
        free = np.array(value, dtype=float).reshape(-1)
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(
            f"free_chargers: need one number per station (or None: unlimited), got {value!r}"
        ) from exc
    if free.size == 1 and n_stations != 1:
        free = np.full(n_stations, float(free[0]))
    if free.shape != (n_stations,):
        raise InvalidInputError(
            f"free_chargers: need {n_stations} entries (one per station), got {free.size}"
        )
    if np.isnan(free).any() or (free < 0).any():
        raise InvalidInputError(
            f"free_chargers: need counts >= 0 (inf: unlimited), got {free.tolist()}"
        )
    finite = np.isfinite(free)
    if not np.array_equal(free[finite], np.round(free[finite])):
        raise InvalidInputError(
            f"free_chargers: finite counts must be whole numbers, got {free.tolist()}"
        )
    return free


@dataclass(frozen=True, eq=False)
class CompeteInstance:
    """One slot of ``K >= 1`` operators sharing station chargers.

    Parameters
    ----------
    operators : sequence of SlotInstance
        Operator ``k``'s slot: its EVs (rows), its ride requests and the
        minute's charge requests (columns ``p_k .. p_k + q - 1``). The
        charge fields (``charge_station``, ``loss_target``, ``rho_min``,
        ``rho_max``, ``charge_bounds``) must be equal in all of them: one
        utility issues the charge requests.
    free_chargers : array_like of shape (S,), float, or None, default None
        Chargers of each station not occupied by an EV (of any operator)
        charging or driving to charge there [chargers]; whole numbers or
        ``inf``. ``None``: unlimited at every station.
    names : sequence of str, optional
        Operator names (default ``op1 .. opK``), used in reports.

    Raises
    ------
    InvalidInputError
        No operator, a non-:class:`SlotInstance` entry, charge fields that
        differ between operators, bad ``free_chargers`` or names (the
        message names the field).
    """

    operators: tuple[SlotInstance, ...]
    # None is replaced by the filled-in value in __post_init__
    free_chargers: np.ndarray = None  # type: ignore[assignment]
    names: tuple[str, ...] = None  # type: ignore[assignment]

    def __post_init__(self) -> None:
        ops = tuple(self.operators) if isinstance(self.operators, Sequence) else ()
        if not ops:
            raise InvalidInputError(
                "operators: need a non-empty sequence of SlotInstance (one per operator)"
            )
        for k, op in enumerate(ops):
            if not isinstance(op, SlotInstance):
                raise InvalidInputError(
                    f"operators[{k}]: need a ridecharge.slot.SlotInstance, got "
                    f"{type(op).__name__}"
                )
        first = ops[0]
        for k, op in enumerate(ops[1:], start=1):
            for name in ("charge_station", "loss_target", "rho_min", "rho_max"):
                a, b = getattr(first, name), getattr(op, name)
                if a.shape != b.shape or not np.array_equal(a, b):
                    raise InvalidInputError(
                        f"operators[{k}].{name}: differs from operators[0].{name}; the charge "
                        "requests are the one utility's, give every operator the same ones"
                    )
            if op.charge_bounds != first.charge_bounds:
                raise InvalidInputError(
                    f"operators[{k}].charge_bounds: {op.charge_bounds} differs from "
                    f"operators[0].charge_bounds {first.charge_bounds}"
                )
        object.__setattr__(self, "operators", ops)
        object.__setattr__(self, "free_chargers", _as_free(self.free_chargers, first.n_stations))
        names = tuple(f"op{k + 1}" for k in range(len(ops))) if self.names is None else tuple(
            self.names)
        if len(names) != len(ops) or len(set(names)) != len(names) or not all(
            isinstance(n, str) and n for n in names
        ):
            raise InvalidInputError(
                f"names: need {len(ops)} distinct non-empty strings, got {names!r}"
            )
        object.__setattr__(self, "names", names)

    # -- sizes -------------------------------------------------------------
    @property
    def n_operators(self) -> int:
        """Number of operators ``K``."""
        return len(self.operators)

    @property
    def n_charges(self) -> int:
        """Number of charge requests ``q`` (shared by all operators)."""
        return self.operators[0].n_charges

    @property
    def n_stations(self) -> int:
        """Number of stations ``S``."""
        return self.operators[0].n_stations

    @property
    def charge_station(self) -> np.ndarray:
        """Station of each charge request, shape (q,)."""
        return self.operators[0].charge_station

    @property
    def charge_bounds(self) -> tuple[float, float]:
        """``(l_min, l_max)`` [USD]."""
        return self.operators[0].charge_bounds

    @cached_property
    def big_m(self) -> float:
        """Common lexicographic constant ``M = max_k M_k``.

        Any ``M`` at least an operator's own :attr:`SlotInstance.big_m`
        keeps its objective lexicographic (serve as many requests as
        possible, then minimise cost); one common value makes the
        operators' potential (the sum of their costs) weigh a served
        request equally for every operator, so the variational equilibrium
        favours nobody through ``M``. With ``K = 1`` it is the operator's
        own ``M`` (bit for bit).
        """
        return float(max(_kernel(op).big_m for op in self.operators))

    @cached_property
    def bases(self) -> tuple[np.ndarray, ...]:
        """Per operator ``c_ij - M`` on feasible pairs, 0 elsewhere, shape (m_k, p_k + q)."""
        out = []
        for op in self.operators:
            kernel = _kernel(op)
            if kernel.big_m == self.big_m:
                out.append(kernel.base)
            else:
                out.append(np.where(kernel.feasible, kernel.values - self.big_m, 0.0))
        return tuple(out)


def random_compete_instance(
    rng: np.random.Generator | int | None = None,
    *,
    n_operators: int = 2,
    n_evs: int | Sequence[int] = 30,
    n_rides: int | Sequence[int] = 6,
    n_charges: int = 6,
    n_stations: int = 3,
    ride_density: float = 0.3,
    charge_density: float = 0.4,
    free_chargers: Any = "random",
    loss_range: tuple[float, float] = (0.0, 2.0),
) -> CompeteInstance:
    """A random slot of ``n_operators`` operators for tests and benchmarks.

    Each operator's instance is :func:`ridecharge.slot.random_slot_instance`
    (own costs, feasibility and bids); the charge side (stations, ``L_s``,
    ``b_min/max``) of the first is copied to all.

    Parameters
    ----------
    rng : numpy.random.Generator or int or None
    n_operators : int
        ``K >= 1``.
    n_evs, n_rides : int or sequence of int
        Per operator (one value for all, or one each).
    n_charges, n_stations : int
        ``q`` and ``S``.
    ride_density, charge_density : float
        Probability that a pair is feasible.
    free_chargers : "random", None or array_like
        ``"random"``: ``U{0..q_s}`` per station with ``q_s`` its charge
        requests (so capacity often binds); ``None``: unlimited.
    loss_range : (float, float), default (0.0, 2.0)
        ``L_s ~ U(*loss_range)`` [USD]; negative values make the utility
        deter the assigned pairs, which makes the iteration move (and
        Jacobi's operators collide).

    Returns
    -------
    CompeteInstance
    """
    rng = np.random.default_rng(rng)
    if n_operators < 1:
        raise InvalidInputError(f"n_operators: need >= 1, got {n_operators!r}")
    evs = [n_evs] * n_operators if isinstance(n_evs, int | np.integer) else list(n_evs)
    rides = [n_rides] * n_operators if isinstance(n_rides, int | np.integer) else list(n_rides)
    ops: list[SlotInstance] = []
    for k in range(n_operators):
        inst = random_slot_instance(
            rng, n_evs=int(evs[k]), n_rides=int(rides[k]), n_charges=n_charges,
            n_stations=n_stations, ride_density=ride_density, charge_density=charge_density,
            loss_range=loss_range,
        )
        if ops:
            base = ops[0]
            inst = SlotInstance(
                ride_cost=inst.ride_cost, charge_cost=inst.charge_cost,
                ride_feasible=inst.ride_feasible, charge_feasible=inst.charge_feasible,
                ride_fixed_incentive=inst.ride_fixed_incentive,
                charge_station=base.charge_station, loss_target=base.loss_target,
                rho_min=base.rho_min, rho_max=base.rho_max,
            )
        ops.append(inst)
    if isinstance(free_chargers, str):
        if free_chargers != "random":
            raise InvalidInputError(
                f"free_chargers: 'random', None or one count per station, got {free_chargers!r}"
            )
        per = np.bincount(ops[0].charge_station, minlength=n_stations)
        free: Any = np.array([rng.integers(0, c + 1) for c in per], dtype=float)
    else:
        free = free_chargers
    return CompeteInstance(tuple(ops), free)
