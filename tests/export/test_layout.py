"""The Foxglove layout shipped in docs/foxglove/ shows topics and fields an export writes."""

from __future__ import annotations

import base64
import io
import json
import re
import sys
from pathlib import Path

import numpy as np
import pytest

from empc_core.cli import main

sys.path.insert(0, str(Path(__file__).resolve().parent))  # export_helpers, beside this file
from export_helpers import read_mcap, small_session, write_log  # noqa: E402

pytest.importorskip("mcap")
LAYOUT = Path(__file__).resolve().parents[2] / "docs" / "foxglove" / "empc-session.json"


def panels(node):
    if isinstance(node, str):
        return [node]
    return panels(node["first"]) + panels(node["second"])


def test_every_panel_is_laid_out_and_names_an_exported_topic_and_field(tmp_path, capsys):
    from PIL import Image

    layout = json.loads(LAYOUT.read_text(encoding="utf-8"))
    assert sorted(panels(layout["layout"])) == sorted(layout["configById"])
    # a session with every topic: a hand-made one with its pictures logged
    events = small_session()
    buffer = io.BytesIO()
    Image.fromarray(np.zeros((80, 100, 3), dtype=np.uint8)).save(buffer, format="PNG")
    for which in ("image", "context"):
        events.insert(3, {"event": "picture", "t": 1, "attempt": 0, "query": "draw_point", "query_id": 1,
                          "which": which, "format": "png", "size": [100, 80],
                          "data": base64.b64encode(buffer.getvalue()).decode(), "logged_at": 1000.011})
    log = write_log(tmp_path / "s.jsonl", events)
    assert main(["export", str(log), "--to", str(tmp_path / "s.mcap")]) == 0
    capsys.readouterr()
    schemas = {m["topic"]: m["schema_data"] for m in read_mcap(tmp_path / "s.mcap")}
    named = []
    for panel_id, config in layout["configById"].items():
        kind = panel_id.split("!")[0]
        if kind == "Plot":
            for path in config["paths"]:
                topic, field = re.fullmatch(r"(/[\w/]+)\.(\w+)(\[\d+\])?", path["value"]).group(1, 2)
                assert field in schemas[topic]["properties"], path["value"]
                named.append(topic)
        elif kind == "Image":
            named.append(config["imageMode"]["imageTopic"])
            assert schemas[named[-1]]["title"] == "foxglove.CompressedImage"
        elif kind in ("Table", "RawMessages"):
            named.append(config["topicPath"])
        elif kind == "3D":
            named += list(config["topics"])
            assert schemas["/tf"]["title"] == "foxglove.FrameTransforms" and config["followTf"] == "base_link"
        else:
            raise AssertionError(f"a panel of an unexpected kind: {panel_id}")
    assert set(named) <= set(schemas), set(named) - set(schemas)
    assert {"/engagement", "/workload", "/tf", "/query/image", "/answer/marks", "/events/decision"} <= set(named)
