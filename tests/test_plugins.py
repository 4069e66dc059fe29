"""Plugin discovery: a broken plugin is reported with its name and reason and breaks nothing."""

from __future__ import annotations

import types

from empc_core.hookspecs import hookimpl
from empc_core.plugins import Registry, _load


class FakeEntryPoint:
    def __init__(self, name, target=None, error=None):
        self.name, self.value, self.dist = name, f"{name}.plugin", None
        self._target, self._error = target, error

    def load(self):
        if self._error:
            raise self._error
        return self._target


def _plugin(**hooks):
    mod = types.ModuleType("fake_plugin")
    for name, fn in hooks.items():
        setattr(mod, name, hookimpl(fn))
    return mod


def test_import_error_is_reported_and_others_load():
    reg = Registry()
    ok = _plugin(empc_register_domains=lambda register: register("toy", lambda o, c: None))
    _load(reg, [FakeEntryPoint("broken", error=ImportError("No module named 'missing_dep'")),
                FakeEntryPoint("toy", ok)])
    assert reg.plugins["broken"].error == "import failed: ImportError: No module named 'missing_dep'"
    assert reg.names("domain") == ["toy", "yaml"]  # the plugin's and the built-in YAML domain
    assert "empc" in reg.names("policy")
    assert [p.name for p in reg.failures] == ["broken"]


def test_hook_exception_is_reported_with_the_hook():
    reg = Registry()

    def boom(register):
        raise RuntimeError("cannot find the camera")

    _load(reg, [FakeEntryPoint("camera", _plugin(empc_register_observers=boom))])
    err = reg.plugins["camera"].error
    assert err == "hook empc_register_observers raised RuntimeError: cannot find the camera"
    assert "jsonl" in reg.names("observer")


def test_duplicate_name_from_a_plugin_is_refused_naming_both():
    reg = Registry()
    dup = _plugin(empc_register_policies=lambda register: register("empc", lambda o: None))
    _load(reg, [FakeEntryPoint("copycat", dup)])
    assert "policy 'empc' is registered twice: by 'empc' and by 'copycat'" in reg.plugins["copycat"].error
    assert reg.get("policy", "empc").plugin == "empc"


def test_registers_lists_what_each_plugin_added():
    reg = Registry()
    ok = _plugin(empc_register_domains=lambda register: register("toy", lambda o, c: None),
                 empc_register_robots=lambda register: register("arm", lambda: None))
    _load(reg, [FakeEntryPoint("toy", ok)])
    assert reg.plugins["toy"].registers == {"domain": ["toy"], "robot": ["arm"]}


def test_a_misspelled_hook_is_reported_and_the_rest_of_the_plugin_still_registers():
    reg = Registry()
    plugin = _plugin(empc_register_domain=lambda register: register("toy", lambda o, c: None),
                     empc_register_policies=lambda register: register("mine", lambda o: None))
    _load(reg, [FakeEntryPoint("typo", plugin)])
    assert reg.plugins["typo"].error == (
        "empc_register_domain is not an empc hook (misspelled?); the hooks are empc_register_cameras, "
        "empc_register_commands, "
        "empc_register_domains, empc_register_drivers, empc_register_estimators, "
        "empc_register_executors, empc_register_observers, empc_register_policies, empc_register_responders, "
        "empc_register_robots, empc_register_segmenters, empc_register_skill_estimators")
    assert "toy" not in reg.names("domain") and "mine" in reg.names("policy")


def test_an_unknown_name_says_which_plugin_failed_to_load_and_why():
    import pytest

    from empc_core.errors import RegistryError

    reg = Registry()
    _load(reg, [FakeEntryPoint("feeding", error=ModuleNotFoundError("No module named 'scipy_extra'"))])
    with pytest.raises(RegistryError) as err:
        reg.get("domain", "feeding")
    assert str(err.value) == (
        "unknown domain 'feeding'; registered domains: yaml; plugin 'feeding' failed to load (import failed: "
        "ModuleNotFoundError: No module named 'scipy_extra'), so nothing it registers is available: fix it and "
        "check with `empc plugins`")


def test_robots_are_built_through_the_registry():
    from empc_core.plugins import get_registry, load_robot
    from empc_core.robots import KinematicChain

    assert isinstance(load_robot("kinova_gen3"), KinematicChain)
    assert get_registry().get("robot", "kinova_gen3").plugin == "empc"  # the core's: every domain may use it
