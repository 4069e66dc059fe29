"""Registers the hair-grooming domain through the ``empc`` entry-point group."""

from empc_core.domain import Domain, DomainContext
from empc_core.hookspecs import hookimpl

from .domain import HairGroomingDomain
from .options import HairGroomingOptions

__all__ = ["empc_register_domains"]


def _hair_grooming(options: HairGroomingOptions, context: DomainContext) -> Domain:
    """The hair-grooming domain (the arm ``kinova_gen3`` is the core's)."""
    return HairGroomingDomain(options, context)


_hair_grooming.Options = HairGroomingOptions


@hookimpl
def empc_register_domains(register):
    register("hair_grooming", _hair_grooming)
