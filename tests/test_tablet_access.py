"""Access on the tablet without a browser: the switch keys and the Stop key, the drawing aids a
domain gives (candidate spots, named directions) and their checks, and time the person controls
("More time", the warning, no limits)."""

from __future__ import annotations

import math
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from pydantic import ValidationError

sys.path.insert(0, str(Path(__file__).resolve().parent / "viz"))

from ui_harness import wait_for  # noqa: E402

from empc_core.contract import check_request  # noqa: E402
from empc_core.domain import NoAnswer, QueryRequest, InteractionType, TaskStep  # noqa: E402
from empc_core.errors import PluginContractError  # noqa: E402
from empc_core.tablet import TabletOptions, TabletResponder  # noqa: E402
from empc_core.pictures.aids import COMPASS, aid_problem, candidates, directions, grid_candidates  # noqa: E402
from empc_core.tablet.question import Question  # noqa: E402
from empc_core.tablet.switches import STOP_KEY, ScanOptions  # noqa: E402


def drawing(fields=None, image=True, kind="points"):
    query = InteractionType("draw", 2, 2, 1.0, frozenset({"poke"}), kind)
    img = np.zeros((100, 200, 3), dtype=np.uint8) if image else None
    return QueryRequest(query, TaskStep(1, "poke", "carrot_1"), 0, "Tap where the fork should go in", image=img,
                        fields=fields if fields is not None else {"points": 1, "angle": True})


# ---------------------------------------------------------------- switches and the Stop key


def test_scan_defaults_are_the_common_switch_keys_and_the_page_gets_keyboard_event_keys():
    scan = ScanOptions()
    assert scan.mode == "off" and scan.interval_s == 1.5
    assert scan.move_keys == ["Space", "1"] and scan.select_keys == ["Enter", "2"]
    view = ScanOptions(mode="two_switch").view()
    assert view["move"] == [" ", "1"] and view["select"] == ["Enter", "2"]
    assert view["names"] == {"move": ["Space", "1"], "select": ["Enter", "2"]}
    assert TabletOptions(scan={"mode": "one_switch", "interval_s": 0.5}).scan.interval_s == 0.5
    assert TabletOptions(scan={"mode": False}).scan.mode == "off"  # YAML's `mode: off`


@pytest.mark.parametrize("given, message", [
    ({"move_keys": ["Escape"]}, "Escape is the tablet's Stop key and cannot be a switch"),
    ({"select_keys": ["Space"]}, "['Space'] are both move_keys and select_keys"),
    ({"move_keys": ["Spacebar"]}, "scan.move_keys: 'Spacebar' is not a key name"),
    ({"select_keys": [3.5]}, "scan.select_keys: 3.5 is not a key name"),
    ({"select_keys": [12]}, "scan.select_keys: 12 is not a key name"),
    ({"interval_s": 0.2}, "greater than or equal to 0.5"),
    ({"interval_s": 6}, "less than or equal to 5"),
    ({"mode": "three_switch"}, "'off', 'one_switch' or 'two_switch'"),
    ({"move_keys": []}, "at least 1 item"),
])
def test_bad_switch_settings_are_refused_naming_the_field_and_what_is_allowed(given, message):
    with pytest.raises(ValidationError) as error:
        TabletOptions(scan=given)
    assert message in str(error.value)


def test_the_stop_key_is_escape_and_a_letter_switch_is_kept_as_the_browser_reports_it():
    assert STOP_KEY == "Escape"
    assert ScanOptions(move_keys=["A"], select_keys=["F7"]).move_keys == ["a"]
    assert ScanOptions(move_keys=[1], select_keys=["Enter", 2]).select_keys == ["Enter", "2"]  # YAML's numbers
    assert TabletResponder(TabletOptions(port=0)).view()["access"]["stop_key"] == "Escape"


# ---------------------------------------------------------------- drawing aids


