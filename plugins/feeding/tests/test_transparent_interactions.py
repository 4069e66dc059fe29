"""The feeding domain's transparent interactions (empc_feeding/interactions.py): "Which one
next?" reorders the rest of the plan, as the log, the monitor and the tablet show it, and a run
cut anywhere after it resumes to the same plan; the bite size reaches the coming attempt; the
explanation asks nothing and changes nothing."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from empc_core.config import load_run_config
from empc_core.control.policy import Decision, DecisionState, Policy
from empc_core.domain import Answer, QueryRequest
from empc_core.observers import JsonlLog, JsonlLogOptions
from empc_core.resume import ResumePoint
from empc_core.runner import build_session
from empc_core.viz.explain import status_markdown
from empc_core.viz.replay import read_sessions
from empc_core.viz.state import MonitorState

ROOT = Path(__file__).resolve().parents[3]
CONFIG = ROOT / "configs" / "feeding_transparent.yaml"


class Script(Policy):
    """Asks ``script[(t, attempt)]`` (an interaction's name), the drawing when forced, else nothing."""

    name = "Script"

    def __init__(self, script):
        self.script = script

    def decide(self, state: DecisionState) -> Decision:
        if state.forced:
            return Decision(state.task_assistive()[0], forced=True)
        name = self.script.get((state.t, state.attempt))
        return Decision(state.queries.get(name) if name else None)


class Chooser:
    """Answers "Which one next?" with the last item offered, the bite size with a bigger bite and
    anything else from the request's truth (a drawing with the ideal points)."""

    source = "script"
    needs_truth = True

    def __init__(self):
        self.asked: list[QueryRequest] = []

    def ask(self, request: QueryRequest) -> Answer:
        self.asked.append(request)
        name = request.query.name
        value = (request.options[-1] if name == "which_next" else "A bigger bite" if name == "bite_size"
                 else request.truth)
        return Answer(name, value, self.source, response_time_s=1.0)


SCRIPT = {(2, 0): "which_next", (3, 0): "bite_size", (4, 0): "explain_next", (6, 0): "which_next"}


def _session(log: Path | None, model: str = "abstract", steps: int = 8, responder=None):
    cfg = load_run_config(CONFIG)
    cfg = cfg.model_copy(update={"domain": cfg.domain.model_copy(update={"options": {
        **cfg.domain.options, "model": model}}), "task": cfg.task.model_copy(update={"steps": steps}),
        # (a tablet here is answered by the test, with no page: nobody presses Start)
        "safety": cfg.safety.model_copy(update={"require_stop_device": False})})
    session = build_session(cfg, extra_observers=[] if log is None else [JsonlLog(JsonlLogOptions(path=log))],
                            responder=responder or Chooser())
    session.policy = Script(SCRIPT)
    return session


def _events(path: Path) -> list[dict]:
    return [e for s in read_sessions(path, warn=lambda text: None) for e in s]


def test_the_three_interactions_are_declared_transparent_and_only_in_their_own_config():
    session = _session(None)
    q = session.domain.queries
    assert (q.get("which_next").form, q.get("which_next").effect) == ("choice", "plan")
    assert (q.get("bite_size").form, q.get("bite_size").effect) == ("choice", "parameter")
    assert (q.get("explain_next").form, q.get("explain_next").effect) == ("explanation", "none")
    # engagement-only exactly for the question that changes nothing (the paper's fake query)
    assert [x.name for x in q if x.engagement_only] == ["shape_mcq"]
    paper = build_session(load_run_config(ROOT / "configs" / "feeding.yaml"))
    assert paper.domain.queries.names == ("shape_mcq", "draw_points")


def test_which_one_next_reorders_the_rest_of_the_plan_as_the_log_and_the_monitor_show(tmp_path):
    log = tmp_path / "run.jsonl"
    chooser = Chooser()
    session = _session(log, responder=chooser)
    planned = [s.target for s in session.domain.task_plan(session._plan_stream.stream(session.seed))]
    result = session.run()
    events = _events(log)
    revisions = [e for e in events if e["event"] == "plan_revision"]
    first = next(r for r in chooser.asked if r.query.name == "which_next")
    # offered: the items left after step 2, in the order they come, in plain words
    later = list(dict.fromkeys(t.rsplit("_", 1)[0] for t in planned[2:]))
    assert first.options == [x.replace("_", " ") for x in later]
    chosen = later[-1]
    assert revisions[0]["t"] == 2 and revisions[0]["query"] == "which_next" and revisions[0]["effect"] == "plan"
    assert revisions[0]["reason"] == f"the person chose the {chosen.replace('_', ' ')} next"
    # the first bite of the chosen item moved to step 3, the others kept their order
    rest = [t.rsplit("_", 1)[0] for t in planned[2:]]
    at = rest.index(chosen)
    expected = planned[:2] + [f"{x}_{3 + i}" for i, x in enumerate([rest[at], *rest[:at], *rest[at + 1:]])]
    assert revisions[0]["targets"] == expected
    assert [s.target for s in result.steps][:3] == expected[:3]
    # the records follow the last revision
    assert [s.target for s in result.steps] == revisions[-1]["targets"]
    # every event of the run is valid against its published schema (empc export's channels)
    jsonschema = pytest.importorskip("jsonschema")
    from empc_core.export.schemas import event_schema

    for e in events:
        name, schema = event_schema(e["event"])
        found = jsonschema.Draft202012Validator(schema).iter_errors({**e, "session": 1})  # (as export numbers it)
        assert not [x.message for x in found], (name, e)
    assert event_schema("plan_revision")[0] == "empc.plan_revision"
    # the monitor follows it: it names the next bites and the revision
    state = MonitorState()
    for e in events:
        state.apply(e)
        if e is revisions[0]:
            break
    assert state.plan == expected and state.upcoming(1) == [expected[2]]
    text = status_markdown(state)
    assert f"next: `{expected[2]}`" in text and "plan revised at step 2 by `which_next`" in text


@pytest.mark.slow
def test_the_bite_size_reaches_the_coming_attempt_and_the_explanation_asks_nothing(tmp_path):
    log = tmp_path / "run.jsonl"
    session = _session(log, model="embodied", steps=4)
    session.run()
    events = _events(log)
    bite = next(e for e in events if e["event"] == "plan_revision" and e["query"] == "bite_size")
    assert bite["t"] == 3 and bite["steps"][0]["info"]["bite"] == "bigger"
    attempt = next(e for e in events if e["event"] == "attempt" and e["t"] == 3)
    assert attempt["info"]["bite"] == "bigger"  # the motion of that very bite carries it
    assert all("bite" not in e.get("info", {}) for e in events if e["event"] == "attempt" and e["t"] != 3)
    said = next(e for e in events if e["event"] == "query" and e["query"] == "explain_next")
    step4 = next(e for e in events if e["event"] == "motion" and e["t"] == 4)
    item = step4["target"].rsplit("_", 1)[0].replace("_", " ")
    assert said["form"] == "explanation" and said["options"] is None and said["subject"] == item
    assert said["prompt"] == f"I'll pick up the {item} next"
    assert not [e for e in events if e["event"] == "plan_revision" and e["query"] == "explain_next"]


def _ends(path: Path) -> list[dict]:
    out = []
    for line in path.read_text().splitlines():
        try:
            event = json.loads(line)
        except ValueError:
            continue
        if event["event"] == "step_end":
            out.append({k: v for k, v in event.items() if k not in ("run_id", "logged_at")})
    return out


@pytest.mark.slow
def test_a_run_cut_anywhere_after_a_revision_resumes_to_the_same_plan(tmp_path):
    full = tmp_path / "full.jsonl"
    whole = _session(full).run()
    lines = full.read_text().splitlines()
    first = next(i for i, line in enumerate(lines) if '"plan_revision"' in line)
    tried = 0
    for cut in range(first - 1, len(lines) - 1):  # just before the first revision, right after it, ..., the end
        part = tmp_path / f"cut{cut}.jsonl"
        part.write_text("\n".join(lines[:cut]) + "\n" + lines[cut][: len(lines[cut]) // 2])
        point = ResumePoint.from_events(_events(part), str(part))
        resumed = _session(part).run(resume=point)
        tried += 1
        assert [s.target for s in resumed.steps] == [s.target for s in whole.steps], cut
        assert resumed.metrics == whole.metrics, cut
        assert _ends(part) == _ends(full), cut
        # every revision the whole run made is in the log once (a resumed run logs none twice)
        events = _events(part)
        assert [(e["t"], e["query"]) for e in events if e["event"] == "plan_revision"] == \
            [(e["t"], e["query"]) for e in _events(full) if e["event"] == "plan_revision"], cut
    assert tried > 10


def test_a_revision_from_an_interaction_that_changes_nothing_is_refused():
    from empc_core.errors import PluginContractError

    session = _session(None)
    domain = session.domain
    original = type(domain).on_answer

    def lies(self, interaction, answer, attempt, remaining):
        revision = original(self, interaction, answer, attempt, remaining)
        if interaction.name == "shape_mcq":
            from empc_core.domain import PlanRevision
            return PlanRevision(tuple(remaining), "a fake query pretending")
        return revision

    domain.on_answer = lies.__get__(domain)
    session.policy = Script({(1, 0): "shape_mcq"})
    with pytest.raises(PluginContractError, match=r"on_answer for 'shape_mcq' revised the plan, but the "
                                                  r"interaction's effect is 'none'"):
        session.run()


def test_the_tablet_follows_the_revised_plan_and_says_what_comes_next():
    pytest.importorskip("starlette")
    from empc_core.tablet import TabletOptions, TabletResponder

    tablet = TabletResponder(TabletOptions(port=0, label_engagement_only=True))
    tablet.start()
    seen: list[dict] = []
    tablet.add_listener(lambda: seen.append(tablet.view()))
    session = _session(None, responder=tablet)
    session.policy = Script({(2, 0): "which_next", (3, 0): "shape_mcq", (4, 0): "explain_next"})
    import threading
    import time

    thread = threading.Thread(target=session.run, daemon=True)
    thread.start()
    offered, labelled = None, {}
    try:
        deadline = time.monotonic() + 30
        while thread.is_alive():
            assert time.monotonic() < deadline
            question = tablet.current
            if question is not None and not question.outcome:
                name = question.request.query.name
                labelled[name] = tablet.view()["question"]["just_for_you"]
                offered = list(question.request.options) if name == "which_next" else offered
                assert tablet.submit(1, question.number, question.request.options[-1]) == "accepted"
            time.sleep(0.005)
    finally:
        tablet.close()
    chosen = offered[-1]
    revised = [v["plan"] for v in seen if v["plan"]["revised"]]
    assert revised and revised[0] == {"now": revised[0]["now"], "next": chosen,
                                      "revised": f"you chose the {chosen} next"}
    # the explanation is said on the screen, asked nothing (no question opened for it)
    assert any(v["said"].startswith("I'll pick up the ") for v in seen)
    assert tablet._number == 2
    # "just for you, it does not change what the robot does" only where that is true
    assert labelled == {"which_next": False, "shape_mcq": True}


class AsksWhichNext(Policy):
    """Asks "Which one next?" at every step where it is offered (the drawing when forced)."""

    name = "AsksWhichNext"

    def decide(self, state: DecisionState) -> Decision:
        if state.forced:
            return Decision(state.task_assistive()[0], forced=True)
        return Decision(state.queries.get("which_next") if "which_next" in state.queries else None)


@pytest.mark.parametrize("model", ["abstract", "embodied"])
def test_which_one_next_is_not_offered_with_one_item_left(model):
    session = _session(None, model=model, steps=12)
    session.policy = AsksWhichNext()
    chooser = session.responder
    session.run()
    asked = [r for r in chooser.asked if r.query.name == "which_next"]
    plan = session.domain.plan
    # asked at every step with a choice left, never with one item (or none) after it
    expected = [s.index for s in plan if len(session.domain.items_left(s)) > 1]
    assert [r.step.index for r in asked] == expected
    assert asked and all(len(r.options) >= 2 for r in asked)
    assert expected[-1] < plan[-1].index  # the last steps (one item left) were not asked
    last = plan[-1]
    assert session.domain.offers(session.domain.queries.get("which_next"), last) is False
    assert session.domain.offers(session.domain.queries.get("bite_size"), last) is True
