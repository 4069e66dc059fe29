"""How fast the safety watchdog holds a run when nobody can press Stop any more.

Two cases, each over ``--trials`` runs of the picture domain answered on the tablet (its real
server on 127.0.0.1, the watchdog on, every motion 50 ms long):

* **link lost**: a page (a WebSocket client that pings like the tablet's page) falls silent
  without closing, as when the Wi-Fi goes; measured from its last ping to the ``stop`` with
  source ``watchdog`` (RunControl's time of the stop) and to the last motion that began;
* **page closed**: the page closes its connection; measured from the close to the stop.

With ``--browser``, the link case is also measured in Debian's chromium through a loopback
proxy that stops forwarding: from the stall to the hold, and to the page saying "Connection
lost" (a MutationObserver in the page, on the same clock). Prints one line per case: median and max [s], and the motions begun after the hold.

    python benchmarks/bench_safety.py --trials 20 [--browser]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "viz"))

from ui_harness import HeartbeatClient, SafetyRun, StallingProxy, wait_for  # noqa: E402


def started(run: SafetyRun, page: HeartbeatClient) -> None:
    wait_for(lambda: page.view and page.view["phase"] == "stopped", what="the start screen")
    page.send({"type": "continue"})
    wait_for(lambda: len(run.events("motion")) >= 3, what="the run to move")


def stop_time(run: SafetyRun) -> float:
    """The wall-clock time of the run's last stop (as RunControl stamped it)."""
    return wait_for(lambda: [s for s in run.events("stop") if s["source"] == "watchdog" and s["t"] > 1],
                    what="the logged stop")[-1]["at"]


def moved_after(run: SafetyRun, at: float) -> int:
    return sum(1 for m in run.events("motion") if m["logged_at"] > at)


def held_after(folder: Path, trials: int, name: str, cut) -> tuple[list[float], list[int]]:
    """Over ``trials`` runs: the time from ``cut(page)`` (which ends the link and returns when
    it did, ``time.time()``) to the watchdog's stop, and the motions begun after the stop."""
    delays, late = [], []
    for i in range(trials):
        run = SafetyRun(folder / f"{name}{i}.jsonl", steps=5000)
        page = HeartbeatClient(run.tablet)
        try:
            started(run, page)
            cut_at = cut(page)
            wait_for(lambda: run.session.control.stopped_by == "watchdog", timeout=5, what="the hold")
            at = stop_time(run)
            delays.append(at - cut_at)
            time.sleep(0.3)
            late.append(moved_after(run, at))
        finally:
            page.close()
            run.close()
    return delays, late


def falls_silent(page: HeartbeatClient) -> float:
    """The link dies without closing. The client pings every 0.05 s, so its last ping was at
    most that long before the time returned."""
    page.alive.clear()
    return time.time()


def closes(page: HeartbeatClient) -> float:
    at = time.time()
    page.close()
    return at


def browser_link_lost(folder: Path, trials: int) -> tuple[list[float], list[float]]:
    from ui_harness import browser, tablet_page

    holds, said = [], []
    with browser() as chromium:
        for i in range(trials):
            run = SafetyRun(folder / f"browser{i}.jsonl", steps=5000, start=False)
            proxy = StallingProxy(run.tablet.server.port)
            try:
                page = tablet_page(chromium, proxy.url(run.tablet.local_url), "phone")
                wait_for(lambda: run.tablet.connections == 1, what="the page")
                run.thread.start()
                page.get_by_role("heading", name="Ready when you are").wait_for()
                page.wait_for_timeout(1100)
                page.get_by_role("button", name="Start", exact=True).tap()
                wait_for(lambda: len(run.events("motion")) >= 3, what="the run to move")
                # the page's own clock (the machine's wall clock) marks when "Connection lost" shows
                page.evaluate("""() => { const lost = document.getElementById('lost');
                  new MutationObserver(() => { if (!lost.hidden && !window.__lostAt) window.__lostAt = Date.now(); })
                    .observe(lost, {attributes: true}); }""")
                proxy.stall()
                went = time.time()
                page.get_by_role("heading", name="Connection lost").wait_for(timeout=6000)
                said.append(page.evaluate("() => window.__lostAt") / 1e3 - went)
                holds.append(stop_time(run) - went)
                page.context.close()
            finally:
                proxy.close()
                run.close()
    return holds, said


def line(what: str, values: list[float], late: list[int] | None = None) -> str:
    text = f"{what}: median {statistics.median(values):.3f} s, max {max(values):.3f} s over {len(values)}"
    if late is not None:
        text += f"; motions begun after the hold: {sum(late)} in all"
    return text


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=20)
    parser.add_argument("--browser", action="store_true", help="also through chromium and a stalling proxy")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        from empc_core.tablet import TabletOptions

        defaults = TabletOptions()
        print(f"link_timeout_s {defaults.link_timeout_s}, heartbeat_s {defaults.heartbeat_s} (the defaults)")
        delays, late = held_after(folder, args.trials, "lost", falls_silent)
        print(line("link lost (client silent) -> run held", delays, late))
        delays, late = held_after(folder, args.trials, "closed", closes)
        print(line("page closed -> run held", delays, late))
        if args.browser:
            holds, said = browser_link_lost(folder, args.trials)
            print(line("browser, proxy stalled -> run held", holds))
            print(line("browser, proxy stalled -> page says 'Connection lost'", said))


if __name__ == "__main__":
    main()
