"""Optional members declared once with their defaults: the estimator's (EstimatorBase), the
responder's (ResponderBase) and a duck-typed domain's (Domain's defaults through DomainCalls)."""

from __future__ import annotations

import pytest

from empc_core.capabilities import DomainCalls, ResponderBase, ResponderCalls, simulates_person
from empc_core.domain import InteractionType
from empc_core.errors import PluginContractError
from empc_core.estimators import AnswerSignal, Estimator, EstimatorBase
from empc_core.estimators.base import EstimatorCalls
from empc_core.responders import SimulatedUser, TerminalResponder
from empc_core.tablet.responder import TabletResponder

DRAW = InteractionType("draw", 2, 2, 0.75, frozenset({"skewer"}), "points")


class OnlyObserve:
    """The open-loop interface alone: state, value, observe."""

    def __init__(self):
        self.seen = []
        self.state = None

    def value(self, t):
        return 0.5

    def observe(self, t, impact):
        self.seen.append((t, impact))
        return 0.5


def test_an_estimator_with_observe_alone_gets_every_default():
    est = OnlyObserve()
    calls = EstimatorCalls.of(est)
    calls.observe_answer(AnswerSignal(t=3, query=DRAW, answered=True))
    calls.observe_answer(AnswerSignal(t=4, query=DRAW, answered=False))  # a missed one changes nothing
    assert est.seen == [(3, 0.75)]
    assert calls.estimate(3) is None and calls.planning() is None and calls.profile() is None
    assert calls.observe_report(3, 0.4) is None and calls.observe_gaze(3, 2, 5, 0.6) is None
    assert not isinstance(est, Estimator)  # no observe_answer of its own: the Protocol is what the session calls


def test_an_estimator_that_inherits_keeps_its_own_members():
    class Own(EstimatorBase):
        state = None

        def value(self, t):
            return 0.1

        def observe_answer(self, signal):
            self.last = signal.t

        def profile(self):
            return {"kept": 1}

    own = Own()
    calls = EstimatorCalls.of(own)
    calls.observe_answer(AnswerSignal(t=7, query=DRAW, answered=False))
    assert own.last == 7 and calls.profile() == {"kept": 1} and calls.estimate(7) is None
    assert isinstance(own, Estimator)
    with pytest.raises(NotImplementedError, match="Own defines neither observe nor observe_answer"):
        Own().observe(0, 1.0)


def test_a_responder_with_ask_alone_is_a_real_persons_that_needs_nothing():
    class Bare:
        def ask(self, request):
            return None

    calls = ResponderCalls.of(Bare())
    assert (calls.live, calls.needs_truth) == (False, False)
    assert calls.reset(5) is None and calls.true_engagement(None, None) is None
    assert calls.self_report(2) is None and calls.gaze_share(2, 0.6) is None
    assert not simulates_person(Bare())


def test_the_built_in_responders_declare_what_they_are():
    assert all(issubclass(c, ResponderBase) for c in (SimulatedUser, TerminalResponder, TabletResponder))
    assert SimulatedUser.simulated and SimulatedUser.needs_truth and not SimulatedUser.live
    assert TabletResponder.live and not TabletResponder.simulated and not TerminalResponder.simulated

    class Duck:  # not inheriting: its true_engagement marks it simulated
        def ask(self, request):
            return None

        def true_engagement(self, params, queries):
            return None

    assert simulates_person(Duck())


def test_a_duck_typed_domain_gets_the_domain_defaults_and_a_clear_error_without_content():
    class Duck:
        name = "duck"

    duck = Duck()
    calls = DomainCalls.of(duck)
    assert (calls.robot, calls.robot_home) == (None, None)
    calls.follow_plan(("a", "b"))
    calls.use_driver("the driver")
    assert duck.plan == ("a", "b") and duck.driver == "the driver"  # Domain's defaults keep them
    assert calls.on_answer(DRAW, None, None, ()) is None and calls.safe_motion(None, None) is None
    assert calls.on_stop("tablet") is None and calls.on_continue("tablet") is None
    with pytest.raises(PluginContractError, match="domain 'duck' gives no content for interaction type 'draw'"):
        calls.interaction_request(DRAW, None)

    class Asks(Duck):
        def query_request(self, query, attempt):
            return ("asked", query.name)

        def on_stop(self, source):
            self.stopped = source

    asks = Asks()
    calls = DomainCalls.of(asks)
    assert calls.interaction_request(DRAW, None) == ("asked", "draw")
    calls.on_stop("monitor")
    assert asks.stopped == "monitor"


def test_the_session_probes_no_plugin_for_its_members():
    import ast
    from pathlib import Path

    import empc_core.session as session

    tree = ast.parse(Path(session.__file__).read_text(encoding="utf-8"))
    probes = [(node.lineno, node.func.id) for node in ast.walk(tree) if isinstance(node, ast.Call)
              and isinstance(node.func, ast.Name) and node.func.id in ("getattr", "hasattr", "vars")]
    assert probes == [], f"empc_core/session.py probes with {probes}: declare the member (empc_core.capabilities)"
