"""Fixtures shared by the browser tests."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))  # ui_harness, beside this file

import ui_harness  # noqa: E402


@pytest.fixture(scope="session", autouse=True)
def shared_chromium():
    """One chromium per test process (each xdist worker has its own), launched by the first
    browser test that asks for it (``ui_harness.browser`` or the ``chromium`` fixture) and
    closed when the session ends; a session with no browser test launches none."""
    ui_harness.SHARED = ui_harness.SharedBrowser()
    try:
        yield ui_harness.SHARED
    finally:
        ui_harness.SHARED.close()
        ui_harness.SHARED = None


@pytest.fixture
def chromium():
    """The shared chromium for one test: the contexts and pages the test opens in it
    (``new_page`` opens a context of its own) are closed after it, so no storage or open
    WebSocket reaches the next test."""
    with ui_harness.browser() as chromium:
        yield chromium
