"""The optional members of a responder, an observer and a domain, declared once with the
default the session uses for each (``docs/plugin-api.md``, ``empc_register_responders``,
``empc_register_observers`` and ``empc_register_domains``).

A responder must have ``ask(request)``; an observer ``on_event(event)`` and ``close()``. What
else they may have is :class:`ResponderBase`'s members, each with its default: inheriting from
it declares them, and a plugin object that does not inherit is read once per run by
:meth:`ResponderCalls.of` (the one place that looks at which members it has), with the same
defaults. The estimator's contract is :mod:`empc_core.estimators.base`. A domain's optional
members are :class:`~empc_core.domain.Domain`'s methods with their defaults; a domain that does
not inherit from it (duck-typed) gets the same defaults through :meth:`DomainCalls.of`.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Any, Callable, Sequence

from .domain import Domain
from .errors import PluginContractError

__all__ = ["ResponderBase", "ResponderCalls", "DomainCalls", "is_live", "simulates_person"]


class ResponderBase:
    """A responder's optional members and their defaults (``ask`` it must have).

    Attributes:
        live: a person follows the run as it happens (the tablet): a simulated arm then moves
            in real time so that Stop can catch it mid-motion. Default False.
        needs_truth: the session refuses choice and yes/no questions whose
            ``QueryRequest.truth`` is missing (a simulated person answers from it). Default
            False.
        simulated: a simulated person, whose :meth:`true_engagement` is a
            :class:`~empc_core.models.true_user.TrueEngagement` (the ``true_state`` estimator
            reads it). Default False: a real person, whose engagement is unknown.
    """

    live: bool = False
    needs_truth: bool = False
    simulated: bool = False

    def reset(self, seed: int) -> None:
        """Called at the start of every run with a seed of the run's own, for a responder with
        randomness of its own. Default: nothing."""

    def true_engagement(self, params: Any, queries: Any) -> Any:
        """A simulated person's true engagement (:class:`~empc_core.models.true_user.TrueEngagement`),
        recorded as ``g_t`` and moved by every answer. Default: None (a real person)."""
        return None

    def self_report(self, t: int) -> float | None:
        """A self-reported ``g_t`` at the end of step ``t``, or None. Default: None."""
        return None

    def gaze_share(self, t: int, g_des: float) -> tuple[int, int] | None:
        """Of step ``t``'s camera frames with a face, (how many looked at a task target, how
        many), or None. Default: None."""
        return None


_DEFAULTS = ResponderBase()
_METHODS = ("reset", "true_engagement", "self_report", "gaze_share")


@dataclass(frozen=True)
class ResponderCalls:
    """A responder's optional members as the session uses them: its own where it has them,
    else :class:`ResponderBase`'s defaults."""

    live: bool
    needs_truth: bool
    reset: Callable[[int], None]
    true_engagement: Callable[[Any, Any], Any]
    self_report: Callable[[int], float | None]
    gaze_share: Callable[[int, float], tuple[int, int] | None]

    @classmethod
    def of(cls, responder: Any) -> "ResponderCalls":
        return cls(is_live(responder), bool(getattr(responder, "needs_truth", False)),
                   *(getattr(responder, name, None) or getattr(_DEFAULTS, name) for name in _METHODS))


_DOMAIN_HOOKS = ("follow_plan", "on_answer", "on_stop", "on_continue", "use_driver", "safe_motion", "end_run")


@dataclass(frozen=True)
class DomainCalls:
    """A domain's optional members as the session calls them: :class:`~empc_core.domain.Domain`'s
    own (its defaults where a subclass does not override them) or, of a duck-typed domain, its
    own where it has them, else ``Domain``'s defaults applied to it. ``robot`` and
    ``robot_home``: the robot the domain names and its home joint positions [rad], or None.
    ``interaction_request(interaction, attempt)``: the content of a question (a duck-typed
    domain's ``interaction_request``, else its ``query_request``)."""

    robot: str | None
    robot_home: Sequence[float] | None
    interaction_request: Callable[[Any, Any], Any]
    follow_plan: Callable[[Sequence[Any]], None]
    on_answer: Callable[[Any, Any, Any, Sequence[Any]], Any]
    on_stop: Callable[[str], None]
    on_continue: Callable[[str], None]
    use_driver: Callable[[Any], None]
    safe_motion: Callable[[Any, Any], Any]
    end_run: Callable[[], None]

    @classmethod
    def of(cls, domain: Any) -> "DomainCalls":
        if isinstance(domain, Domain):
            return cls(domain.robot, domain.robot_home, domain.interaction_request,
                       *(getattr(domain, name) for name in _DOMAIN_HOOKS))
        return cls(getattr(domain, "robot", None), getattr(domain, "robot_home", None),
                   getattr(domain, "interaction_request", None) or getattr(domain, "query_request", None)
                   or functools.partial(_no_content, domain),
                   *(getattr(domain, name, None) or functools.partial(getattr(Domain, name), domain)
                     for name in _DOMAIN_HOOKS))


def _no_content(domain: Any, interaction: Any, attempt: Any) -> Any:
    raise PluginContractError(f"domain {getattr(domain, 'name', type(domain).__name__)!r} gives no content for "
                              f"interaction type {getattr(interaction, 'name', interaction)!r}: it has neither "
                              "interaction_request nor query_request (inherit from empc_core.domain.Domain and mark "
                              "a method per type with @content(name))")


def simulates_person(responder: Any) -> bool:
    """Whether ``responder`` is a simulated person with a true engagement: its declared
    ``simulated`` (:class:`ResponderBase`), else (a responder that does not inherit from it)
    whether it has ``true_engagement``."""
    if isinstance(responder, ResponderBase):
        return bool(responder.simulated)
    return hasattr(responder, "true_engagement")


def is_live(component: Any) -> bool:
    """Whether a person follows the run through ``component`` (a responder or an observer that
    declares ``live = True``, e.g. the tablet and the monitor)."""
    return bool(getattr(component, "live", False))
