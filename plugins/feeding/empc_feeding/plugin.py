"""Registers the feeding domain through the ``empc`` entry-point group."""

from empc_core.hookspecs import hookimpl

from .domain import FeedingDomain, FeedingOptions

__all__ = ["empc_register_domains"]


def _feeding(options: FeedingOptions, context) -> FeedingDomain:
    return FeedingDomain(options, context)


_feeding.Options = FeedingOptions


@hookimpl
def empc_register_domains(register):
    register("feeding", _feeding)
