"""Plate presets, inline plates and the checks made when a config is loaded."""

import textwrap

import pytest
from pydantic import ValidationError

from empc_core.config import load_run_config
from empc_core.errors import ConfigError
from empc_core.runner import build_session
from empc_feeding.domain import FeedingOptions
from empc_feeding.plates import Plate, plates_file, resolve_plate

ITEM = {"name": "turkey", "food": "turkey", "shape": "square", "size": [0.05, 0.04], "pose": [0.0, 0.0, 0.0],
        "skill": "skewer"}


def inline_plate(*items, centre=(0.45, 0.0, 0.02), radius=0.13) -> dict:
    return {"name": "test_plate", "centre": list(centre), "radius": radius, "items": list(items)}


@pytest.mark.parametrize("name", ["thanksgiving", "fruit_salad"])
def test_presets_load_with_reachable_items_on_the_plate(name, embodied_options):
    plate = embodied_options(plate=name).plate
    assert isinstance(plate, Plate) and plate.name == name
    assert len(plate.items) >= 6
    assert all(plate.on_plate(item) for item in plate.items)
    assert {item.food for item in plate.items} <= set(plates_file()["food_types"])
    assert 0.3 <= plate.centre[0] <= 0.6 and 0.0 <= plate.centre[2] <= 0.1


def test_presets_cover_every_skill_and_thanksgiving_has_a_twirl_item():
    skills = {name: {i.skill for i in resolve_plate(name).items} for name in ("thanksgiving", "fruit_salad")}
    assert skills["thanksgiving"] == {"skewer", "scoop", "twirl"}
    assert "scoop" in skills["fruit_salad"] and "skewer" in skills["fruit_salad"]


def test_to_base_adds_the_plate_centre():
    plate = resolve_plate("thanksgiving")
    base = plate.to_base([[0.01, -0.02], [0.0, 0.0]])
    assert base.shape == (2, 3)
    assert base[0].tolist() == pytest.approx([plate.centre[0] + 0.01, plate.centre[1] - 0.02, plate.centre[2]])
    assert base[1].tolist() == pytest.approx(list(plate.centre))


def test_inline_plate_is_used(embodied_options):
    options = embodied_options(plate=inline_plate(ITEM))
    assert options.plate.name == "test_plate" and options.plate.item("turkey").size == (0.05, 0.04)


def test_unknown_preset_lists_the_presets():
    with pytest.raises(ValidationError, match="unknown plate 'buffet'.*fruit_salad.*thanksgiving"):
        FeedingOptions.model_validate({"model": "embodied", "plate": "buffet"})


@pytest.mark.parametrize("change, message", [
    ({"food": "pie"}, "item 'turkey' has food type 'pie'"),
    ({"size": [0.02, 0.04]}, "length >= width > 0"),
    ({"skill": "cut"}, "skill"),
])
def test_bad_items_are_rejected(change, message):
    with pytest.raises(ValidationError, match=message):
        FeedingOptions.model_validate({"model": "embodied", "plate": inline_plate({**ITEM, **change})})


def test_repeated_item_names_are_rejected():
    with pytest.raises(ValidationError, match="repeated: \\['turkey'\\]"):
        FeedingOptions.model_validate({"model": "embodied", "plate": inline_plate(ITEM, ITEM)})


def test_item_off_its_plate_is_rejected():
    off = {**ITEM, "name": "roll", "pose": [0.11, 0.0, 0.0]}
    with pytest.raises(ValidationError, match="item 'roll' at \\(0.560, 0.000, 0.020\\) is not on plate 'test_plate'"):
        FeedingOptions.model_validate({"model": "embodied", "plate": inline_plate(ITEM, off)})


def test_the_abstract_model_does_not_check_the_plate():
    far = inline_plate({**ITEM, "pose": [0.0, 0.0, 0.0]}, centre=(2.0, 0.0, 0.02))
    assert FeedingOptions.model_validate({"plate": far}).model == "abstract"
    # Without "irregular" among the shapes the default preset's noodles could not be asked
    # about; the abstract model does not care.
    narrower = {"shapes": ["round", "square", "long"], "foods": [{"name": "carrot", "skill": "skewer", "shape": "long"}]}
    assert FeedingOptions.model_validate(narrower).model == "abstract"
    with pytest.raises(ValidationError, match="item 'stuffing' has shape 'irregular'"):
        FeedingOptions.model_validate({"model": "embodied", **narrower})


def test_out_of_reach_item_is_reported_at_load_with_file_key_and_item(tmp_path):
    config = tmp_path / "far.yaml"
    config.write_text(textwrap.dedent("""
        domain:
          name: feeding
          options:
            model: embodied
            plate:
              name: far_table
              centre: [2.0, 0.0, 0.02]
              radius: 0.13
              items:
                - {name: pumpkin_pie, food: stuffing, shape: round, size: [0.05, 0.05], pose: [0.0, 0.0, 0.0], skill: scoop}
    """))
    with pytest.raises(ConfigError) as caught:
        build_session(load_run_config(config), str(config))
    message = str(caught.value)
    assert str(config) in message and "domain.options.plate" in message
    assert "item 'pumpkin_pie' at (2.000, 0.000, 0.020) is out of reach of kinova_gen3" in message