def test_a_drawing_without_candidates_gets_a_three_by_three_grid_and_the_compass():
    assert grid_candidates((120, 60)) == [[20.0, 10.0], [60.0, 10.0], [100.0, 10.0], [20.0, 30.0], [60.0, 30.0],
                                          [100.0, 30.0], [20.0, 50.0], [60.0, 50.0], [100.0, 50.0]]
    view = Question(1, drawing(), time.monotonic()).view("tok", 0)
    assert view["candidates_from"] == "grid" and view["candidates"][4] == [100.0, 50.0]
    labels = [d["label"] for d in view["angle"]["directions"]]
    assert labels == [w for _, w in COMPASS] and view["angle"]["prompt"] == "Which way should it point?"
    # a range of half a turn keeps the compass directions inside it
    half = directions({}, -math.pi / 2, math.pi / 2)
    assert [d["label"] for d in half] == ["Right", "Up and to the right", "Up", "Down", "Down and to the right"]


def test_the_domains_candidates_and_directions_are_shown_as_given():
    fields = {"points": 1, "angle": True, "candidates": [[10, 20], [150.5, 80]], "angle_prompt": "Which way?",
              "directions": [{"label": " Side to side ", "angle": 0.0}, {"label": "Up and down", "angle": 1.5708}]}
    view = Question(1, drawing(fields), time.monotonic()).view("tok", 0)
    assert view["candidates"] == [[10.0, 20.0], [150.5, 80.0]] and view["candidates_from"] == "domain"
    assert view["angle"]["directions"] == [{"label": "Side to side", "angle": 0.0},
                                           {"label": "Up and down", "angle": 1.5708}]
    assert view["angle"]["prompt"] == "Which way?"
    assert candidates({}, (30, 30))[1] == "grid"
    choice = Question(2, drawing({}, kind="choice"), time.monotonic()).view("tok", 0)
    assert choice["candidates"] is None  # only a drawing has spots


@pytest.mark.parametrize("fields, problem", [
    ({"candidates": []}, "must be a list of 1 to 12 points"),
    ({"candidates": [[1, 2]] * 13}, "must be a list of 1 to 12 points"),
    ({"candidates": [[1, "a"]]}, "holds [1, 'a']; each candidate is [x, y] in image pixels"),
    ({"candidates": [[1, float("nan")]]}, "each candidate is [x, y]"),
    ({"candidates": [[250, 10]]}, "holds [250, 10], outside the 200 x 100 px picture (x in [0, 200], y in [0, 100])"),
    ({"directions": [{"label": "Up", "angle": 1.0}]}, "the drawing asks for no angle"),
    ({"angle": True, "directions": [{"label": "", "angle": 1.0}]}, "each direction is {'label': words, 'angle': rad}"),
    ({"angle": True, "directions": [{"label": "Up"}]}, "each direction is {'label': words, 'angle': rad}"),
    ({"angle": True, "directions": [{"label": "x", "angle": 0.0}] * 9}, "1 to 8 directions"),
    ({"angle_prompt": ""}, "fields['angle_prompt'] must be words"),
])
def test_bad_drawing_aids_are_a_contract_error_naming_the_field(fields, problem):
    assert problem in aid_problem(fields, (200, 100))
    request = drawing(fields)
    with pytest.raises(PluginContractError) as error:
        check_request(request, request.query, "domain 'picture' (plugin tests)")
    assert str(error.value).startswith("domain 'picture' (plugin tests): query_request for 'draw': ")
    assert problem in str(error.value)


def test_candidates_on_a_drawing_without_a_picture_are_checked_against_the_blank_canvas():
    request = drawing({"points": 1, "candidates": [[600, 400]]}, image=False)
    assert check_request(request, request.query, "d") is request  # the canvas is 640 x 480
    request = drawing({"points": 1, "candidates": [[700, 400]]}, image=False)
    with pytest.raises(PluginContractError, match="outside the 640 x 480 px picture"):
        check_request(request, request.query, "d")


# ---------------------------------------------------------------- time the person controls


