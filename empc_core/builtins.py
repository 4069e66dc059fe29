"""The core's own plugin: built-in policies, responders, observers, executors, estimators, drivers and
perception (cameras, segmenters, skill estimators),
registered through the same hooks a third-party plugin uses."""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict

from .control.baselines import (
    AlwaysQuery,
    NeverQuery,
    Periodic,
    RandomQuery,
    TaskConfidenceAware,
    WorkloadAware,
    WorkloadAwareOptions,
)
from .control.empc import EMPC, EMPCOptions
from .drivers.ros2 import Ros2Driver, Ros2DriverOptions
from .drivers.simulated import SimulatedDriver, SimulatedDriverOptions
from .estimators import open_loop_estimator, particle_estimator, true_state_estimator
from .executors.dask_cluster import DaskExecutor
from .executors.process import ProcessExecutor
from .executors.serial import SerialExecutor
from .hookspecs import hookimpl
from .perception import (ClassicalSegmenter, ClassicalSegmenterOptions, ExampleEstimator, ExampleEstimatorOptions,
                         FakeCamera, FakeCameraOptions, SimulatedEstimator, SimulatedEstimatorOptions)
from .observers import JsonlLog, JsonlLogOptions, StepTable
from .responders import SimulatedUser, SimulatedUserOptions, TerminalResponder
from .robots.kinova_gen3 import kinova_gen3
from .viz.monitor import MonitorObserver, MonitorOptions
from .tablet import TabletOptions, TabletResponder
from .yaml_domain import YamlDomain, YamlDomainOptions

__all__ = ["empc_register_domains", "empc_register_policies", "empc_register_responders", "empc_register_observers",
           "empc_register_robots", "empc_register_executors", "empc_register_estimators", "empc_register_drivers", "empc_register_cameras",
           "empc_register_segmenters", "empc_register_skill_estimators"]


def _with_options(factory, options_model):
    factory.Options = options_model
    return factory


def _empc_variant(name: str, **flags):
    def factory(options: EMPCOptions) -> EMPC:
        policy = EMPC(options.model_copy(update=flags))
        policy.name = name
        return policy

    return _with_options(factory, EMPCOptions)


class NoOptions(BaseModel):
    """The options of a policy that has none: any key is refused, naming it (a key a policy
    does not read was taken silently, e.g. ``periodic``'s ``period``)."""

    model_config = ConfigDict(extra="forbid")


def _plain(cls):
    return _with_options(lambda options: cls(), NoOptions)


@hookimpl
def empc_register_domains(register):
    register("yaml", _with_options(lambda options, context: YamlDomain(options, context), YamlDomainOptions))


@hookimpl
def empc_register_policies(register):
    register("empc", _empc_variant("EMPC"))
    register("no_workload_cst", _empc_variant("NoWorkloadCst", workload_cost=False))
    register("no_engagement_track", _empc_variant("NoEngagementTrack", engagement_cost=False))
    register("no_fake_queries", _empc_variant("NoFakeQueries", fake_queries=False))
    register("transparent_empc", _empc_variant("TransparentEMPC", transparent=True))
    register("always_query", _plain(AlwaysQuery))
    register("never_query", _plain(NeverQuery))
    register("task_confidence_aware", _plain(TaskConfidenceAware))
    register("workload_aware", _with_options(lambda options: WorkloadAware(options), WorkloadAwareOptions))
    register("random", _plain(RandomQuery))
    register("periodic", _plain(Periodic))


@hookimpl
def empc_register_responders(register):
    register("simulated_user", _with_options(lambda options: SimulatedUser(options), SimulatedUserOptions))
    register("terminal", lambda options: TerminalResponder(options))
    register("tablet", _with_options(lambda options: TabletResponder(options), TabletOptions))


@hookimpl
def empc_register_observers(register):
    register("jsonl", _with_options(lambda options: JsonlLog(options), JsonlLogOptions))
    register("table", lambda options: StepTable(options))
    register("monitor", _with_options(lambda options: MonitorObserver(options), MonitorOptions))


@hookimpl
def empc_register_robots(register):
    register("kinova_gen3", kinova_gen3)


@hookimpl
def empc_register_executors(register):
    register("serial", SerialExecutor)
    register("process", ProcessExecutor)
    register("dask", DaskExecutor)


@hookimpl
def empc_register_estimators(register):
    register("open_loop", open_loop_estimator)
    register("particle", particle_estimator)
    register("true_state", true_state_estimator)


@hookimpl
def empc_register_drivers(register):
    register("simulated", _with_options(lambda options: SimulatedDriver(options), SimulatedDriverOptions))
    register("ros2", _with_options(lambda options: Ros2Driver(options), Ros2DriverOptions))  # roslibpy: on connecting


def _simulated_estimator(options: SimulatedEstimatorOptions) -> SimulatedEstimator:
    return SimulatedEstimator(options)


_simulated_estimator.needs_truth = True  # reads the simulation's ideal action


@hookimpl
def empc_register_cameras(register):
    register("fake", _with_options(lambda options: FakeCamera(options=options), FakeCameraOptions))
    from .perception.ros2_camera import Ros2Camera, Ros2CameraOptions  # roslibpy: on connecting

    register("ros2", _with_options(lambda options: Ros2Camera(options), Ros2CameraOptions))


@hookimpl
def empc_register_segmenters(register):
    register("classical", _with_options(lambda options: ClassicalSegmenter(options), ClassicalSegmenterOptions))


@hookimpl
def empc_register_skill_estimators(register):
    register("simulated", _with_options(_simulated_estimator, SimulatedEstimatorOptions))
    register("example", _with_options(lambda options: ExampleEstimator(options), ExampleEstimatorOptions))
