"""The robot-side watchdog's logic (ros2/empc_watchdog, no ROS): the heartbeat lost, cancels
answered, rejected, unanswered and retried, a goal still running after its cancel was
accepted, goals accepted while the heartbeat is silent, and the last resort. Times are the
shipped defaults on a simulated clock."""

from __future__ import annotations

import pytest

from empc_watchdog import CancelCode, CancelRequest, GoalStatus, SwitchRequest, Watchdog, WatchdogParams

TRAJ = "/joint_trajectory_controller/follow_joint_trajectory"
SKILL = "/AcquireFood"


class Sim:
    """Drives the logic as the node does: a tick every check_period_s, heartbeats at 20 Hz."""

    def __init__(self, **params):
        self.dog = Watchdog(WatchdogParams(**params))
        self.now = 0.0
        self.sent: list = []

    def run(self, until: float, beat_hz: float | None = None) -> list:
        """Advance to ``until`` [s]; the requests sent meanwhile, with their times."""
        period, out = self.dog.params.check_period_s, []
        next_beat = (int(self.now * beat_hz + 1e-9) + 1) / beat_hz if beat_hz else None  # due on the 1/beat_hz grid
        while self.now + period <= until + 1e-9:
            self.now = round(self.now + period, 9)
            if next_beat is not None and self.now >= next_beat - 1e-9:
                self.dog.on_heartbeat(self.now)
                next_beat = round(next_beat + 1.0 / beat_hz, 9)
            for request in self.dog.tick(self.now):
                out.append((self.now, request))
        self.sent += out
        return out

    def notes(self) -> list[str]:
        return [n.text for n in self.dog.notes]


def requests_of(sent, kind=CancelRequest):
    return [r for _, r in sent if isinstance(r, kind)]


def test_nothing_is_cancelled_while_the_heartbeat_comes():
    sim = Sim(skill_actions=(SKILL,))
    assert sim.run(5.0, beat_hz=20) == []
    assert sim.dog.state == "alive"


def test_the_heartbeat_lost_cancels_every_goal_of_every_action_after_the_timeout_and_not_before():
    sim = Sim(skill_actions=(SKILL,))
    sim.run(1.0, beat_hz=20)
    last = sim.dog.last_heartbeat
    assert last == pytest.approx(1.0)
    assert sim.run(last + 0.4) == []  # 0.4 s of silence is not yet lost
    sent = sim.run(last + 0.44)
    assert [(round(t, 2), r.action, r.service) for t, r in sent] == [
        (1.42, TRAJ, TRAJ + "/_action/cancel_goal"), (1.42, SKILL, SKILL + "/_action/cancel_goal")]
    assert sim.dog.state == "silent"
    assert "no heartbeat on /empc/heartbeat for 0.42 s: cancelling every goal of " + TRAJ + ", " + SKILL in sim.notes()


def test_an_accepted_cancel_of_an_idle_action_ends_it_without_retries():
    sim = Sim()
    sim.run(1.0, beat_hz=20)
    (_, request), = sim.run(1.42)
    sim.dog.on_cancel_answer(request.id, CancelCode.ERROR_NONE, [], sim.now)
    assert sim.run(10.0) == []
    assert not sim.dog.busy() and not sim.dog.deactivated


def test_a_cancel_answered_but_a_goal_still_executing_is_sent_again():
    sim = Sim()
    sim.run(1.0, beat_hz=20)
    sim.dog.on_status(TRAJ, {"g1": GoalStatus.EXECUTING}, sim.now)
    (_, first), = sim.run(1.5)
    sim.dog.on_cancel_answer(first.id, CancelCode.ERROR_NONE, ["g1"], sim.now)
    answered = sim.now
    sent = sim.run(answered + 0.5)
    assert sent == []  # within stop_timeout_s the goal may still end
    (t, second), = sim.run(answered + 0.6)
    assert second.id != first.id and second.action == TRAJ
    assert t - answered == pytest.approx(0.52)
    assert any("(goal g1 EXECUTING 0.5 s after the cancel was accepted); attempt 1 of 3" in n for n in sim.notes())
    sim.dog.on_cancel_answer(second.id, CancelCode.ERROR_NONE, ["g1"], sim.now)
    sim.dog.on_status(TRAJ, {"g1": GoalStatus.CANCELED}, sim.now)
    assert sim.run(sim.now + 5) == []
    assert not sim.dog.busy()


