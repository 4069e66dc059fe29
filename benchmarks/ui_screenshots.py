"""Screenshots of the monitor and the tablet in headless Chromium, for the documentation.

Runs the test suite's picture domain (``tests/viz/ui_harness.py``) with the tablet answering
and answers every question in the browser; at the second drawing query it places a point and
an angle and saves the tablet and the monitor as PNG files before submitting.

Run from the repository root: ``python benchmarks/ui_screenshots.py [--out docs]``.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

_ROOT = Path(__file__).resolve().parents[1]
for _path in (_ROOT, _ROOT / "tests" / "viz"):
    if str(_path) not in sys.path:  # runnable from a checkout without installing
        sys.path.insert(0, str(_path))

from ui_harness import (  # noqa: E402
    browser,
    dismiss_notices,
    image_point,
    open_view,
    picture,
    picture_domain,
    picture_session,
    set_slider,
    wait_for,
)

from empc_core.viz.app import UiApp  # noqa: E402


def shoot(app: UiApp, monitor, tablet, out: Path) -> None:
    """Both views as PNG files, once the monitor has drawn everything so far."""
    monitor.get_by_text("forced by the task-success").first.wait_for()
    app.monitor.flush()
    for page in (monitor, tablet):
        dismiss_notices(page)
    tablet.wait_for_timeout(800)
    tablet.screenshot(path=str(out / "tablet.png"))
    monitor.screenshot(path=str(out / "monitor.png"))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=_ROOT / "docs", help="directory for monitor.png and tablet.png")
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp, picture_domain():
        session = picture_session(Path(tmp) / "run.jsonl", task={"steps": 6, "max_retries": 0})
        app = UiApp(session, host="127.0.0.1", port=0).start()
        try:
            with browser() as chromium:
                monitor = open_view(chromium, app.monitor_url, "Step", width=1400, height=900)
                tablet = open_view(chromium, app.tablet_url, "Desired engagement", width=1180, height=820)
                drawings = 0
                while app.running:
                    pending = app.tablet.pending
                    if pending is None or pending.outcome:
                        tablet.wait_for_timeout(20)
                        continue
                    request = pending.request
                    image, color, centre = picture(request.step.index)
                    if request.query.answer_kind == "choice":
                        tablet.get_by_role("button", name=color).click()
                    else:
                        drawings += 1
                        tablet.get_by_text("0 of 1 point placed").first.wait_for()
                        tablet.mouse.click(*image_point(tablet, *centre, image.shape))
                        tablet.get_by_text("1 of 1 point placed").first.wait_for()
                        if drawings == 2:
                            set_slider(tablet, "Angle [deg]", 35)
                            shoot(app, monitor, tablet, args.out)
                        tablet.get_by_role("button", name="Submit").click()
                    wait_for(lambda: app.tablet.pending is not pending, what="the answer to arrive")
        finally:
            app.close()
            for observer in session.observers:
                observer.close()
    print(f"wrote {args.out / 'monitor.png'} and {args.out / 'tablet.png'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
