"""The operator's monitor in a real headless browser shows the camera's picture of a run through
the fake camera: the caption with the drawn point, and the frame itself, full size."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))  # ui_harness, beside this file

from ui_harness import browser_mark, monitored_run, open_view, wait_for  # noqa: E402

pytestmark = [browser_mark(), pytest.mark.browser]


def test_the_monitor_page_shows_what_the_robot_saw(chromium):
    pytest.importorskip("cv2")
    from empc_core.config import parse_run_config

    cfg = parse_run_config({
        "domain": {"name": "feeding", "options": {"model": "embodied", "plate": "thanksgiving"}},
        "policy": {"name": "always_query"},
        "perception": {"camera": {"name": "fake"}, "skill_estimator": {"name": "example",
                                                                         "options": {"across": ["skewer", "twirl"]}}},
        "task": {"steps": 2}, "seed": 3})
    with monitored_run(cfg) as monitor:
        sight, t, r = monitor._sight
        page = open_view(chromium, monitor.url, f"step {t}, attempt {r}:")
        page.get_by_text("drawn (magenta)").first.wait_for()
        width, height = sight.frame.size
        # the frame reaches the page as a picture of its own size (the tablet's QR code is another)
        sizes = wait_for(lambda: [s for s in page.eval_on_selector_all(
            "img", "els => els.map(e => [e.naturalWidth, e.naturalHeight])") if s == [width, height]],
            what="the camera picture on the page")
        assert sizes == [[width, height]]