def test_a_goal_that_ends_after_its_cancel_was_accepted_needs_no_retry():
    sim = Sim()
    sim.run(1.0, beat_hz=20)
    sim.dog.on_status(TRAJ, {"g1": GoalStatus.EXECUTING}, sim.now)
    (_, request), = sim.run(1.5)
    sim.dog.on_cancel_answer(request.id, CancelCode.ERROR_NONE, ["g1"], sim.now)
    sim.dog.on_status(TRAJ, {"g1": GoalStatus.CANCELING}, sim.now)
    sim.run(sim.now + 0.2)
    sim.dog.on_status(TRAJ, {"g1": GoalStatus.CANCELED}, sim.now)
    assert sim.run(sim.now + 5) == []
    assert f"every goal of {TRAJ} has ended" in sim.notes()


def test_rejected_cancels_are_retried_and_the_third_attempt_may_succeed():
    sim = Sim()
    sim.run(1.0, beat_hz=20)
    (_, r1), = sim.run(1.5)
    sim.dog.on_cancel_answer(r1.id, CancelCode.ERROR_REJECTED, [], sim.now)
    (_, r2), = sim.run(sim.now + 0.02)  # sent again at the next tick
    sim.dog.on_cancel_answer(r2.id, CancelCode.ERROR_REJECTED, [], sim.now)
    (_, r3), = sim.run(sim.now + 0.02)
    sim.dog.on_cancel_answer(r3.id, CancelCode.ERROR_NONE, [], sim.now)
    assert sim.run(sim.now + 5) == []
    assert len({r1.id, r2.id, r3.id}) == 3
    assert f"cancel of every goal of {TRAJ} failed (the action server rejected it (ERROR_REJECTED)); attempt 1 of 3: " \
           "sending it again" in sim.notes()
    assert not sim.dog.deactivated


def test_unanswered_cancels_are_retried_then_the_trajectory_controller_is_deactivated():
    sim = Sim()
    sim.run(1.0, beat_hz=20)
    sent = sim.run(3.0)
    cancels, switches = requests_of(sent), requests_of(sent, SwitchRequest)
    times = [round(t, 2) for t, r in sent if isinstance(r, CancelRequest)]
    assert times == [1.42, 1.68, 1.94]  # each after cancel_timeout_s (0.25 s) without an answer
    assert len(cancels) == 3
    switch, = switches
    assert (switch.service, switch.deactivate, switch.strictness, switch.timeout_s) == (
        "/controller_manager/switch_controller", ("joint_trajectory_controller",), 2, 1.0)
    assert [round(t, 2) for t, r in sent if r is switch] == [2.2]
    sim.dog.on_switch_answer(switch.id, True, "", sim.now)
    assert sim.dog.deactivated and not sim.dog.busy()
    assert any("reactivate it by hand: ros2 control switch_controllers --activate joint_trajectory_controller" in n
               for n in sim.notes())
    assert sim.run(10.0) == []  # once per silence


def test_a_missing_cancel_service_counts_as_a_failed_attempt():
    sim = Sim(skill_actions=(SKILL,))
    sim.run(1.0, beat_hz=20)
    sent = []
    for _ in range(4):
        for _, r in sim.run(sim.now + 0.02 if sent else 1.42):
            sent.append(r)
            if isinstance(r, CancelRequest) and r.action == SKILL:
                sim.dog.on_request_failed(r.id, f"no service {r.service}", sim.now)
            elif isinstance(r, CancelRequest):
                sim.dog.on_cancel_answer(r.id, CancelCode.ERROR_NONE, [], sim.now)
    assert [r.action for r in sent if isinstance(r, CancelRequest)] == [TRAJ, SKILL, SKILL, SKILL]
    switch, = [r for r in sent if isinstance(r, SwitchRequest)]  # a skill that cannot be cancelled: the last resort
    assert switch.deactivate == ("joint_trajectory_controller",)
    assert any(f"no service {SKILL}/_action/cancel_goal); attempt 3 of 3: giving up on it" in n for n in sim.notes())


def test_when_the_last_resort_fails_too_it_says_to_press_the_e_stop():
    sim = Sim(cancel_attempts=1, switch_attempts=2)
    sim.run(1.0, beat_hz=20)
    sent = sim.run(1.42)
    sim.dog.on_cancel_answer(requests_of(sent)[0].id, CancelCode.ERROR_REJECTED, [], sim.now)
    (_, s1), = sim.run(sim.now + 0.02)
    sim.dog.on_switch_answer(s1.id, False, "Could not deactivate controller", sim.now)
    (_, s2), = sim.run(sim.now + 0.02)
    sim.dog.on_switch_answer(s2.id, False, "", sim.now)
    assert sim.run(sim.now + 5) == []
    assert sim.dog.gave_up and not sim.dog.deactivated
    assert "could not deactivate joint_trajectory_controller (ok = false; attempt 2 of 2): the arm may still move, " \
           "press the e-stop" in sim.notes()


