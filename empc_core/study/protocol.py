"""One participant's whole session of a study: calibration, the conditions in the assigned
order (a "ready?" screen before each), the questionnaires after each, the post-study
questions; written as it happens (:mod:`.store`) and resumed after the last completed part.

The protocol is a list of *parts*, each named in the participant's ``protocol.jsonl``:
``calibration``, (with ``gaze:`` in the study file) ``consent:camera`` and ``gaze_calibration``,
``ready:K``, ``run:K:CONDITION``, ``after:K:CONDITION:INSTRUMENT``,
``post:INSTRUMENT``. A part is done when the log says ``part_done``; a rerun skips it. Inside a
part, every answer is logged as it is given and never asked again; a run cut short resumes
from its first attempt not done (:mod:`empc_core.resume`).

Who answers is an *agent*: :class:`TabletAgent` (a person, on the participant's tablet) or
:class:`SimulatedAgent` (:mod:`.simulated`).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

from ..config import RunConfig, parse_run_config
from ..defaults import deep_merge
from ..errors import ConfigError
from ..observers import JsonlLog, JsonlLogOptions
from ..resume import ResumePoint
from ..viz.replay import read_sessions
from .design import assign
from .instruments import Item, score_instrument
from .schema import StudyConfig, set_key
from .simulated import SimulatedParticipant, experience_from_events
from .store import ParticipantStore, enrol, read_events, study_digest
from ..gaze.study import StudyGaze
from ..events import ANSWER, SESSION_END, STEP_END

__all__ = ["Part", "parts_of", "condition_config", "run_participant", "TabletAgent", "SimulatedAgent",
           "method_labels"]


@dataclass(frozen=True)
class Part:
    """One part of the protocol: ``name`` (as logged), ``kind`` and its position ``k`` (1, 2,
    … among the conditions; 0 outside them)."""

    name: str
    kind: str  # calibration | consent | gaze_calibration | ready | run | after | post
    k: int = 0
    condition: str = ""
    instrument: str = ""


def parts_of(study: StudyConfig, order: list[str]) -> list[Part]:
    """The participant's parts, in order."""
    parts = [Part("calibration", "calibration")] if study.calibration else []
    if study.gaze is not None:  # the camera: consent first, then the gaze calibration before the first run
        parts += [Part("consent:camera", "consent"), Part("gaze_calibration", "gaze_calibration")]
    for k, name in enumerate(order, 1):
        parts.append(Part(f"ready:{k}", "ready", k, name))
        parts.append(Part(f"run:{k}:{name}", "run", k, name))
        for q in study.questionnaires.after_condition:
            parts.append(Part(f"after:{k}:{name}:{q.name}", "after", k, name, q.name))
    for q in study.questionnaires.after_study:
        parts.append(Part(f"post:{q.name}", "post", 0, "", q.name))
    return parts


def method_labels(order: list[str]) -> dict[str, str]:
    """What the participant calls each condition: "Method 1", "Method 2", … in the order
    tried (the names of the methods are not shown)."""
    return {name: f"Method {k}" for k, name in enumerate(order, 1)}


def condition_config(study: StudyConfig, source: str, condition: str, calibration: dict[str, Any],
                     index: int, between: Any, responder: dict[str, Any] | None = None) -> RunConfig:
    """The run of ``condition`` for participant ``index``: the base run, the condition's
    policy, the calibrated ``g_des``, ``τ_w`` and ``K(q)``, the between-subject level, seed =
    base seed + ``index`` (both conditions see the same world)."""
    spec = next(c for c in study.conditions if c.name == condition)
    data = deep_merge(study.run, {"policy": spec.policy.model_dump()})
    base_seed = int(study.run.get("seed", 0))
    data["seed"] = base_seed + index
    user = dict(data.get("user") or {})
    impacts = dict(user.get("impacts") or {})
    for key, value in calibration.items():
        if key.startswith("impacts."):
            impacts[key.split(".", 1)[1]] = value
        else:
            user[key] = value
    user["impacts"] = impacts
    data["user"] = user
    if study.between is not None:
        data = set_key(data, study.between.key, between)
    if responder is not None:
        data["responder"] = responder
    return parse_run_config(data, f"{source}: {condition}")