def engagement_only():
    query = InteractionType("colour", 1, 1, 0.5, frozenset(), "choice")
    return QueryRequest(query, TaskStep(1, "look", "item_1"), 0, "Which colour?", options=["red", "blue"], truth="red")


def ask_in_thread(t, req):
    box = {}
    thread = threading.Thread(target=lambda: box.setdefault("answer", t.ask(req)), daemon=True)
    thread.start()
    wait_for(lambda: t.current is not None, what="the question")
    return thread, box


def test_more_time_adds_the_limit_at_least_ten_times_and_the_log_says_how_often(tablet):
    t = tablet(on_timeout="proceed", timeout_s=30.0)
    thread, box = ask_in_thread(t, engagement_only())
    q = t.current
    first = q.deadline
    assert t.view()["access"]["more_time"] == {"presses": 10, "add_s": 30.0} and t.view()["access"]["warn_s"] == 20.0
    assert [t.more_time(q.number) for _ in range(11)] == ["added"] * 10 + ["no more"]
    assert q.deadline == pytest.approx(first + 300.0) and q.more_time == 10  # 11 x the limit in all
    assert t.view()["question"]["more_time"] == 10
    assert t.more_time(q.number + 1) == "stale"
    assert t.submit(1, q.number, "red") == "accepted"
    thread.join(5)
    assert box["answer"].details == {"tablet_question": 1, "more_time": 10}


def test_more_time_while_stopped_adds_to_the_time_left_and_a_lapse_names_the_whole_wait(tablet):
    from empc_core.run_control import RunControl

    t = tablet(on_timeout="proceed", timeout_s=0.4, more_time=10)
    control = RunControl()
    t.use_control(control)
    thread, box = ask_in_thread(t, engagement_only())
    q = t.current
    control.stop("tablet")
    left = q.left_s
    assert t.more_time(q.number) == "added" and q.left_s == pytest.approx(left + 0.4)
    control.resume("tablet")
    thread.join(5)
    assert box["answer"] == NoAnswer("timeout: no answer within 0.8 s (on_timeout: proceed)",
                                     {"tablet_question": 1, "more_time": 1})


def test_a_question_asked_while_stopped_lapses_its_whole_time_after_continue(tablet):
    from empc_core.run_control import RunControl

    t = tablet(on_timeout="proceed", timeout_s=0.3)
    control = RunControl()
    t.use_control(control)
    control.stop("tablet")
    thread, box = ask_in_thread(t, engagement_only())
    time.sleep(0.6)  # twice the limit, stopped: it must still be open
    assert t.current.outcome == "" and t.current.left_s == pytest.approx(0.3)
    control.resume("tablet")
    started = time.monotonic()
    thread.join(5)
    assert box["answer"] == NoAnswer("timeout: no answer within 0.3 s (on_timeout: proceed)", {"tablet_question": 1})
    assert time.monotonic() - started >= 0.25


def test_a_question_without_a_limit_takes_no_more_time(tablet):
    t = tablet(on_timeout="wait")  # the switch that turns every limit off (the default)
    thread, box = ask_in_thread(t, engagement_only())
    assert t.view()["question"]["remaining_s"] is None
    assert t.more_time(t.current.number) == "no limit"
    t.submit(1, t.current.number, "blue")
    thread.join(5)


@pytest.mark.parametrize("given, message", [
    ({"more_time": 9}, "more_time\n  Input should be greater than or equal to 10"),
    ({"warn_s": 10}, "warn_s\n  Input should be greater than or equal to 20"),
    ({"text_size": 120}, "text_size\n  Input should be 100, 150 or 200"),
])
def test_time_and_display_settings_are_checked(given, message):
    with pytest.raises(ValidationError) as error:
        TabletOptions(**given)
    assert message in str(error.value)


def test_the_display_the_page_starts_with_comes_from_the_options():
    view = TabletResponder(TabletOptions(port=0, text_size=200, high_contrast=True, read_aloud=True)).view()
    assert view["access"]["display"] == {"text_size": 200, "high_contrast": True, "read_aloud": True}
    assert view["access"]["scan"]["mode"] == "off"