def test_without_the_last_resort_it_says_to_press_the_e_stop():
    sim = Sim(cancel_attempts=1, deactivate_on_failure=False)
    sim.run(1.0, beat_hz=20)
    (_, r), = sim.run(1.42)
    sim.dog.on_cancel_answer(r.id, CancelCode.ERROR_REJECTED, [], sim.now)
    assert sim.run(sim.now + 5) == []
    assert "the cancels failed and deactivate_on_failure is false: press the e-stop" in sim.notes()


def test_a_goal_accepted_while_the_heartbeat_is_silent_is_cancelled():
    sim = Sim()
    sim.run(1.0, beat_hz=20)
    (_, r), = sim.run(1.5)
    sim.dog.on_cancel_answer(r.id, CancelCode.ERROR_NONE, [], sim.now)
    assert sim.run(3.0) == []
    sim.dog.on_status(TRAJ, {b"late": GoalStatus.ACCEPTED}, sim.now)  # someone's goal, while empc is silent
    (t, again), = sim.run(3.1)
    assert t == pytest.approx(3.02) and again.action == TRAJ
    assert f"goal 6c617465 accepted on {TRAJ} while the heartbeat is silent: cancelling" in sim.notes()


def test_a_goal_accepted_while_the_heartbeat_comes_is_left_alone():
    sim = Sim()
    sim.run(1.0, beat_hz=20)
    sim.dog.on_status(TRAJ, {"g": GoalStatus.EXECUTING}, sim.now)
    assert sim.run(3.0, beat_hz=20) == []


@pytest.mark.parametrize("guard, expected", [(True, 1), (False, 0)])
def test_a_goal_before_the_first_heartbeat_is_cancelled_unless_told_otherwise(guard, expected):
    sim = Sim(guard_before_first_heartbeat=guard)
    sim.dog.on_status(TRAJ, {"g": GoalStatus.EXECUTING}, 0.0)
    assert len(sim.run(0.1)) == expected
    assert sim.dog.state == "waiting"


def test_a_cancel_under_way_is_finished_even_when_the_heartbeat_comes_back():
    sim = Sim()
    sim.run(1.0, beat_hz=20)
    (_, r1), = sim.run(1.42)
    sim.run(1.5, beat_hz=20)  # back
    assert sim.dog.state == "alive"
    sim.dog.on_cancel_answer(r1.id, CancelCode.ERROR_REJECTED, [], sim.now)
    sent = sim.run(1.6, beat_hz=20)
    assert len(requests_of(sent)) == 1  # the rejected cancel is sent again
    assert any(n.startswith("heartbeat back after 0.") for n in sim.notes())


def test_an_answer_to_a_request_given_up_on_is_ignored():
    sim = Sim()
    sim.run(1.0, beat_hz=20)
    (_, r1), = sim.run(1.42)
    (_, r2), = sim.run(1.68)  # r1 unanswered: sent again
    sim.dog.on_cancel_answer(r1.id, CancelCode.ERROR_NONE, [], sim.now)  # late: ignored
    sent = sim.run(1.94)
    assert len(requests_of(sent)) == 1  # r2 still unanswered: a third attempt
    sim.dog.on_cancel_answer(r2.id, CancelCode.ERROR_NONE, [], sim.now)  # (superseded too)
    assert sim.dog.busy()


@pytest.mark.parametrize("params, message", [
    ({"heartbeat_timeout_s": 0}, "parameter heartbeat_timeout_s: 0 is not allowed; a time > 0 [s]"),
    ({"cancel_attempts": 0}, "parameter cancel_attempts: 0 is not allowed; a whole number >= 1"),
    ({"skill_actions": ("AcquireFood",)}, "parameter skill_actions: ('AcquireFood',) is not allowed; a list of "
                                          "action names, each starting with /"),
    ({"trajectory_action": "follow"}, "parameter trajectory_action: 'follow' is not allowed; a name starting with /"),
    ({"check_period_s": 0.3}, "parameter check_period_s: 0.3 is not allowed; at most half of heartbeat_timeout_s "
                              "(0.4 s)"),
    ({"deactivate_on_failure": "yes"}, "parameter deactivate_on_failure: 'yes' is not allowed; true or false"),
])
def test_parameters_that_are_not_allowed_are_refused_naming_them(params, message):
    with pytest.raises(ValueError) as error:
        WatchdogParams(**params)
    assert str(error.value) == message
