"""Shared builders for the embodied feeding model's tests."""

import pytest

from empc_core.defaults import deep_merge
from empc_core.domain import DomainContext
from empc_feeding.domain import FeedingOptions
from empc_feeding.embodied import EmbodiedFeedingDomain


def _embodied_options(**overrides) -> FeedingOptions:
    return FeedingOptions.model_validate(
        deep_merge({"model": "embodied", "acquisition": {"slip_probability": 0.0}}, overrides))


@pytest.fixture(scope="session")
def embodied_options():
    """Builds the embodied model's options with keyword overrides merged over them; no slips,
    so that an outcome follows from geometry and reach alone."""
    return _embodied_options


@pytest.fixture(scope="session")
def thanksgiving() -> EmbodiedFeedingDomain:
    return EmbodiedFeedingDomain(_embodied_options(plate="thanksgiving"), DomainContext(steps=7))


@pytest.fixture(scope="session")
def fruit_salad() -> EmbodiedFeedingDomain:
    return EmbodiedFeedingDomain(_embodied_options(plate="fruit_salad"), DomainContext(steps=7))


def _watch(session, what):
    """Spy on ``session``: ``what(request, attempt)`` of each question the domain gives content
    for, and each motion the driver runs; the two lists, filled as the session runs."""
    asked, motions = [], []
    original, run = session.domain.interaction_request, session.driver.run

    def spy(query, attempt):
        request = original(query, attempt)
        asked.append(what(request, attempt))
        return request

    def record(motion):
        motions.append(motion)
        return run(motion)

    session.domain.interaction_request = spy
    session.driver.run = record
    return asked, motions


@pytest.fixture
def watch():
    """:func:`_watch`: what a session asks and the motions it runs."""
    return _watch
