"""Candidate spots from an item's mask: on the item, far enough apart for large buttons, the
acquirable region always among them, and a bite from the right spot acquires the item."""

import math

import numpy as np
import pytest

from empc_core.contract import check_request
from empc_core.domain import Answer
from empc_feeding.acquisition import judge
from empc_feeding.candidates import LINE_DIRECTIONS, mask_candidates
from empc_feeding.geometry import inside_shape, to_item_frame
from empc_feeding.render import render_crop


def in_region(domain, item, pixels):
    crop = domain.crops[item.name]
    points = crop.from_px(np.asarray(pixels, dtype=float))
    o = domain.options
    return inside_shape(to_item_frame(points, item.pose), item.shape, item.size, o.geometry,
                        o.acquisition.region_scale[item.shape])


def first_attempt(domain, item):
    step = next(s for s in domain.task_plan(np.random.default_rng(0)) if s.info["item"] == item.name)
    return domain.prepare_attempt(step, 0, np.random.default_rng(0))


@pytest.mark.parametrize("plate", ["thanksgiving", "fruit_salad"])
def test_every_item_has_spots_on_it_apart_and_in_its_acquirable_region(plate, request):
    domain = request.getfixturevalue(plate)
    for item in domain.plate.items:
        attempt = first_attempt(domain, item)
        req = check_request(domain.query_request(domain.queries.get("draw_points"), attempt),
                            domain.queries.get("draw_points"), "feeding")
        spots = np.asarray(req.fields["candidates"])
        mask = domain.crops[item.name].mask
        assert 1 <= len(spots) <= 7, item.name
        assert all(mask[int(v), int(u)] for u, v in spots), f"{item.name}: a spot off the item"
        gaps = [math.dist(a, b) for i, a in enumerate(spots) for b in spots[i + 1:]]
        needed = 2 if item.skill == "scoop" else 1
        assert len(spots) >= needed
        if gaps:
            assert min(gaps) >= 160 / 6 - 0.2, f"{item.name}: spots {min(gaps):.1f} px apart"
        assert in_region(domain, item, spots).sum() >= needed, f"{item.name}: the acquirable region is not among them"


@pytest.mark.parametrize("plate", ["thanksgiving", "fruit_salad"])
def test_a_bite_from_the_spots_in_the_region_acquires_the_item(plate, request):
    """What a person who chose the right spots (and the nearest named direction) gets."""
    domain = request.getfixturevalue(plate)
    for item in domain.plate.items:
        attempt = first_attempt(domain, item)
        req = domain.query_request(domain.queries.get("draw_points"), attempt)
        inside = [p for p, ok in zip(req.fields["candidates"], in_region(domain, item, req.fields["candidates"])) if ok]
        value = {"points": inside[:req.fields["points"]]}
        if req.fields.get("angle"):
            truth = req.truth["angle"]
            value["angle"] = min((d["angle"] for d in req.fields["directions"]),
                                 key=lambda a: abs(math.remainder(a - truth, math.pi)))
        crop = domain.crops[item.name]
        perception = attempt.observation
        action, note = domain._drawn_action(Answer("draw_points", value, "tablet"), perception)
        verdict = judge(action, item, item.skill, domain.options.acquisition, domain.options.geometry)
        assert verdict.inside_region and verdict.acquired, item.name  # a scoop's direction too
        if item.skill != "scoop":
            assert abs(verdict.angle_error_rad) <= math.pi / 8 + 1e-9 and note == ""  # four lines: 22.5° at most
        assert crop is perception.crop


def test_the_four_lines_cover_every_direction_to_within_an_eighth_of_a_turn():
    for degrees in range(0, 180):
        a = math.radians(degrees)
        best = min(abs(math.remainder(a - d["angle"], math.pi)) for d in LINE_DIRECTIONS)
        assert best <= math.pi / 8 + 1e-12


def test_spots_by_hand_on_a_bar_and_on_nothing():
    mask = np.zeros((40, 100), dtype=bool)
    mask[15:25, 10:90] = True  # a bar 80 x 10 px, centre (50, 20)
    # reach along the bar: 0.8 x 40 = 32 px: the centre and one spacing each way; across: 0.8 x 5 < 20
    assert mask_candidates(mask, 20.0) == [[30.0, 20.0], [50.0, 20.0], [70.0, 20.0]]
    assert mask_candidates(mask, 20.0, count=1) == [[50.0, 20.0]]
    assert mask_candidates(np.zeros((5, 5), dtype=bool), 2.0) == []
    small = np.zeros((20, 20), dtype=bool)
    small[8:12, 3:17] = True  # 14 x 4 px, centre (10, 10): reach 0.8 x 6.5 = 5.2 px along, less than 10
    assert mask_candidates(small, 10.0) == [[10.0, 10.0]]
    # two wanted: half a spacing each side of the centre instead, 10 px apart, both on the mask
    assert mask_candidates(small, 10.0, at_least=2) == [[5.0, 10.0], [15.0, 10.0]]
    assert mask_candidates(small, 20.0, at_least=2) == [[10.0, 10.0]]  # +-10 px is off it: the centre stays
    # the bar, four wanted: 10 and 30 px each side of the centre
    assert mask_candidates(mask, 20.0, at_least=4) == [[20.0, 20.0], [40.0, 20.0], [60.0, 20.0], [80.0, 20.0]]


def test_render_crop_mask_matches_what_the_candidates_read(thanksgiving):
    item = thanksgiving.plate.item("turkey")
    crop = render_crop(thanksgiving.plate, item, thanksgiving.options.food_types[item.food],
                       thanksgiving.options.render, thanksgiving.options.geometry)
    assert mask_candidates(crop.mask, 160 / 6) == thanksgiving._candidates(item)
