"""gnep: compute and verify Nash and generalized Nash equilibria.

A small, generic library: players with costs and (possibly parametric)
convex feasible sets are stacked into a :class:`Game`; :func:`solve` runs
Gauss–Seidel or Jacobi best-response iterations; the VI/QVI formulations,
Fukushima's regularized gap, the Nikaido–Isoda gap and :func:`verify` say,
with numbers, whether a point is an equilibrium. :mod:`gnep.examples` holds
games with known answers.

Imports are lazy (PEP 562): ``import gnep`` or ``import gnep.exceptions``
loads no numerical library; a name such as ``gnep.Game`` or
``gnep.examples`` loads its module (and cvxpy, scipy, sympy as that
module needs them) on first access. ``from gnep import Game, solve`` works
as usual.
"""

from __future__ import annotations

import importlib
import sys
import types

# Not ``typing.TYPE_CHECKING``: importing typing alone would double this module's import time.
TYPE_CHECKING = False
if TYPE_CHECKING:
    from typing import Any

    from . import examples, exceptions
    from .best_response import BestResponse
    from .game import Game, Player
    from .kkt import KKTResult, solve_kkt
    from .lq import LQGame, LQResult, quadratic_player, solve_lq
    from .lq_enumerate import GNEPoint, enumerate_equilibria
    from .merit import MeritResult, NIResult, nikaido_isoda, regularized_gap
    from .multipliers import PlayerMultipliers
    from .results import SolveResult
    from .sets import Box, ConvexSet, CvxpySet, Polyhedron
    from .solvers import solve
    from .symbolic import check_assumptions, game_from_sympy
    from .verify import VerificationReport, verify
    from .vi import QuasiVariationalInequality, VariationalInequality, natural_residual

#: Public name -> submodule that defines it (imported on first access).
_EXPORTS: dict[str, str] = {
    "BestResponse": "best_response",
    "Box": "sets",
    "ConvexSet": "sets",
    "CvxpySet": "sets",
    "GNEPoint": "lq_enumerate",
    "Game": "game",
    "KKTResult": "kkt",
    "LQGame": "lq",
    "LQResult": "lq",
    "MeritResult": "merit",
    "NIResult": "merit",
    "Player": "game",
    "PlayerMultipliers": "multipliers",
    "Polyhedron": "sets",
    "QuasiVariationalInequality": "vi",
    "SolveResult": "results",
    "VariationalInequality": "vi",
    "VerificationReport": "verify",
    "check_assumptions": "symbolic",
    "enumerate_equilibria": "lq_enumerate",
    "game_from_sympy": "symbolic",
    "natural_residual": "vi",
    "nikaido_isoda": "merit",
    "quadratic_player": "lq",
    "regularized_gap": "merit",
    "solve": "solvers",
    "solve_kkt": "kkt",
    "solve_lq": "lq",
    "verify": "verify",
}

#: Submodules reachable as attributes of the package (``gnep.examples``).
_SUBMODULES: frozenset[str] = frozenset(
    {
        "best_response",
        "certify",
        "examples",
        "exceptions",
        "game",
        "kkt",
        "lcp",
        "lq",
        "lq_enumerate",
        "merit",
        "multipliers",
        "prices",
        "qp",
        "results",
        "sets",
        "solvers",
        "symbolic",
        "testproblems",
        "verify",
        "verify_vi",
        "vi",
    }
)

__all__ = [
    "BestResponse",
    "Box",
    "ConvexSet",
    "CvxpySet",
    "GNEPoint",
    "Game",
    "KKTResult",
    "LQGame",
    "LQResult",
    "MeritResult",
    "NIResult",
    "Player",
    "PlayerMultipliers",
    "Polyhedron",
    "QuasiVariationalInequality",
    "SolveResult",
    "VariationalInequality",
    "VerificationReport",
    "check_assumptions",
    "enumerate_equilibria",
    "examples",
    "exceptions",
    "game_from_sympy",
    "natural_residual",
    "nikaido_isoda",
    "quadratic_player",
    "regularized_gap",
    "solve",
    "solve_kkt",
    "solve_lq",
    "verify",
]


def __getattr__(name: str) -> Any:
    """Import the submodule behind a public name on first access (PEP 562)."""
    if name in _EXPORTS:
        module = importlib.import_module(f".{_EXPORTS[name]}", __name__)
        value = getattr(module, name)
    elif name in _SUBMODULES:
        value = importlib.import_module(f".{name}", __name__)
    else:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    globals()[name] = value  # later accesses skip this function
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__) | _SUBMODULES)


class _Package(types.ModuleType):
    """The package module; keeps ``gnep.verify`` the function.

    Importing the submodule ``gnep.verify`` makes the import system set the
    package attribute ``verify`` to the module; the eager package used to
    rebind it to the function right after, and this keeps that behaviour.
    """

    def __setattr__(self, name: str, value: Any) -> None:
        if name == "verify" and isinstance(value, types.ModuleType):
            value = value.verify
        super().__setattr__(name, value)


sys.modules[__name__].__class__ = _Package
