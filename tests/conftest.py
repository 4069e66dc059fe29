"""Fixtures shared by the core tests."""

from __future__ import annotations

import logging
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))  # robot_harness, beside this file


@pytest.fixture(scope="module")
def cluster():
    """A Dask LocalCluster of 2 single-threaded worker processes on 127.0.0.1 (its address)."""
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                                  dashboard_address="127.0.0.1:0", silence_logs=logging.ERROR) as local:
        yield local.scheduler_address


@pytest.fixture
def tablet():
    """Makes started tablets on a free loopback port (``make(**TabletOptions fields)``); closes
    them all after the test."""
    from empc_core.tablet import TabletOptions, TabletResponder

    made = []

    def make(**options):
        t = TabletResponder(TabletOptions(port=0, **options))
        t.start()
        made.append(t)
        return t

    yield make
    for t in made:
        t.close()


def pytest_collection_modifyitems(items):
    """A test that takes the shared chromium or a Dask cluster is in the ``browser`` or the
    ``subprocess`` tier whether or not its module says so (``make test-fast`` leaves it out)."""
    for item in items:
        names = getattr(item, "fixturenames", ())
        if "chromium" in names:
            item.add_marker(pytest.mark.browser)
        if "cluster" in names:
            item.add_marker(pytest.mark.subprocess)
