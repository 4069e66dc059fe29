"""Ctrl-C ends ``empc run --ui`` promptly with the participant's page still connected: within
2 s of the SIGINT the process has exited, the arm was held first (a ``stop`` by the operator,
no motion begun after it) and the log is whole (every line a complete JSON object)."""

from __future__ import annotations

import json
import queue
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))  # ui_harness, beside this file

from ui_harness import browser_mark, tablet_page, wait_for  # noqa: E402

pytestmark = [browser_mark(), pytest.mark.browser, pytest.mark.subprocess, pytest.mark.realtime, pytest.mark.slow]

pytest.importorskip("viser")


def _lines(path: Path) -> list[str]:
    return path.read_text(encoding="utf-8").splitlines(keepends=True) if path.exists() else []


@pytest.mark.parametrize("moment", ["moving", "question open"])
def test_ctrl_c_ends_run_ui_within_2_s_with_a_browser_connected(tmp_path, chromium, moment):
    config = tmp_path / "long.yaml"
    g_des = 0.0 if moment == "moving" else 1.0  # 1: E-MPC asks at once, and the question stays open
    config.write_text("domain: {name: feeding, options: {model: abstract}}\ntask: {steps: 400}\nseed: 1\n"
                      f"user: {{g_des: {g_des}}}\nresponder: {{name: tablet, options: {{lock_ms: 0}}}}\n")
    log = tmp_path / "run.jsonl"
    proc = subprocess.Popen([sys.executable, "-X", "faulthandler", "-m", "empc_core.cli", "run", str(config), "--ui", "--port", "0",
                             "--log", str(log), "--quiet"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=tmp_path)
    lines: queue.Queue = queue.Queue()
    threading.Thread(target=lambda: [lines.put(line.rstrip("\n")) for line in proc.stdout], daemon=True).start()
    said: list[str] = []  # stderr read as it comes: a full pipe would block the command's next warning
    reader = threading.Thread(target=lambda: said.extend(proc.stderr), daemon=True)
    reader.start()
    try:
        url = None
        deadline = time.monotonic() + 60
        while url is None:
            assert time.monotonic() < deadline and proc.poll() is None, "".join(said) if proc.poll() else ""
            try:
                line = lines.get(timeout=1.0)
            except queue.Empty:
                continue
            if line.startswith("tablet:  http://"):
                url = line.split()[-1]  # (bound to 127.0.0.1 by default)
        page = tablet_page(chromium, url, "phone")
        page.get_by_role("heading", name="Ready when you are").wait_for(timeout=20_000)
        page.wait_for_timeout(1100)
        page.get_by_role("button", name="Start", exact=True).tap()
        if moment == "moving":
            wait_for(lambda: sum('"event": "motion"' in l for l in _lines(log)) >= 3, timeout=30, what="motions")
        else:
            page.locator("#q-title").wait_for(timeout=30_000)
        proc.send_signal(signal.SIGINT)
        sent = time.monotonic()
        try:
            code = proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            # every thread's stack (faulthandler on SIGABRT), so a hang names where it waits
            proc.send_signal(signal.SIGABRT)
            proc.wait(timeout=10)
            reader.join(5)
            pytest.fail("empc run --ui did not end within 10 s of Ctrl-C; its threads:\n" + "".join(said)[-6000:])
        took = time.monotonic() - sent
        sigint_at = time.time() - took
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert took <= 2.0, f"Ctrl-C took {took:.2f} s"
    reader.join(5)
    assert code == 130, "".join(said)
    text = _lines(log)
    assert text and all(line.endswith("\n") for line in text)  # closed cleanly: no half-written line
    events = [json.loads(line) for line in text]
    stops = [e for e in events if e["event"] == "stop" and e["source"] == "operator"]
    assert len(stops) == 1 and stops[0]["reason"] == "Ctrl-C in the terminal", stops
    assert stops[0]["at"] >= sigint_at - 0.5
    # the arm held: nothing set in motion after the operator's stop
    assert [e for e in events if e["event"] == "motion" and e["logged_at"] > stops[0]["at"]] == []
