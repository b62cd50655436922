"""The package's exceptions.

Every error spidersym raises on bad input derives from :class:`SpiderSymError`, itself a
:class:`ValueError`, so ``except ValueError`` keeps working for callers that do not care which
one it is. Errors of CasADi, OSQP or the C compiler are re-raised as one of these.
"""

from __future__ import annotations

__all__ = [
    "SpiderSymError",
    "ValidationError",
    "UnknownLegError",
    "UnreachableError",
    "JointLimitError",
    "ContactError",
    "CodegenError",
    "SolverError",
    "SpiderSymWarning",
]


class SpiderSymError(ValueError):
    """Base class of every spidersym error."""


class ValidationError(SpiderSymError):
    """A value has the wrong shape, is not finite, or lies outside its valid range."""


class UnknownLegError(ValidationError):
    """A leg given by a name or index that the model does not have."""


class UnreachableError(SpiderSymError):
    """An IK target outside the leg's workspace.

    Attributes:
        distance: how far the target lies outside the reachable set [m] (or [rad] for an
            approach angle that the leg plane cannot produce).
        leg: the leg's name, when known.
    """

    def __init__(self, message: str, *, distance: float = float("nan"), leg: str | None = None):
        super().__init__(message)
        self.distance = distance
        self.leg = leg


class JointLimitError(SpiderSymError):
    """A joint solution exists but no branch of it lies inside the joint limits."""


class ContactError(SpiderSymError):
    """Contact kinematics that cannot hold: stance legs that disagree, a foot off its substrate."""


class CodegenError(SpiderSymError):
    """Code generation or compilation of the generated C failed."""


class SolverError(SpiderSymError):
    """A QP backend failed; carries the problem and the solver's answer.

    Attributes:
        problem: the ``qpsolvers.Problem`` that was being solved (or ``None``).
        solution: the solver's answer (or ``None``).
    """

    def __init__(self, message: str, *, problem: object = None, solution: object = None):
        super().__init__(message)
        self.problem = problem
        self.solution = solution


class SpiderSymWarning(UserWarning):
    """Warnings of spidersym: a slower path taken for a reason, an implausible value."""
