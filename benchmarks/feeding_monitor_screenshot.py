"""Screenshot of the monitor during a feeding run: ``docs/monitor_feeding.png``.

Starts ``empc run configs/feeding.yaml --ui --port 0`` (1 step/s), reads the monitor's address
from its output, lets headless Debian chromium (through Playwright) watch for ``--wait`` seconds
and saves the page. Run from the repository root: ``python benchmarks/feeding_monitor_screenshot.py``
(``--config configs/feeding_camera.yaml --out docs/monitor_camera.png``: a run through the fake
camera, the monitor's Camera folder opened and scrolled into view).
"""

from __future__ import annotations

import argparse
import re
import subprocess
import sys
import time
from pathlib import Path

from playwright.sync_api import sync_playwright

ROOT = Path(__file__).resolve().parents[1]
ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
        "--disable-component-update", "--disable-sync", "--no-first-run"]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--out", type=Path, default=ROOT / "docs" / "monitor_feeding.png")
    parser.add_argument("--wait", type=float, default=6.0, help="seconds of the run to watch before the shot")
    parser.add_argument("--config", default="configs/feeding.yaml", help="the run config (default configs/feeding.yaml)")
    args = parser.parse_args(argv)
    run = subprocess.Popen([sys.executable, "-m", "empc_core.cli", "run", args.config, "--ui", "--port", "0"],
                           cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        url = None
        deadline = time.monotonic() + 60
        while url is None and time.monotonic() < deadline:
            line = run.stdout.readline()
            if not line:
                break
            m = re.match(r"monitor: (http://\S+)", line)
            url = m.group(1) if m else None
        if url is None:
            print("the run printed no monitor address", file=sys.stderr)
            return 1
        with sync_playwright() as pw:
            browser = pw.chromium.launch(executable_path="/usr/bin/chromium", args=ARGS)
            page = browser.new_page(viewport={"width": 1400, "height": 900})
            page.goto(url)
            time.sleep(args.wait)
            camera = page.get_by_text("what the robot sees")
            if camera.count():  # (a run through a camera: show its picture)
                camera.first.scroll_into_view_if_needed()
                time.sleep(0.5)
            page.screenshot(path=str(args.out))
            browser.close()
        print(f"wrote {args.out}")
        return 0
    finally:
        run.terminate()
        run.wait(timeout=10)


if __name__ == "__main__":
    sys.exit(main())
