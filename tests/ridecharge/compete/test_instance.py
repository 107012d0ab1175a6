"""Validation of :class:`ridecharge.compete.CompeteInstance`."""

from __future__ import annotations

import numpy as np
import pytest

from gnep.exceptions import InvalidInputError
from ridecharge.compete import CompeteInstance, random_compete_instance
from ridecharge.slot import SlotInstance, random_slot_instance
from ridecharge.slot.instance import _kernel


def test_charge_side_must_agree() -> None:
    a = random_slot_instance(0, n_evs=3, n_rides=1, n_charges=2, n_stations=2)
    b = random_slot_instance(1, n_evs=3, n_rides=1, n_charges=2, n_stations=2)
    with pytest.raises(InvalidInputError, match=r"operators\[1\]\.(charge_station|loss_target)"):
        CompeteInstance((a, b))


@pytest.mark.parametrize(
    ("free", "match"),
    [([1.0], "2 entries"), ([-1.0, 1.0], ">= 0"), ([0.5, 1.0], "whole"), ([np.nan, 1.0], ">= 0")],
)
def test_bad_free_chargers(free: list[float], match: str) -> None:
    a = random_slot_instance(0, n_evs=3, n_rides=1, n_charges=2, n_stations=2)
    if len(free) == 1:
        free = [1.0, 2.0, 3.0]
    with pytest.raises(InvalidInputError, match="free_chargers"):
        CompeteInstance((a,), np.array(free))


def test_defaults_and_names() -> None:
    inst = random_compete_instance(3, n_operators=3, free_chargers=None)
    assert inst.names == ("op1", "op2", "op3")
    assert np.isinf(inst.free_chargers).all()
    with pytest.raises(InvalidInputError, match="names"):
        CompeteInstance(inst.operators, names=("a", "a", "b"))
    with pytest.raises(InvalidInputError, match="operators"):
        CompeteInstance(())
    with pytest.raises(InvalidInputError, match=r"operators\[0\]"):
        CompeteInstance(("x",))  # type: ignore[arg-type]


def test_common_big_m_is_the_largest() -> None:
    inst = random_compete_instance(5, n_operators=2, n_evs=[3, 20])
    ms = [_kernel(op).big_m for op in inst.operators]
    assert inst.big_m == max(ms)
    single = CompeteInstance((inst.operators[0],))
    assert single.big_m == ms[0]
    assert single.bases[0] is _kernel(inst.operators[0]).base
    assert isinstance(inst.operators[0], SlotInstance)
