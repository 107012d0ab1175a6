"""The compared best-response schemes and the days they are compared on."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from ridecharge.analysis.table import TableConfig

if TYPE_CHECKING:
    from ridecharge.slot import SlotInstance, SlotResult

__all__ = ["DAY_CONFIGS", "REFERENCE", "SCHEMES", "Scheme"]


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

    def solve(self, instance: SlotInstance, *, maxiter: int = 50, certificate: str = "ni",
              incentives: bool = True, ev_player: bool = True) -> SlotResult:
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
