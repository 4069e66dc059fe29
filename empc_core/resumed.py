"""How a run's steps begin and its decisions are made: from the start (:class:`FreshRun`), or
going on from the log of a run that was cut short (:class:`ResumedRun`, read from the log as a
:class:`~empc_core.resume.ResumePoint`).

The session's step methods hold no branch for a resumed run: they ask the run's
:class:`FreshRun` what a step's state begins as (:meth:`~FreshRun.cut_step`), how attempt ``r``'s
decision is made (:meth:`~FreshRun.decide`) and what comes before its motion
(:meth:`~FreshRun.before_motion`); :meth:`~FreshRun.take_over` is the resumed run's take-over
of everything the log keeps before the first attempt not done. What a replayed answer does to
the person's state is the session's one rule for it (``Session._take_answer``).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from .control.policy import Decision
from .domain import Answer, Attempt, TaskStep
from .drivers.motion import MotionOutcome
from .estimators.base import AnswerSignal
from .resume import AnsweredAttempt, ResumePoint
from .retries import count_step, step_flags

if TYPE_CHECKING:  # (the session imports this module)
    from .session import Session, _Run, _Step

__all__ = ["FreshRun", "ResumedRun"]


class FreshRun:
    """A run from its first step: nothing taken over, every step begins empty, every decision
    is made now (the policy decides, the question is asked)."""

    def __init__(self, session: "Session"):
        self.session = session

    def take_over(self, run: "_Run") -> None:
        """What the run takes over before its first step: nothing."""

    def cut_step(self, step: TaskStep) -> dict[str, Any]:
        """The state ``step`` begins with besides its step (``_Step``'s fields): none."""
        return {}

    def decide(self, run: "_Run", s: "_Step", r: int, attempt: Attempt,
               confidence: float) -> tuple[Decision, Answer | None]:
        """Attempt ``r``'s decision and its task-assistive answer (or None), made now."""
        return self.session._decide(run, s, r, attempt, confidence)

    def before_motion(self, run: "_Run", s: "_Step", r: int, attempt: Attempt) -> None:
        """What comes before attempt ``r``'s motion, after the motion checkpoint: nothing."""


class ResumedRun(FreshRun):
    """A run that goes on from its log (:class:`~empc_core.resume.ResumePoint`): its finished
    steps kept, every logged answer replayed into the person's state, the attempts of the step
    the cut interrupted not run again, an answer given before the cut never asked again, and a
    motion held at the cut brought to the domain's safe state first (:mod:`empc_core.resume`)."""

    def __init__(self, session: "Session", resume: ResumePoint):
        super().__init__(session)
        self.resume = resume
        self.cut_t: int | None = None  # the step the cut interrupted (None: it fell after the last)

    def take_over(self, run: "_Run") -> None:
        """Take over a cut-short run: its plan as revised, its finished steps, every answer it
        logged (replayed into the engagement, its estimator and the workload), its ``g_des``,
        query numbering and retry counts, and which step the cut interrupted."""
        session, resume = self.session, self.resume
        for revision in resume.revisions:  # the plan as the cut run followed it, then its records
            steps = [step_of(e) for e in revision["steps"]]
            if [s.index for s in steps] != [s.index for s in run.plan[len(run.plan) - len(steps):]]:
                raise ValueError(f"resume: the log revises steps {[s.index for s in steps]} of a plan of "
                                 f"{len(run.plan)} steps: not the same run")
            session._revise(run, steps)
        run.records = self._restore(run)
        run.g_des, run.user_chose, run.query_id = resume.g_des, resume.user_chose, resume.query_id
        for i in range(min(resume.next_step, len(run.plan))):
            t = run.plan[i].index
            count_step(run.retry_counts, run.plan[i].skill,
                       *step_flags((d[1:] for d in resume.decisions if d[0] == t), session.task.tau_c))
        if resume.next_step < len(run.plan):  # (all finished: only the session's end was lost)
            self.cut_t = run.plan[resume.next_step].index

    def _restore(self, run: "_Run") -> list[Any]:
        """Replay the log's answered queries (as answers without signals: an estimator's process
        model only), in the log's order, each finished step advancing the workload window, and
        return its finished steps' records."""
        from .session import StepRecord  # (the session imports this module)

        session, resume, plan = self.session, self.resume, run.plan
        by_name = {q.name: q for q in session.queries}
        records = []
        answered = list(resume.answered)
        for i in range(min(resume.next_step + 1, len(plan))):
            t = plan[i].index
            for _, name in [a for a in answered if a[0] == t]:
                if name not in by_name:
                    raise ValueError(f"resume: the log answers query {name!r}, which this domain does not have")
                session._take_answer(run, by_name[name], AnswerSignal(t=t, query=by_name[name], answered=True))
            if i < resume.next_step:
                e = resume.steps[i]
                if (int(e["t"]), e["skill"], e["target"]) != (t, plan[i].skill, plan[i].target):
                    raise ValueError(f"resume: finished step {e['t']} of the log is {e['skill']} {e['target']!r}, the "
                                     f"plan's step {t} is {plan[i].skill} {plan[i].target!r}: not the same run")
                records.append(StepRecord(t=t, skill=e["skill"], target=e["target"], attempts=int(e["attempts"]),
                                          success=bool(e["success"]), queries=tuple(e["queries"]),
                                          engagement=float(e["engagement"]), workload=float(e["workload"]),
                                          g_des=float(e["g_des"]), tau_w=float(e["tau_w"])))
                run.workload.advance()
        return records

    def cut_step(self, step: TaskStep) -> dict[str, Any]:
        """Of the step the cut interrupted, what the log says of it: its attempts done (not run
        again), their decisions, the queries answered and the next attempt's logged answer."""
        t = step.index
        if t != self.cut_t:
            return {}
        resume = self.resume
        done = len(resume.cut_attempts)
        return dict(asked=[n for u, n in resume.answered if u == t], attempts=done, first_r=done,
                    success=bool(resume.cut_attempts) and bool(resume.cut_attempts[-1]["success"]),
                    replay=resume.cut_answer, decisions=[d[1:] for d in resume.decisions if d[0] == t and d[1] < done])

    def decide(self, run: "_Run", s: "_Step", r: int, attempt: Attempt,
               confidence: float) -> tuple[Decision, Answer | None]:
        """An attempt answered before the cut takes its decision and answer from the log and is
        never asked again (when the cut fell between the answer and the plan revision it made,
        the domain hears the answer again); any other attempt is decided now."""
        replayed = s.replay if s.replay is not None and s.replay.attempt == r else None
        if replayed is None:
            return super().decide(run, s, r, attempt, confidence)
        session, t = self.session, s.step.index
        decision, answer = self._replayed(replayed, s.step)
        query = decision.query
        if query.changes_task and not any(int(e["t"]) == t and int(e["attempt"]) == r for e in self.resume.revisions):
            session._on_answer(run, s, r, query, Answer(query.name, replayed.value, replayed.source,
                                                        replayed.response_time_s or 0.0, replayed.correct),
                               attempt, run.query_id)
        return decision, answer

    def _replayed(self, replayed: AnsweredAttempt, step: TaskStep) -> tuple[Decision, Answer | None]:
        """The decision and the answer a cut-short run logged for this attempt."""
        query = self.session.queries.get(replayed.query)
        answer = None
        if query.is_task_assistive(step.skill):
            answer = Answer(query.name, replayed.value, replayed.source,
                            response_time_s=replayed.response_time_s, correct=replayed.correct)
        return Decision(query, forced=replayed.forced), answer

    def before_motion(self, run: "_Run", s: "_Step", r: int, attempt: Attempt) -> None:
        """When the log's run was cut while this attempt's motion was stopped, the arm goes to
        the domain's safe state before the attempt is done again."""
        held = self.resume.cut_stopped
        t = s.step.index
        if t == self.cut_t and r == s.first_r and held is not None:
            self.session._to_safe_state(attempt, s.step, t, r, MotionOutcome.from_event(held), run.emit)


def step_of(event: dict[str, Any]) -> TaskStep:
    """The step a ``plan_revision`` event lists."""
    return TaskStep(int(event["t"]), str(event["skill"]), str(event.get("target", "")), dict(event.get("info") or {}))
