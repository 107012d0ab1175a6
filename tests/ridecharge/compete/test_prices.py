"""The operators' variational equilibrium (one joint HiGHS LP) against gnep's exact LQ solver.

With the incentives fixed, every operator's cost is linear and the shared set ``X`` is a
polyhedron: the sub-game is a linear-quadratic game with ``Q = 0``, ``C = 0``, whose
variational equilibrium :func:`gnep.lq.solve_lq` computes by its active-set / Lemke route,
an algorithm independent of the HiGHS simplex behind
:func:`ridecharge.compete.variational_point`. Both must reach the same potential (the VE's
value; the points may differ on ties), and gnep.verify must call the LQ point a variational
equilibrium of :func:`ridecharge.compete.operators_game`.
"""

from __future__ import annotations

import numpy as np
import pytest

import gnep
from gnep.lq import LQGame, solve_lq
from ridecharge.compete import operators_game, random_compete_instance, variational_point
from ridecharge.compete.game import _Layout, shared_polyhedron


@pytest.mark.parametrize("seed", range(6))
def test_joint_lp_ve_matches_gnep_exact_lq_solver(seed: int) -> None:
    inst = random_compete_instance(seed, n_operators=2, n_evs=8)
    y_rides = [np.clip(op.ride_fixed_incentive, *op.ride_bounds) for op in inst.operators]
    y_charges = [np.zeros((op.n_evs, op.n_charges)) for op in inst.operators]
    game = operators_game(inst, y_rides, y_charges)
    A, b, _, n_station_rows = shared_polyhedron(_Layout(inst))
    z0 = np.zeros(game.n)
    costs = [game.gradient(i, z0) for i in range(game.n_players)]  # constant: linear costs
    sizes = [c.size for c in costs]
    lq = LQGame(Q=[np.zeros((s, s)) for s in sizes],
                C=[np.zeros((s, game.n - s)) for s in sizes], c=costs,
                lower=np.zeros(game.n), upper=np.ones(game.n),
                A_shared=A.toarray(), b_shared=b)
    res = solve_lq(lq)
    assert res.status == "solved", res.message
    potential = sum(float(c @ res.z[game.slices[i]]) for i, c in enumerate(costs))
    _, point = variational_point(inst, y_rides, y_charges)
    assert potential == pytest.approx(point.value, rel=1e-9, abs=1e-9)
    report = gnep.verify(game, res.z)
    assert report.verdict == "equilibrium" and report.variational == "yes", report
    # the capacity really binds somewhere in these instances (else the test says little)
    assert n_station_rows > 0
    rows = slice(A.shape[0] - n_station_rows, A.shape[0])
    assert np.any(np.isclose(A.toarray()[rows] @ res.z, b[rows]))
