"""Shared builders for the hair-grooming tests."""

import pytest

from empc_core.defaults import deep_merge
from empc_core.domain import DomainContext
from empc_hair_grooming.domain import HairGroomingDomain
from empc_hair_grooming.options import HairGroomingOptions


def _options(**overrides) -> HairGroomingOptions:
    return HairGroomingOptions.model_validate(deep_merge({}, overrides))


@pytest.fixture(scope="session")
def hair_options():
    """Builds options with keyword overrides merged over the defaults."""
    return _options


@pytest.fixture()
def hair_domain() -> HairGroomingDomain:
    return HairGroomingDomain(_options(), DomainContext(steps=10))
