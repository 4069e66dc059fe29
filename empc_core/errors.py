"""Exception types raised by empc. Each one says what was wrong and what is allowed."""

__all__ = [
    "EmpcError",
    "ConfigError",
    "RegistryError",
    "PluginLoadError",
    "InfeasibleProblemError",
    "RunStopped",
    "UiUnavailableError",
    "PluginContractError",
    "WorkFailed",
]


class EmpcError(Exception):
    """Base class of every error empc raises on purpose."""


class ConfigError(EmpcError):
    """A YAML or JSON input is invalid; the message names the file, the key path, the value and
    what is allowed."""


class RegistryError(EmpcError, KeyError):
    """A name is unknown or registered twice; the message lists what is registered."""

    def __str__(self) -> str:  # KeyError would otherwise quote the message
        return str(self.args[0]) if self.args else ""


class PluginLoadError(EmpcError):
    """A plugin could not be imported or one of its hooks raised."""


class InfeasibleProblemError(EmpcError):
    """No action sequence satisfies the task-success constraint (a forced step has no
    task-assistive query)."""


class RunStopped(EmpcError):
    """The run was ended from outside while it was still going (its views closed, its
    responder cancelled): nothing more is decided, asked or executed."""


class UiUnavailableError(EmpcError):
    """A browser view needs the optional ``ui`` extra, which is not installed."""


class PluginContractError(EmpcError):
    """A plugin's code returned what the documented contract does not allow; the message names
    the domain, the plugin, the method and what was wrong."""


class WorkFailed(EmpcError):
    """Work sent to an executor failed (a task raised, or its worker died); the message names
    the shard and the error, and what was finished is kept for the same command to resume."""
