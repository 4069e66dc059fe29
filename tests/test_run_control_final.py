"""The session's own stop at a run's early end (``RunControl.stop(final=True)``): no Continue
takes it back, it holds until the next run starts (``release``), and a stop asked for while it
holds is not lost: it holds that next run."""

from __future__ import annotations

from empc_core.run_control import RunControl


def logged(control: RunControl) -> list[tuple[str, str]]:
    out: list[dict] = []
    control.log_pending("decision", 1, 1, out.append)
    return [(e["event"], e["source"]) for e in out]


def test_a_final_stop_refuses_continue_and_release_starts_the_next_run_unheld():
    control, heard = RunControl(), []
    control.add_listener(lambda kind, source: heard.append((kind, source)))
    assert control.stop("operator", "Ctrl-C in the terminal", final=True)
    assert heard == [("stop", "operator")]
    assert not control.resume("tablet")
    assert control.refused.startswith("the run has ended; nothing moves until a new run starts")
    assert control.stopped_by == "operator" and heard == [("stop", "operator")]
    assert not control.release("error")  # not this source's
    assert control.release("operator")
    assert control.stopped_by is None and heard == [("stop", "operator")]  # nobody is told of the release
    assert logged(control) == []  # the ended run's presses stay with it
    assert control.stop("tablet")  # an ordinary stop again
    assert control.resume("tablet")


def test_a_stop_asked_for_while_the_final_one_holds_holds_the_next_run():
    control = RunControl()
    control.stop("error", "an error: RuntimeError: boom", final=True)
    assert not control.stop("robot", "e-stop pressed")  # held already
    control.release("error")
    assert (control.stopped_by, control.reason) == ("robot", "e-stop pressed")
    assert logged(control) == [("stop", "robot")]  # logged at the next run's first checkpoint
    assert control.resume("monitor")


def test_an_ordinary_stop_is_not_released():
    control = RunControl()
    control.stop("tablet")
    assert not control.release("tablet")
    assert control.stopped_by == "tablet"


def test_a_second_ctrl_c_while_one_listener_hears_the_stop_reaches_the_others_first():
    # (at an early end, Ctrl-C again while the arm's listener cancels its goal: the tablet and the
    # monitor still hear the stop, then the Ctrl-C goes on up)
    import pytest

    control, heard = RunControl(), []

    def arm(kind, source):
        heard.append(("arm", kind))
        raise KeyboardInterrupt

    def broken(kind, source):
        raise ValueError("a listener's bug")

    control.add_listener(arm)
    control.add_listener(broken)
    control.add_listener(lambda kind, source: heard.append(("tablet", kind)))
    control.add_listener(lambda kind, source: heard.append(("monitor", kind)))
    with pytest.raises(KeyboardInterrupt):
        control.stop("operator", "Ctrl-C in the terminal", final=True)
    assert heard == [("arm", "stop"), ("tablet", "stop"), ("monitor", "stop")]
    assert control.stopped_by == "operator" and control.final
