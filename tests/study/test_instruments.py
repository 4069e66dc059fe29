"""NASA-TLX and SUS scored by their published rules, on worked examples computed by hand."""

import pytest

from empc_core.study.instruments import (INSTRUMENTS, Item, score_instrument, score_sus, score_tlx_raw,
                                         score_tlx_weighted, tlx_pairs)

RATINGS = {"mental_demand": 70, "physical_demand": 20, "temporal_demand": 50, "performance": 30,
           "effort": 60, "frustration": 40}


def test_sus_worked_examples():
    # odd items contribute x - 1, even items 5 - x; the sum times 2.5
    assert score_sus([4, 2, 4, 1, 5, 1, 5, 1, 5, 1]) == 92.5  # (3+3+4+4+4) + (3+4+4+4+4) = 37
    assert score_sus([3] * 10) == 50.0
    assert score_sus([5, 1] * 5) == 100.0 and score_sus([1, 5] * 5) == 0.0
    assert score_sus([5, 2, 4, 1, 4, 2, 5, 1, 4, 3]) == 82.5  # (4+3+3+4+3) + (3+4+3+4+2) = 33
    with pytest.raises(ValueError, match="ten whole numbers 1 to 5"):
        score_sus([3] * 9)


def test_tlx_raw_is_the_mean_of_the_six_subscales():
    assert score_tlx_raw(RATINGS) == pytest.approx(270 / 6)
    with pytest.raises(ValueError, match="missing"):
        score_tlx_raw({k: v for k, v in RATINGS.items() if k != "effort"})


def test_tlx_weighted_by_hand():
    # tallies: mental 5, effort 4, temporal 3, frustration 2, performance 1, physical 0 (sum 15)
    rank = ["mental_demand", "effort", "temporal_demand", "frustration", "performance", "physical_demand"]
    choices = {(a, b): min(a, b, key=rank.index) for a, b in tlx_pairs()}
    assert len(tlx_pairs()) == 15
    expected = (5 * 70 + 4 * 60 + 3 * 50 + 2 * 40 + 1 * 30 + 0 * 20) / 15  # = 56.666…
    assert score_tlx_weighted(RATINGS, choices) == pytest.approx(expected)
    assert expected == pytest.approx(56.6666667)


def test_score_instrument_from_item_answers():
    answers = {f"tlx_{k}": v for k, v in RATINGS.items()}
    assert score_instrument("nasa_tlx_raw", answers) == {"tlx_raw": pytest.approx(45.0)}
    titles = dict(zip(["mental_demand", "physical_demand", "temporal_demand", "performance", "effort", "frustration"],
                      ["Mental Demand", "Physical Demand", "Temporal Demand", "Performance", "Effort", "Frustration"]))
    for a, b in tlx_pairs():  # always the first of the pair: mental 5, physical 4, temporal 3, ...
        answers[f"tlx_pair_{a}__{b}"] = titles[a]
    got = score_instrument("nasa_tlx_weighted", answers)
    assert got["tlx_weighted"] == pytest.approx((5 * 70 + 4 * 20 + 3 * 50 + 2 * 30 + 1 * 60) / 15)
    assert score_instrument("sus", {f"sus_{i}": 3 for i in range(1, 11)}) == {"sus": 50.0}
    assert score_instrument("sus", {"sus_1": 3}) == {}  # incomplete: no score, never a guess


def test_the_papers_items_verbatim_and_item_checks():
    items = {i.id: i for i in INSTRUMENTS["paper_post_method"]}
    assert items["engagement_tracking"].prompt == ("For the last method, how successful was it for keeping you "
                                                   "engaged at your desired engagement level?")
    assert items["workload_acceptable"].kind == "yes_no"
    rating = items["task_success"]
    assert rating.check(3) is None and rating.check(0) == "not a whole number 1 to 5"
    assert rating.check(True) is not None and rating.check(None) == "an answer is needed"
    level = Item(id="x", kind="level", prompt="?", step=10)
    assert level.check(40) is None and level.check(45) == "not a multiple of 10 from 0 to 100"
    assert Item(id="c", kind="text", prompt="?").check(None) is None
    with pytest.raises(ValueError, match="5 anchors"):
        Item(id="r", kind="rating", prompt="?", anchors=("a", "b"))
