"""Registers the assembly domain through the ``empc`` entry-point group."""

from empc_core.domain import Domain, DomainContext
from empc_core.hookspecs import hookimpl

from .domain import AssemblyDomain
from .options import AssemblyOptions

__all__ = ["empc_register_domains"]


def _assembly(options: AssemblyOptions, context: DomainContext) -> Domain:
    """The assembly domain with the validated options."""
    return AssemblyDomain(options, context)


_assembly.Options = AssemblyOptions


@hookimpl
def empc_register_domains(register):
    register("assembly", _assembly)
