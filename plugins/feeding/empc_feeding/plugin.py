"""Registers the feeding domain through the ``empc`` entry-point group."""

from empc_core.hookspecs import hookimpl

from .domain import FeedingDomain, FeedingOptions
from .robot import kinova_gen3

__all__ = ["empc_register_domains", "empc_register_robots"]


def _feeding(options: FeedingOptions, context) -> FeedingDomain:
    return FeedingDomain(options, context)


_feeding.Options = FeedingOptions


@hookimpl
def empc_register_domains(register):
    register("feeding", _feeding)


@hookimpl
def empc_register_robots(register):
    register("kinova_gen3", kinova_gen3)
