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
