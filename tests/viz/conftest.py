"""Fixtures shared by the browser tests."""

from __future__ import annotations

import pytest


@pytest.fixture(scope="module")
def chromium():
    """Debian's chromium through Playwright (``ui_harness.browser``), one per test module."""
    from ui_harness import browser  # beside this file; each test module puts it on sys.path

    with browser() as chromium:
        yield chromium
