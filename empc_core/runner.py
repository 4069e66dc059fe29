"""From a validated :class:`RunConfig` to a ready :class:`Session`, through the registry."""

from __future__ import annotations

import functools
from typing import Any

from pydantic import ValidationError

from . import contract
from .capabilities import simulates_person
from .components import build_component
from .config import RunConfig, format_validation_error
from .domain import DomainContext
from .errors import ConfigError, RegistryError
from .models import EngagementParams, WorkloadModel
from .plugins import Registry, get_registry
from .session import Session, TaskSettings, UserTargets

__all__ = ["build_session", "check_components"]


def check_components(cfg: RunConfig, where: str, built: set[str]) -> None:
    """Build ``cfg``'s session once per distinct set of components, so that a bad name or option
    of its domain, policy, responder, estimator, driver or observers is a :class:`ConfigError`
    naming ``where`` before any rollout runs (in a command of many conditions, not in a shard's
    worker). ``built`` holds the signatures already built (the run config without its seed and
    targets, which no component's construction reads); it is updated."""
    import json

    resolved = cfg.model_dump(mode="json")
    resolved.pop("seed", None)
    user = resolved.get("user") or {}
    for key in ("g_des", "tau_w", "g_des_schedule"):
        user.pop(key, None)
    signature = json.dumps(resolved, sort_keys=True)
    if signature not in built:
        build_session(cfg, where)
        built.add(signature)


def _estimator_factory(reg: Registry, cfg: RunConfig, responder: Any, source: str):
    """The factory of ``cfg.estimator`` with its options validated now (it runs at every run's
    start); an estimator that needs the true state is refused with a real responder."""
    name = cfg.estimator.name
    try:
        entry = reg.get("estimator", name)
    except RegistryError as exc:
        raise ConfigError(f"{source}: estimator.name: {exc}") from None
    model = entry.options_model
    options: Any = cfg.estimator.options
    if model is not None:
        try:
            options = model.model_validate(options)
        except ValidationError as exc:
            raise ConfigError(format_validation_error(exc, source, "estimator.options.", model)) from None
    elif options:
        raise ConfigError(f"{source}: estimator.options: estimator {name!r} takes no options (got {options!r})")
    if getattr(entry.factory, "needs_true_state", False) and not simulates_person(responder):
        allowed = [n for n in reg.names("estimator") if not getattr(reg.get("estimator", n).factory,
                                                                     "needs_true_state", False)]
        raise ConfigError(
            f"{source}: estimator.name: {name!r} reads the simulated user's true engagement, and responder "
            f"{cfg.responder.name!r} has none (a real person's engagement is unknown); with this responder use "
            f"one of: {', '.join(allowed)}")
    return functools.partial(entry.factory, options)


def _use_perception(reg: Registry, cfg: RunConfig, domain: Any, source: str, label: str) -> None:
    """Build ``cfg.perception``'s camera, segmenter and skill estimator and hand them to the domain
    (``Domain.use_perception``); a domain without it, or an estimator that reads the simulation's
    truth, is refused."""
    from .perception.setup import PerceptionSetup

    p = cfg.perception
    use = getattr(domain, "use_perception", None)
    if use is None:
        raise ConfigError(f"{source}: perception: {label} does not take a camera (it has no use_perception); "
                          "remove the perception section")
    entry = reg.get("skill_estimator", p.skill_estimator.name) if p.skill_estimator.name in reg.names(
        "skill_estimator") else None
    if entry is not None and getattr(entry.factory, "needs_truth", False):
        allowed = [n for n in reg.names("skill_estimator")
                   if not getattr(reg.get("skill_estimator", n).factory, "needs_truth", False)]
        raise ConfigError(f"{source}: perception.skill_estimator.name: {p.skill_estimator.name!r} reads the "
                          f"simulation's ideal action, which a camera's picture does not give; use one of: "
                          f"{', '.join(allowed)}")
    camera = build_component(reg, "camera", "perception.camera", p.camera.name, p.camera.options, source)
    segmenter = build_component(reg, "segmenter", "perception.segmenter", p.segmenter.name, p.segmenter.options,
                                source)
    estimator = build_component(reg, "skill_estimator", "perception.skill_estimator", p.skill_estimator.name,
                                p.skill_estimator.options, source)
    use(PerceptionSetup(camera, segmenter, estimator, p.passes, p.max_frame_age_s, p.wait_s, p.depth_search_px))


def build_session(cfg: RunConfig, source: str = "<config>", registry: Registry | None = None,
                  extra_observers: list | None = None, responder: Any = None) -> Session:
    """The session ``cfg`` describes; ``extra_observers`` are appended (the CLI's table, a log).
    ``responder``, when given, answers instead of the one ``cfg.responder`` names (e.g. a
    study's one tablet across its runs)."""
    reg = registry or get_registry()
    domain = build_component(reg, "domain", "domain", cfg.domain.name, cfg.domain.options, source,
                             DomainContext(steps=cfg.task.steps))
    label = f"domain {cfg.domain.name!r} (plugin {reg.get('domain', cfg.domain.name).plugin!r})"
    # eq. 6 at load: every skill that can be forced has a task-assistive query, for every seed
    contract.check_assistance(domain, cfg.task.tau_c, source, label)
    contract.check_content(domain, source, label)  # every interaction type shows its own content
    policy = build_component(reg, "policy", "policy", cfg.policy.name, cfg.policy.options, source)
    if responder is None:
        responder = build_component(reg, "responder", "responder", cfg.responder.name, cfg.responder.options, source)
    observers = [build_component(reg, "observer", f"observers[{i}]", o.name, o.options, source)
                 for i, o in enumerate(cfg.observers)]
    estimator = _estimator_factory(reg, cfg, responder, source)
    driver = (build_component(reg, "driver", "driver", cfg.driver.name, cfg.driver.options, source)
              if cfg.driver is not None else None)
    if cfg.perception is not None:
        _use_perception(reg, cfg, domain, source, label)
    unknown = sorted(set(cfg.user.impacts) - set(domain.queries.names))
    if unknown:
        raise ConfigError(f"{source}: user.impacts: unknown query types {unknown}; "
                          f"domain {cfg.domain.name!r} has {list(domain.queries.names)}")
    session = Session(
        domain=domain,
        policy=policy,
        responder=responder,
        task=TaskSettings(cfg.task.steps, cfg.task.max_retries, cfg.task.tau_c),
        user=UserTargets(cfg.user.g_des, cfg.user.tau_w, dict(cfg.user.impacts),
                         {c.step: c.g_des for c in cfg.user.g_des_schedule},
                         schedule_overrides_user=cfg.user.schedule_overrides_user),
        engagement=EngagementParams(cfg.engagement.lambda_g, cfg.engagement.seconds_per_step, cfg.engagement.g0),
        workload=WorkloadModel(cfg.workload.kernel(), cfg.workload.bias),
        observers=observers + list(extra_observers or []),
        seed=cfg.seed,
        estimator=estimator,
        driver=driver,
    )
    for observer in session.observers:  # a monitor draws the domain's robot: it is built by name here
        if hasattr(observer, "robot_loader") and observer.robot_loader is None:
            observer.robot_loader = lambda name, _reg=reg: _reg.get("robot", name).factory()
    session.domain_label = label
    session.require_stop_device = cfg.safety.require_stop_device
    bind = getattr(responder, "bind", None)
    if bind is not None:  # a responder that follows its session (the tablet: Stop, events)
        bind(session)
    return session
