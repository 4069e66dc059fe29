"""``empc run CONFIG --ui``: both addresses printed, both views served, Ctrl-C ends it."""

from __future__ import annotations

import re
import signal
import subprocess
import sys
import time
import urllib.error
import urllib.request
from pathlib import Path

import pytest

pytest.importorskip("viser")

ROOT = Path(__file__).resolve().parents[2]


def start_ui(config, *args) -> tuple[subprocess.Popen, str]:
    """``empc run CONFIG --ui --port 0 ARGS`` and what it printed until the run finished."""
    proc = subprocess.Popen([sys.executable, "-m", "empc_core.cli", "run", str(config), "--ui", "--port", "0", *args],
                            cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    lines: list[str] = []
    deadline = time.monotonic() + 60
    while not any("run finished" in line for line in lines):
        if time.monotonic() > deadline or proc.poll() is not None:
            proc.kill()
            raise AssertionError("".join(lines))
        lines.append(proc.stdout.readline())
    return proc, "".join(lines)


@pytest.mark.subprocess
def test_run_ui_serves_both_views_until_interrupted(tmp_path):
    config = tmp_path / "ui.yaml"
    config.write_text("domain: {name: feeding}\nobservers: [{name: monitor, options: {speed: 0}}]\n"
                      "task: {steps: 3}\nseed: 2\n", encoding="utf-8")
    log = tmp_path / "run.jsonl"
    proc, text = start_ui(config, "--quiet", "--log", str(log))
    try:
        urls = dict(re.findall(r"^(monitor|tablet):\s+(http://127\.0\.0\.1:\d+/\S*)$", text, re.M))
        assert set(urls) == {"monitor", "tablet"} and urls["monitor"] != urls["tablet"]
        assert re.fullmatch(r"http://127\.0\.0\.1:\d+/\?t=[\w-]{22}", urls["tablet"])  # the run's token
        assert "scan with the tablet to open it" in text and "█" in text  # the QR code
        assert "warning" not in text  # loopback: nothing to warn about
        for url in urls.values():
            with urllib.request.urlopen(url, timeout=10) as page:
                body = page.read().decode("utf-8")
            assert page.status == 200 and "<html" in body.lower()
        with pytest.raises(urllib.error.HTTPError, match="403"):
            urllib.request.urlopen(urls["tablet"].split("?")[0], timeout=10)
    finally:
        proc.send_signal(signal.SIGINT)
        out, _ = proc.communicate(timeout=60)
    assert proc.returncode == 0, out
    assert "Satisfaction" in text and "Satisfaction" not in out  # the metrics when the run ended, not after Ctrl-C
    assert log.read_text(encoding="utf-8").count('"event": "step_end"') == 3


@pytest.mark.subprocess
def test_host_and_port_need_ui(tmp_path):
    out = subprocess.run([sys.executable, "-m", "empc_core.cli", "run", "configs/feeding.yaml", "--port", "9000"],
                         cwd=ROOT, capture_output=True, text=True)
    assert out.returncode == 2 and "--host, --monitor-host and --port need --ui" in out.stderr


@pytest.mark.subprocess
def test_a_tablet_on_every_interface_is_warned_about_and_the_monitor_stays_on_loopback(tmp_path):
    """Binds 0.0.0.0 for the tablet; the test connects through 127.0.0.1 only."""
    config = tmp_path / "ui.yaml"
    config.write_text("domain: {name: feeding}\ntask: {steps: 1}\nseed: 2\n", encoding="utf-8")
    proc, text = start_ui(config, "--host", "0.0.0.0", "--quiet")
    try:
        assert "warning: the tablet is served on 0.0.0.0: any device on every network this machine is on" in text
        monitor = re.search(r"^monitor:\s+(http://127\.0\.0\.1:\d+/)$", text, re.M)
        tablet = re.search(r"^tablet:\s+http://\S+:(\d+)/\?t=([\w-]{22})$", text, re.M)
        assert monitor and tablet
        local = f"http://127.0.0.1:{tablet.group(1)}/"
        with urllib.request.urlopen(f"{local}?t={tablet.group(2)}", timeout=10) as page:
            assert page.status == 200
        with pytest.raises(urllib.error.HTTPError, match="403"):
            urllib.request.urlopen(local, timeout=10)
    finally:
        proc.send_signal(signal.SIGINT)
        proc.communicate(timeout=60)
