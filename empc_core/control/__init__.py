"""E-MPC and the baselines, all behind one :class:`Policy` interface."""

from .enumeration import enumerate_solve
from .policy import Decision, DecisionState, Policy
from .problem import Evaluation, MPCProblem, evaluate
from .solver import Solution, branch_and_bound

__all__ = [
    "Decision",
    "DecisionState",
    "Evaluation",
    "MPCProblem",
    "Policy",
    "Solution",
    "branch_and_bound",
    "enumerate_solve",
    "evaluate",
    "forget",
    "solve",
]

#: Problems with at most this many action sequences are solved by enumeration, which is
#: cheaper there than branch and bound; both are exact.
ENUMERATION_LIMIT = 2048


def solve(problem: MPCProblem) -> Solution:
    """The exact optimum, by enumeration for small problems and branch and bound otherwise."""
    if problem.n_actions**problem.horizon <= ENUMERATION_LIMIT:
        return enumerate_solve(problem)
    return branch_and_bound(problem)


def forget() -> None:
    """Empty every memory the controller keeps in this process: solved problems (E-MPC's
    ``cache_size``), compiled enumerations and the arrays problems share. Nothing a decision
    returns depends on them, only how long it takes; a long command calls this between its
    phases so that the next one can reuse the memory (``empc robustness`` before its report)."""
    from . import empc, enumeration, problem

    for module in (empc, enumeration, problem):
        module.forget()