# -- agents ------------------------------------------------------------------------------------


class TabletAgent:
    """A person answering on the participant's tablet (a :class:`~empc_core.tablet.TabletResponder`)."""

    simulated = False

    def __init__(self, tablet: Any):
        self.tablet = tablet

    def responder(self, index: int) -> Any:
        return self.tablet

    def answer(self, item: Item, spec: dict[str, Any], check: Callable, demo: Any, context: Any) -> tuple[Any, float]:
        form = self.tablet.ask_form(spec, check, demo)
        return form.value, form.response_time_s

    def ready(self, spec: dict[str, Any]) -> None:
        self.tablet.ask_form(spec, lambda v: None if v is True else "press the button")

    def say(self, text: str, ended: bool = False) -> None:
        self.tablet.say(text, ended)


class SimulatedAgent:
    """A simulated participant (:class:`~.simulated.SimulatedParticipant`)."""

    simulated = True

    def __init__(self, study: StudyConfig, index: int, query_names: list[str]):
        self.study = study
        self.person = SimulatedParticipant(study.simulated, index, query_names)
        self.index = index

    def responder(self, index: int) -> dict[str, Any]:
        r = self.study.simulated.responder
        return {"name": r.name, "options": {**r.options, "seed": self.study.simulated.seed * 100_003 + index}}

    def answer(self, item: Item, spec: dict[str, Any], check: Callable, demo: Any, context: Any) -> tuple[Any, float]:
        self.person.reseed(f"{context.get('part', '')}/{item.id}")  # the same answer however often it resumes
        if context.get("consent"):
            return True, 0.0  # a simulated participant agrees to the camera
        if context.get("maps_to"):
            return self.person.calibrate(item, context["maps_to"]), 0.0
        if item.id == "preferred":
            shown = context["shown"]  # condition -> label
            means = context["means"]
            return shown[self.person.prefer(means)], 0.0
        if item.id.startswith("tlx_pair_"):
            return self.person.tlx_choice(item, context.get("given", {})), 0.0
        return self.person.rate(item, context["experience"]), 0.0

    def ready(self, spec: dict[str, Any]) -> None:
        return None

    def say(self, text: str, ended: bool = False) -> None:
        return None


# -- the runner ----------------------------------------------------------------------------------


def _item_spec(item: Item, title: str, progress: str, options: tuple[str, ...] | None = None) -> dict[str, Any]:
    return {"kind": item.kind, "id": item.id, "prompt": item.prompt, "note": item.note,
            "anchors": list(item.anchors), "options": list(options if options is not None else item.options),
            "step": item.step, "start": item.start, "title": title, "progress": progress,
            "required": item.required}


