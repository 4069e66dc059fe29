"""Registers the feeding domain through the ``empc`` entry-point group."""

from empc_core.hookspecs import hookimpl

from empc_core.domain import Domain, DomainContext

from .domain import FeedingDomain, FeedingOptions
from .embodied import EmbodiedFeedingDomain

__all__ = ["empc_register_domains"]


def _feeding(options: FeedingOptions, context: DomainContext) -> Domain:
    """The feeding domain of the options' ``model``: abstract (the default) or embodied."""
    if options.model == "embodied":
        return EmbodiedFeedingDomain(options, context)
    return FeedingDomain(options, context)


_feeding.Options = FeedingOptions


@hookimpl
def empc_register_domains(register):
    register("feeding", _feeding)

