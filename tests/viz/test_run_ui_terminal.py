"""``empc run --ui`` on the terminal: the addresses first, then the run's table on lines of its
own, the metrics as soon as the run ends (not after Ctrl-C), and Ctrl-C ends it cleanly."""

from __future__ import annotations

import queue
import signal
import subprocess
import sys
import threading
import time

import pytest

pytest.importorskip("viser")
pytest.importorskip("uvicorn")


@pytest.mark.subprocess
def test_the_metrics_are_printed_when_the_run_ends_and_each_line_is_its_own(tmp_path):
    config = tmp_path / "short.yaml"
    config.write_text("domain: {name: feeding, options: {model: abstract}}\ntask: {steps: 3}\nseed: 1\n")
    proc = subprocess.Popen([sys.executable, "-m", "empc_core.cli", "run", str(config), "--ui", "--port", "0"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=tmp_path)
    lines: queue.Queue = queue.Queue()
    reader = threading.Thread(target=lambda: [lines.put(line.rstrip("\n")) for line in proc.stdout], daemon=True)
    reader.start()
    seen: list[str] = []
    deadline = time.monotonic() + 120
    try:
        while not any(line.startswith("run finished") for line in seen):
            assert time.monotonic() < deadline, "\n".join(seen)
            try:
                seen.append(lines.get(timeout=1.0))
            except queue.Empty:
                assert proc.poll() is None, proc.stderr.read()
        # the metrics are there while the views are still up, before any Ctrl-C
        assert proc.poll() is None
        metrics = [i for i, line in enumerate(seen) if line.startswith("metrics (fractions")]
        assert len(metrics) == 1
        assert any(line.startswith("  Satisfaction ") for line in seen[metrics[0]:])
        monitor = next(i for i, line in enumerate(seen) if line.startswith("monitor: http://127.0.0.1:"))
        start = seen.index("domain feeding, policy EMPC, T=3, g_des=0.5, tau_w=0.5")  # the whole line, nothing after
        assert monitor < start < metrics[0] < len(seen) - 1
        assert not any("tau_w=0.5monitor" in line for line in seen)
    finally:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout=30)
        except subprocess.TimeoutExpired:
            proc.kill()
            raise
    assert proc.returncode == 0
    reader.join(timeout=10)
    while not lines.empty():
        seen.append(lines.get())
    assert sum(line.startswith("metrics (fractions") for line in seen) == 1  # not again after Ctrl-C
