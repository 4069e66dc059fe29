"""The plugin contract of empc: twelve registration hooks.

A plugin is a module (or object) with functions marked ``@hookimpl`` whose names are the hooks
below. It is found through the ``empc`` entry-point group; the built-ins register through the
very same hooks. Every hook receives one ``register`` callable, ``register(name, factory)``.
The core checks each name and refuses duplicates, so a plugin never overwrites another's entry.

All hooks run once, when the registry is first built (``empc_core.plugins.get_registry()``),
in the order built-ins → entry points. A hook that raises is reported with the plugin's name and
does not stop the other plugins from registering.
"""

import pluggy

__all__ = ["hookspec", "hookimpl", "EmpcSpec"]

hookspec = pluggy.HookspecMarker("empc")
hookimpl = pluggy.HookimplMarker("empc")


class EmpcSpec:
    """Hook specifications. ``register(name, factory)`` in every hook."""

    @hookspec
    def empc_register_domains(self, register):
        """Register task domains. ``factory(options: dict, context: DomainContext) -> Domain``.

        A factory may carry ``Options``, a pydantic model validating ``options`` (then the
        factory receives the validated model instead of the dict)."""

    @hookspec
    def empc_register_policies(self, register):
        """Register query policies. ``factory(options) -> Policy`` (``Options`` as above)."""

    @hookspec
    def empc_register_responders(self, register):
        """Register responders, who answer queries. ``factory(options) -> Responder``."""

    @hookspec
    def empc_register_observers(self, register):
        """Register observers of session events. ``factory(options) -> Observer``."""

    @hookspec
    def empc_register_robots(self, register):
        """Register robot models. ``factory(**options) -> KinematicChain`` (``empc_core.plugins.load_robot``)."""

    @hookspec
    def empc_register_executors(self, register):
        """Register executors, which run many rollouts at once. ``factory(options: ExecutorOptions)
        -> Executor`` (``empc_core.executors``; ``--executor NAME`` of the commands that run many
        rollouts)."""

    @hookspec
    def empc_register_estimators(self, register):
        """Register engagement estimators. ``factory(options, context: EstimatorContext) ->
        estimator`` (``empc_core.estimators``; the run config's ``estimator:`` section), called at
        the start of every run. ``Options`` as above; a factory with ``needs_true_state = True``
        is refused with a responder that has no true engagement (a real person)."""

    @hookspec
    def empc_register_drivers(self, register):
        """Register robot drivers, which carry out a domain's motions on a robot or a simulator.
        ``factory(options) -> Driver`` (``empc_core.drivers``; the run config's ``driver:``
        section, default the built-in ``simulated``). ``Options`` as above."""

    @hookspec
    def empc_register_cameras(self, register):
        """Register cameras, where a domain's frames come from (colour, aligned depth, intrinsics,
        pose). ``factory(options) -> Camera`` (``empc_core.perception``; the run config's
        ``perception.camera``; without one a domain draws its own picture). ``Options`` as above."""

    @hookspec
    def empc_register_segmenters(self, register):
        """Register segmenters, which find the items and their masks in a frame. ``factory(options)
        -> Segmenter`` (``empc_core.perception``; the run config's ``perception.segmenter``)."""

    @hookspec
    def empc_register_skill_estimators(self, register):
        """Register skill estimators, which predict a skill's parameters from an item's crop and the
        skill's text, one stochastic prediction per call. ``factory(options) -> SkillEstimator``
        (``empc_core.perception``; the run config's ``perception.skill_estimator``; the core runs
        the passes and the paper's confidence rule). A factory with ``needs_truth = True`` reads
        what only a simulation knows."""

    @hookspec
    def empc_register_commands(self, register):
        """Register commands of the ``empc`` command line. ``factory(parser: argparse.ArgumentParser)
        -> Callable[[argparse.Namespace], int]``: the factory adds the command's arguments to its
        own subparser and returns the function that runs it (its result is the exit status; an
        ``EmpcError`` it raises is printed as ``error: …`` with status 2). The factory's ``help``
        attribute, else its docstring's first line, is the command's line in ``empc --help``. A
        name of one of empc's own commands is refused."""
