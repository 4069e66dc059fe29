"""Fixtures shared by the core tests."""

from __future__ import annotations

import logging
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def cluster():
    """A Dask LocalCluster of 2 single-threaded worker processes on 127.0.0.1 (its address)."""
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                                  dashboard_address="127.0.0.1:0", silence_logs=logging.ERROR) as local:
        yield local.scheduler_address


@pytest.fixture
def small_paper_study(tmp_path):
    """The paper's simulation study (``paper_sim.yaml``) on a 2 × 2 × 2 grid that holds Table I's
    condition and Fig. 3b's g_des, with two tuned values and two values of each appendix sweep:
    ``empc reproduce --config`` on it still writes every table and figure, from 104 conditions
    instead of the paper's 60 × 17 and more (its path, in ``tmp_path``). For the tests of how
    the files are written, not of what the paper's grid gives."""
    import yaml

    study = yaml.safe_load((ROOT / "empc_core/defaults/paper_sim.yaml").read_text(encoding="utf-8"))
    study["grid"] = {"g_des": [0.2, 0.8], "p_success": [0.8, 1.0], "tau_w": [0.5, 1.0]}
    study["methods"]["WorkloadAware"]["tune"]["values"] = [0.0, 4.0]
    study["appendix"]["query_impact"]["values"] = [0.5, 1.0]
    study["appendix"]["lambda_g"]["values"] = study["appendix"]["lambda_g"]["values"][1:3]
    path = tmp_path / "small_paper_sim.yaml"
    path.write_text(yaml.safe_dump(study, sort_keys=False), encoding="utf-8")
    return path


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