class _Runner:
    def __init__(self, study: StudyConfig, study_path: str, out: Path, pid: str, agent: Any,
                 control: Any = None, on_part: Callable[[str, str], None] | None = None,
                 session_hook: Callable[[Any], Any] | None = None, redo_gaze: bool = False):
        self.study, self.source, self.out = study, str(study_path), Path(out)
        self.store = ParticipantStore(self.out, pid)
        self.agent = agent
        self.control = control
        self.on_part = on_part or (lambda part, text: None)
        self.session_hook = session_hook
        self.redo_gaze = redo_gaze
        self.gaze = StudyGaze(self) if study.gaze is not None else None

    def _emit(self, event: dict[str, Any]) -> None:
        self.store.log(event)

    def _hold(self, part: str) -> None:
        if self.control is not None:
            self.control.checkpoint(part, 0, 0, lambda e: self._emit({**e, "part": part}))

    # -- enrolment ---------------------------------------------------------------------------

    def enrol(self) -> dict[str, Any]:
        info = self.store.read_json("participant.json")
        digest = study_digest(self.source)
        if info is not None:
            if info.get("study_sha256") != digest:
                raise ConfigError(f"{self.source}: the study file changed since participant {self.store.pid} "
                                  f"started (in {self.store.root}); finish them with the file they started with, "
                                  "or give a new --out")
            return info
        index = enrol(self.out, self.store.pid, getattr(self.agent, "index", None))
        a = assign(index, self.study.condition_names, self.study.between.levels if self.study.between else ())
        info = {"participant": self.store.pid, "index": index, "study": self.study.name,
                "study_file": str(Path(self.source).resolve()), "study_sha256": digest, "order": list(a.order),
                "williams_row": a.row, "block": a.block, "block_size": a.block_size,
                "between": None if self.study.between is None else {"key": self.study.between.key, "level": a.between},
                "simulated": bool(self.agent.simulated)}
        self.store.write_json("participant.json", info)
        self._emit({"event": "enrolled", **{k: info[k] for k in ("index", "order", "between", "simulated")}})
        return info

    # -- parts -------------------------------------------------------------------------------

    def run(self) -> dict[str, Any]:
        info = self.enrol()
        order = list(info["order"])
        self.on_part("enrolled", _enrolment_text(info))
        parts = parts_of(self.study, order)
        done = self.store.done_parts()
        if done:
            self._emit({"event": "resumed", "done": len(done), "parts": len(parts)})
        try:
            for i, part in enumerate(parts, 1):
                if part.name in done and not (self.redo_gaze and part.kind == "gaze_calibration"):
                    continue
                self.on_part(part.name, f"part {i} of {len(parts)}: {part.name}")
                self._emit({"event": "part_start", "part": part.name})
                result = getattr(self, f"_{part.kind}")(part, info, order)
                self._emit({"event": "part_done", "part": part.name, **(result or {})})
        finally:
            if self.gaze is not None:
                self.gaze.close()
        self.agent.say("That's everything. Thank you for taking part!", ended=True)
        self.on_part("end", "finished")
        self.store.close()
        return info

    def _consent(self, part: Part, info: dict, order: list[str]) -> dict[str, Any]:
        from ..gaze.study import consent_items

        items = consent_items(self.study.gaze)
        answers = self._ask_items(part, items, "The camera", lambda item: {"consent": True})
        self._write_once("consent.json", {"camera": bool(answers.get("consent_camera")),
                                          "video": bool(answers.get("consent_video", False)),
                                          "asked": [item.prompt for item in items]})
        return {"camera": bool(answers.get("consent_camera")), "video": bool(answers.get("consent_video", False))}

    def _gaze_calibration(self, part: Part, info: dict, order: list[str]) -> dict[str, Any]:
        return self.gaze.calibrate(part)

    def _ask_items(self, part: Part, items: tuple[Item, ...], title: str, context_of: Callable[[Item], dict],
                   shown_options: Callable[[Item], tuple[str, ...] | None] = lambda item: None,
                   value_of: Callable[[Item, Any], Any] = lambda item, v: v) -> dict[str, Any]:
        given = {k: e["value"] for k, e in self.store.answers(part.name).items()}
        self.agent.say(f"{title}: a few questions")
        for n, item in enumerate(items, 1):
            if item.id in given:
                continue
            self._hold(part.name)
            options = shown_options(item)
            check_item = item if options is None else item.model_copy(update={"options": options})
            spec = _item_spec(item, title, f"Question {n} of {len(items)}", options)
            context = {**context_of(item), "given": given, "part": part.name}
            demo = context.pop("demo", None)
            shown, rt = self.agent.answer(item, spec, check_item.check, demo, context)
            problem = check_item.check(shown)
            if problem:  # an agent's bug, never a person's answer (the tablet checks first)
                raise ConfigError(f"{part.name}: {item.id}: {shown!r} is {problem}")
            value = value_of(item, shown)
            given[item.id] = value
            self._emit({"event": "answer", "part": part.name, "item": item.id, "value": value,
                        **({"shown": shown} if shown != value else {}), "response_time_s": rt})
        return given

    def _calibration(self, part: Part, info: dict, order: list[str]) -> dict[str, Any]:
        demos = self._demos(info) if not self.agent.simulated else {}
        answers = self._ask_items(part, tuple(self.study.calibration), "Before we start",
                                  lambda item: {"maps_to": item.maps_to, "demo": demos.get(item.demo)})
        mapped = {item.maps_to: answers[item.id] / 100.0 for item in self.study.calibration}
        self._write_once("calibration.json", {"answers": answers, "mapped": mapped,
                                              "mapping": "K(q), g_des and tau_w = answer [%] / 100"})
        return {"mapped": mapped}

    def _demos(self, info: dict) -> dict[str, Any]:
        """An example request per demo query type, from the domain (shown, never answered)."""
        from ..runner import build_session

        wanted = {item.demo for item in self.study.calibration if item.demo}
        if not wanted:
            return {}
        cfg = condition_config(self.study, self.source, info["order"][0], {}, info["index"],
                               (info.get("between") or {}).get("level"),
                               responder={"name": "simulated_user", "options": {}})
        session = build_session(cfg, self.source)
        import numpy as np

        rng = np.random.default_rng(0)
        plan = session.domain.task_plan(rng)
        demos = {}
        for query in session.queries:
            if query.name not in wanted:
                continue
            step = next((s for s in plan if query.is_task_assistive(s.skill)), plan[0])
            attempt = session.domain.prepare_attempt(step, 0, rng)
            demos[query.name] = session.domain.query_request(query, attempt)
        return demos

    def _calibrated(self) -> dict[str, Any]:
        data = self.store.read_json("calibration.json")
        return {} if data is None else data["mapped"]

    def _ready(self, part: Part, info: dict, order: list[str]) -> None:
        labels = method_labels(order)
        self._hold(part.name)
        self.agent.ready({"kind": "ready", "title": f"{labels[part.condition]} of {len(order)}",
                          "prompt": f"Next: {labels[part.condition]}. The robot will feed you the items on the plate.",
                          "note": "Press the green button when you are ready. You can press Stop at any time.",
                          "button": "I'm ready. Start", "progress": ""})

    def _run(self, part: Part, info: dict, order: list[str]) -> dict[str, Any]:
        from ..runner import build_session

        labels = method_labels(order)
        log_name = f"run-{part.k}-{part.condition}.jsonl"
        log_path = self.store.file(log_name)
        responder = self.agent.responder(info["index"])
        cfg = condition_config(self.study, self.source, part.condition, self._calibrated(), info["index"],
                               (info.get("between") or {}).get("level"),
                               responder=responder if isinstance(responder, dict) else None)
        simulated_responder = isinstance(responder, dict)
        resume = None
        events = [e for s in read_sessions(log_path, warn=lambda text: None) for e in s] if log_path.exists() \
            and log_path.stat().st_size else []
        if any(e.get("event") == SESSION_END.name for e in events):
            return {"log": log_name, "metrics": next(e["metrics"] for e in reversed(events)
                                                     if e.get("event") == SESSION_END.name)}
        if any(e.get("event") == STEP_END.name for e in events) or any(e.get("event") == ANSWER.name for e in events):
            resume = ResumePoint.from_events(events, str(log_path))
            self._emit({"event": "run_resumed", "part": part.name, "at_step": resume.next_step})
        if isinstance(responder, dict):  # a simulated participant: answers keyed, so a resumed run goes on as it was
            from ..plugins import get_registry
            from ..components import build_component
            from .simulated import KeyedAnswers

            responder = KeyedAnswers(build_component(get_registry(), "responder", "simulated.responder",
                                                     cfg.responder.name, cfg.responder.options, self.source))
        log = JsonlLog(JsonlLogOptions(path=log_path))
        session = build_session(cfg, self.source, extra_observers=[log], responder=responder)
        self.agent.say(f"{labels[part.condition]}: starting")
        if self.session_hook is not None:
            self.session_hook(session)
        watching = self.gaze is not None and self.gaze.start_run(part)
        if watching:
            self.gaze.bind(session)
        try:
            result = session.run(resume=resume)
        finally:
            if watching:
                self.gaze.stop_run(part)
            for obs in session.observers:
                if obs is log:
                    obs.close()
            if not simulated_responder and hasattr(responder, "unbind"):
                responder.unbind()
            session.driver.close()  # each part's own link to the robot (a real arm's), as `empc run` closes its own
        if self.gaze is not None:
            self.gaze.after_run(part)
        self.agent.say("Thank you. A few questions about it next.")
        return {"log": log_name, "metrics": result.metrics.as_dict()}

    def _experience(self, k: int, condition: str):
        from ..models import EngagementParams

        base = parse_run_config(self.study.run, self.source)
        params = EngagementParams(base.engagement.lambda_g, base.engagement.seconds_per_step, base.engagement.g0)
        events = read_events(self.store.file(f"run-{k}-{condition}.jsonl"))
        return experience_from_events(events, self.agent.person.impacts, params)

    def _questionnaire(self, part: Part, order: list[str], title: str, k: int = 0, condition: str = "") -> dict:
        q = next(x for x in (self.study.questionnaires.after_condition if part.kind == "after"
                             else self.study.questionnaires.after_study) if x.name == part.instrument)
        items = q.resolved(order)
        labels = method_labels(order)
        names_of = {v: k2 for k2, v in labels.items()}
        experience = None
        means: dict[str, float] = {}
        if self.agent.simulated:
            if part.kind == "after":
                experience = self._experience(k, condition)
            else:
                for kk, name in enumerate(order, 1):
                    ratings = [e["value"] for e in self.store.events()
                               if e.get("event") == "answer" and str(e.get("part", "")).startswith(f"after:{kk}:")
                               and isinstance(e.get("value"), int) and not isinstance(e.get("value"), bool)
                               and not str(e.get("item", "")).startswith("tlx_")]
                    means[name] = sum(ratings) / len(ratings) if ratings else 0.0

        def is_methods(item: Item) -> bool:
            return item.kind == "choice" and set(item.options) == set(order)

        answers = self._ask_items(
            part, items, title,
            lambda item: {"experience": experience, "means": means, "shown": labels},
            shown_options=lambda item: tuple(labels[o] for o in order) if is_methods(item) else None,
            value_of=lambda item, v: names_of.get(v, v) if is_methods(item) else v)
        scores = score_instrument(q.name, answers)
        name = (f"questionnaire-{k}-{condition}-{q.name}.json" if part.kind == "after" else f"post-{q.name}.json")
        self._write_once(name, {"instrument": q.name, "condition": condition or None, "position": k or None,
                                "answers": answers, "scores": scores})
        return {"scores": scores} if scores else {}

    def _after(self, part: Part, info: dict, order: list[str]) -> dict:
        labels = method_labels(order)
        return self._questionnaire(part, order, f"About {labels[part.condition]}", part.k, part.condition)

    def _post(self, part: Part, info: dict, order: list[str]) -> dict:
        return self._questionnaire(part, order, "At the end")

    def _write_once(self, name: str, data: dict) -> None:
        existing = self.store.read_json(name)
        if existing is None:
            self.store.write_json(name, data)
        elif existing != data:
            raise ConfigError(f"{self.store.file(name)}: already written with other answers; it is never overwritten")


