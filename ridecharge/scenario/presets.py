"""Named scenarios: the paper's case study and the authors' implementation choices.

- :func:`paper_scenario` -- the paper's case study with the authors'
  parameters (the defaults of every dataclass), plus keyword overrides;
- :data:`AUTHORS_CODE` -- the implementation choices of the authors' code
  that depart from the paper's text, as Scenario overrides;
- :func:`authors_code_scenario` -- :func:`paper_scenario` with all of them.
"""

from __future__ import annotations

from typing import Any

from ridecharge.scenario.core import Scenario

__all__ = ["AUTHORS_CODE", "authors_code_scenario", "paper_scenario"]

#: The authors' implementation choices (SPEC; issue 7), as Scenario overrides.
#: Each departs from the paper's text; :func:`authors_code_scenario` applies
#: them all. Provenance (facts about the authors' public code, which we have
#: not seen): the PUC minimises ``L_s c_RER - sum y_ij x_ij^2`` (linear in
#: ``y``) with a generic LP/QP solver; Algorithm 1 runs exactly two
#: Gauss--Seidel passes without a convergence test; it starts from
#: ``x(0) = 1/m`` on every pair; the RSP solves the square-padded integer
#: program with cost ``1e5`` on infeasible pairs and drops assigned costs
#: above ``1e4``; a busy EV shares only in the first half of its edge and
#: only when the new rider's pickup path plus trip is its remaining route.
#: The last five entries are the mechanisms issue 12 found by reading their
#: code on one demand file: charging starts one minute after the 5 fixed
#: minutes at the station; any EV holding a ride shares (``"authors"``
#: rule, see :func:`ridecharge.fleet.sharing_pickup`); their MILP breaks ties
#: differently from a fixed order (``tie_break="random"``, seeded); their PL
#: leaves out the power of the last charging minute; their surplus is rounded
#: [kW] before the division by the request size. (The fixed 5 minutes on
#: charge trips are the default of every preset, not a switch; their
#: acceptance margin ``0.5 kWh + hops x 1 kWh`` is then our energy rule
#: ``drive x (5 + 10 hops)`` at the paper's parameters.)
AUTHORS_CODE: dict[str, Any] = {
    "puc_loss": "linear",
    "fixed_passes": 2,
    "slot_start": "uniform",
    "rsp_variant": "padded-1e5",
    "sharing_rule": "authors",
    "charge_start_delay_minutes": 1,
    "tie_break": "random",
    "count_last_charging_minute": False,
    "round_surplus": True,
}


def paper_scenario(
    case: str = "case1",
    weather: str = "sunny",
    willingness: float = 1.0,
    **overrides: Any,
) -> Scenario:
    """The paper's case study with the authors' parameters.

    Parameters
    ----------
    case : {"bau", "fossil", "case1", "case2"}
        Simulation case.
    weather : {"sunny", "cloudy_am", "cloudy_pm"}
        PV preset.
    willingness : float
        Share of riders willing to ride-share (case 2), in [0, 1].
    **overrides
        Any field: top-level (``seed=3``), ``group__field``
        (``fleet__n_evs=135``) or an unambiguous nested name
        (``fast_charging=True``).

    Returns
    -------
    Scenario

    Raises
    ------
    gnep.exceptions.InvalidInputError
        On an unknown option or an invalid value.

    Examples
    --------
    >>> s = paper_scenario("case2", "sunny", 0.75, seed=4, n_evs=135)
    >>> s.fleet.n_evs, s.willingness
    (135, 0.75)
    """
    return Scenario(case=case, weather=weather, willingness=willingness).replace(**overrides)


def authors_code_scenario(
    case: str = "case1",
    weather: str = "sunny",
    willingness: float = 1.0,
    **overrides: Any,
) -> Scenario:
    """:func:`paper_scenario` with every implementation choice of the authors' code.

    Applies :data:`AUTHORS_CODE` (linear PUC loss, two fixed Gauss--Seidel
    passes, the uniform fractional start, the padded ``1e5`` RSP program,
    the ``"authors"`` sharing rule, charging one minute after the fixed
    minutes at the station, random tie-breaking, PL without the last
    charging minute, the rounded surplus), then ``overrides``.

    Returns
    -------
    Scenario

    Raises
    ------
    gnep.exceptions.InvalidInputError
        On an unknown option or an invalid value.

    Examples
    --------
    >>> s = authors_code_scenario("case2", willingness=0.75)
    >>> s.puc_loss, s.fixed_passes, s.sharing_rule
    ('linear', 2, 'authors')
    """
    return paper_scenario(case, weather, willingness, **{**AUTHORS_CODE, **overrides})
