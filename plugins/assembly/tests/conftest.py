"""Shared builders for the assembly plugin's tests."""

import pytest

from empc_core.domain import DomainContext
from empc_assembly.domain import AssemblyDomain
from empc_assembly.options import AssemblyOptions


@pytest.fixture(scope="session")
def make_domain():
    """Builds an assembly domain from option overrides (merged over the defaults)."""

    def build(steps: int = 14, **overrides) -> AssemblyDomain:
        return AssemblyDomain(AssemblyOptions.model_validate(overrides), DomainContext(steps=steps))

    return build