def _enrolment_text(info: dict[str, Any]) -> str:
    """The participant's number, order, level and place in their complete block, in words."""
    between = info.get("between") or {}
    text = f"enrolment number {info['index']}: {' then '.join(info['order'])}"
    if between:
        text += f", {between['key']} = {between['level']}"
    if "block_size" in info:
        text += (f"; place {info['index'] % info['block_size'] + 1} of {info['block_size']} in complete block "
                 f"{info['block'] + 1}")
    return text


def run_participant(study: StudyConfig, study_path: str | Path, out: str | Path, pid: str, agent: Any,
                    control: Any = None, on_part: Callable[[str, str], None] | None = None,
                    session_hook: Callable[[Any], Any] | None = None, redo_gaze: bool = False) -> dict[str, Any]:
    """Run (or resume) participant ``pid``'s protocol into ``out/pid/``; their
    ``participant.json`` content. ``control``: a :class:`~empc_core.run_control.RunControl`
    that holds the protocol between items while stopped; ``on_part(name, text)`` hears each
    part as it starts; ``session_hook(session)`` sees each run's session before it starts (the
    monitor binds there); ``redo_gaze``: do the gaze calibration again (a new one is added, the
    earlier ones kept)."""
    return _Runner(study, str(study_path), Path(out), pid, agent, control, on_part, session_hook, redo_gaze).run()
