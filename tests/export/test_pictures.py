"""`empc run --pictures`: each question's picture in the log right after its question, the very
pixels the domain asked with, and in the export."""

from __future__ import annotations

import argparse
import base64
import io
import json
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "tests" / "viz"))  # ui_harness: the picture domain
sys.path.insert(0, str(Path(__file__).resolve().parent))  # export_helpers, beside this file
from export_helpers import read_mcap  # noqa: E402
from ui_harness import picture, picture_domain, picture_session  # noqa: E402

from empc_core.export.cli import attach_recording  # noqa: E402

pytest.importorskip("mcap")


def decode(data: str) -> np.ndarray:
    from PIL import Image

    return np.asarray(Image.open(io.BytesIO(base64.b64decode(data))).convert("RGB"))


def test_each_question_is_followed_by_its_picture_and_the_export_shows_it(tmp_path):
    log_path = tmp_path / "run.jsonl"
    with picture_domain():
        session = picture_session(log_path, responder={"name": "simulated_user"}, policy={"name": "periodic"},
                                  user={"g_des": 1.0})
        attach_recording(argparse.Namespace(pictures=True, mcap=tmp_path / "live.mcap", log=log_path), session)
        assert [type(o).__name__ for o in session.observers][-3:] == ["JsonlLog", "PictureLog", "LiveRecorder"]
        try:
            session.run()
        finally:
            for observer in session.observers:
                observer.close()
    events = [json.loads(line) for line in log_path.read_text(encoding="utf-8").splitlines()]
    queries = [i for i, e in enumerate(events) if e["event"] == "query"]
    assert len(queries) >= 2
    for i in queries:
        query, shown = events[i], events[i + 1]
        assert shown["event"] == "picture" and events[i + 2]["event"] != "picture"  # no context picture here
        assert {k: shown[k] for k in ("t", "attempt", "query", "query_id", "which", "format", "size")} == {
            "t": query["t"], "attempt": query["attempt"], "query": query["query"], "query_id": query["query_id"],
            "which": "image", "format": "png", "size": query["image_size"]}
        np.testing.assert_array_equal(decode(shown["data"]), picture(query["t"])[0])
    exported = read_mcap(tmp_path / "live.mcap")
    images = [m for m in exported if m["topic"] == "/query/image"]
    assert [m["data"]["frame_id"] for m in images] == [f"query_{events[i]['query_id']}" for i in queries]
    # the marks are drawn on the real picture: outside the marks it is the picture itself
    drawn = [e for e in events if e["event"] == "answer" and isinstance(e.get("value"), dict)]
    marks = [m for m in exported if m["topic"] == "/answer/marks"]
    assert drawn and len(marks) == len(drawn)
    for answer, mark in zip(drawn, marks):
        image = decode(mark["data"]["data"])
        original = picture(answer["t"])[0]
        assert image.shape == original.shape and (image != original).any(axis=2).mean() < 0.2
        np.testing.assert_array_equal(image[:4, :4], original[:4, :4])


def test_only_a_query_event_carrying_its_request_gives_pictures_and_the_domain_is_left_alone():
    from empc_core.events import ANSWER, QUERY
    from empc_core.export.pictures import PictureLog

    written = []

    class Log:
        def on_event(self, event):
            written.append(event)

    class Request:
        image = np.zeros((4, 6, 3), dtype=np.uint8)
        context_image = None

    pictures = PictureLog(Log())
    # a query read back from a log (a plain dict) carries no request: no picture to add
    pictures.on_event({"event": "query", "t": 2, "attempt": 0, "query": "draw_point", "query_id": 5})
    # another event type, even with a request, adds none
    pictures.on_event(ANSWER.make(t=2, attempt=0, query="draw_point", query_id=5, answered=False,
                                  request=Request()))
    assert written == []
    pictures.on_event(QUERY.make(t=2, attempt=0, query="draw_point", query_id=6, request=Request()))
    assert [(e["event"], e["query_id"], e["t"], e["which"], e["size"]) for e in written] == [
        ("picture", 6, 2, "image", [6, 4])]
