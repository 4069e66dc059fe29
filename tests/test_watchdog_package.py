"""The watchdog's ROS 2 package (ros2/empc_watchdog) is colcon-ready and its files agree: one
package name in package.xml, setup.py and the ament resource marker; the console script
points at a real function; the launch file runs that executable with the shipped parameter
file; the parameter file sets exactly the parameters the node declares, with their defaults;
every ROS package the node and the launch file import is a dependency in package.xml. None of
it needs ROS (the files are read, not built)."""

from __future__ import annotations

import ast
import configparser
import importlib
import runpy
import sys
import types
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
import yaml

from empc_watchdog import WatchdogParams, describe
from empc_watchdog import node as watchdog_node

PKG = Path(__file__).resolve().parents[1] / "ros2" / "empc_watchdog"
NAME = "empc_watchdog"


def setup_kwargs(monkeypatch) -> dict[str, object]:
    """What setup.py hands setuptools.setup, run from the package's folder (as colcon runs it)."""
    import setuptools

    captured = {}
    monkeypatch.setattr(setuptools, "setup", lambda **kw: captured.update(kw))
    monkeypatch.chdir(PKG)
    runpy.run_path(str(PKG / "setup.py"), run_name="__main__")
    return captured


def package_xml() -> ET.Element:
    return ET.parse(PKG / "package.xml").getroot()


def test_one_package_name_everywhere(monkeypatch):
    root, kw = package_xml(), setup_kwargs(monkeypatch)
    assert root.get("format") == "3"
    assert root.findtext("name") == kw["name"] == NAME
    assert kw["packages"] == [NAME]
    assert (PKG / "resource" / NAME).is_file()  # the ament index marker, named as the package
    assert (PKG / NAME / "__init__.py").is_file()
    assert root.find("export/build_type").text == "ament_python"
    import empc_watchdog

    assert root.findtext("version") == kw["version"] == empc_watchdog.__version__


def test_setup_installs_the_marker_the_manifest_the_launch_file_and_the_parameters(monkeypatch):
    data = dict(setup_kwargs(monkeypatch)["data_files"])
    assert data == {"share/ament_index/resource_index/packages": [f"resource/{NAME}"],
                    f"share/{NAME}": ["package.xml"],
                    f"share/{NAME}/launch": [f"launch/{NAME}.launch.py"],
                    f"share/{NAME}/config": [f"config/{NAME}.yaml"]}
    for files in data.values():
        assert all((PKG / f).is_file() for f in files)


def console_script(monkeypatch) -> tuple[str, str, str]:
    (line,) = setup_kwargs(monkeypatch)["entry_points"]["console_scripts"]
    name, target = (s.strip() for s in line.split("="))
    module, function = target.split(":")
    return name, module, function


def test_the_console_script_points_at_a_real_function_installed_where_ros2_run_looks(monkeypatch):
    name, module, function = console_script(monkeypatch)
    assert (name, module, function) == (NAME, "empc_watchdog.node", "main")
    assert callable(getattr(importlib.import_module(module), function))
    cfg = configparser.ConfigParser()
    cfg.read(PKG / "setup.cfg")
    assert cfg["develop"]["script_dir"] == f"$base/lib/{NAME}"  # ros2 run looks in lib/<package>
    assert cfg["install"]["install_scripts"] == f"$base/lib/{NAME}"


def test_without_ros_the_console_script_says_what_it_needs(capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "rclpy", None)  # (import rclpy raises ImportError)
    assert watchdog_node.main([]) == 2
    assert "empc_watchdog needs ROS 2 (rclpy)" in capsys.readouterr().err


def launch_node_call() -> tuple[dict[str, ast.AST], ast.AST]:
    tree = ast.parse((PKG / "launch" / f"{NAME}.launch.py").read_text())
    calls = [n for n in ast.walk(tree) if isinstance(n, ast.Call) and getattr(n.func, "id", "") == "Node"]
    (call,) = calls
    return {k.arg: k.value for k in call.keywords}, tree


def test_the_launch_file_runs_the_console_script_with_the_shipped_parameter_file(monkeypatch):
    keywords, tree = launch_node_call()
    assert ast.literal_eval(keywords["package"]) == NAME
    assert ast.literal_eval(keywords["executable"]) == console_script(monkeypatch)[0]
    assert ast.literal_eval(keywords["name"]) == watchdog_node.NODE_NAME == NAME
    assert ast.unparse(keywords["parameters"]) == "[LaunchConfiguration('params_file')]"
    declared = [n for n in ast.walk(tree) if isinstance(n, ast.Call) and getattr(n.func, "id", "") ==
                "DeclareLaunchArgument"]
    (argument,) = declared
    assert ast.literal_eval(argument.args[0]) == "params_file"
    default = next(n for n in ast.walk(tree) if isinstance(n, ast.Call) and getattr(n.func, "attr", "") == "join")
    assert [ast.literal_eval(a) for a in default.args[1:]] == ["config", f"{NAME}.yaml"]
    assert ast.unparse(default.args[0]) == f"get_package_share_directory('{NAME}')"


def shipped_parameters() -> dict[str, object]:
    document = yaml.safe_load((PKG / "config" / f"{NAME}.yaml").read_text())
    assert list(document) == [watchdog_node.NODE_NAME]  # parameters are matched to the node by its name
    return document[watchdog_node.NODE_NAME]["ros__parameters"]


def test_the_parameter_file_sets_the_declared_parameters_with_their_defaults_and_types():
    shipped, table = shipped_parameters(), describe()
    assert set(shipped) <= set(table)
    # every parameter but the empty list (a ROS 2 parameter file cannot hold an empty list) is written out
    assert set(table) - set(shipped) == {"skill_actions"}
    for name, setting in shipped.items():
        default = table[name][0]
        assert setting == default and type(setting) is type(default), name  # ROS 2 parameters are typed: 1 ≠ 1.0
    assert WatchdogParams(**shipped) == WatchdogParams()
    assert "# skill_actions: [/AcquireFood" in (PKG / "config" / f"{NAME}.yaml").read_text()


class _Descriptor:
    def __init__(self, description="", read_only=False):
        self.description, self.read_only = description, read_only


class _Uninitialized(Exception):
    pass


class _Type:
    STRING_ARRAY = "STRING_ARRAY"


class _FakeNode:
    """Records what read_parameters declares, as rclpy's Node would take it."""

    def __init__(self, overrides):
        self.declared, self.overrides = {}, overrides

    def declare_parameter(self, name, default, descriptor):
        self.declared[name] = (default, descriptor)
        return types.SimpleNamespace(value=self.overrides.get(name, default))

    def get_parameter(self, name):
        if name not in self.overrides:
            raise _Uninitialized(name)
        return types.SimpleNamespace(value=self.overrides[name])


@pytest.fixture
def fake_ros(monkeypatch):
    monkeypatch.setitem(sys.modules, "rcl_interfaces", types.ModuleType("rcl_interfaces"))
    monkeypatch.setitem(sys.modules, "rcl_interfaces.msg", types.SimpleNamespace(ParameterDescriptor=_Descriptor))
    monkeypatch.setitem(sys.modules, "rclpy", types.ModuleType("rclpy"))
    monkeypatch.setitem(sys.modules, "rclpy.exceptions",
                        types.SimpleNamespace(ParameterUninitializedException=_Uninitialized))
    monkeypatch.setitem(sys.modules, "rclpy.parameter",
                        types.SimpleNamespace(Parameter=types.SimpleNamespace(Type=_Type)))


def test_the_node_declares_every_parameter_with_its_default_and_description(fake_ros):
    node = _FakeNode({})
    params = watchdog_node.read_parameters(node)
    assert params == WatchdogParams()
    table = describe()
    assert list(node.declared) == list(table)
    for name, (default, descriptor) in node.declared.items():
        expected = "STRING_ARRAY" if name == "skill_actions" else table[name][0]
        assert default == expected, name
        assert descriptor.description == table[name][1] and descriptor.read_only
    overridden = watchdog_node.read_parameters(_FakeNode({"skill_actions": ["/AcquireFood"],
                                                          "heartbeat_timeout_s": 0.3}))
    assert overridden.actions == ("/joint_trajectory_controller/follow_joint_trajectory", "/AcquireFood")
    assert overridden.heartbeat_timeout_s == 0.3


def ros_imports(path: Path) -> set[str]:
    tree = ast.parse(path.read_text())
    names = set()
    for n in ast.walk(tree):
        if isinstance(n, ast.Import):
            names |= {a.name.split(".")[0] for a in n.names}
        elif isinstance(n, ast.ImportFrom) and n.level == 0 and n.module:
            names.add(n.module.split(".")[0])
    return {n for n in names if n not in sys.stdlib_module_names and n != "__future__"}


def test_every_ros_package_imported_is_a_dependency_in_package_xml():
    depends = {e.text for e in package_xml() if e.tag in ("depend", "exec_depend")}
    imported = ros_imports(PKG / NAME / "node.py") | ros_imports(PKG / "launch" / f"{NAME}.launch.py")
    assert imported == {"rclpy", "rcl_interfaces", "action_msgs", "builtin_interfaces", "controller_manager_msgs",
                        "std_msgs", "launch", "launch_ros", "ament_index_python"}
    assert imported <= depends
    for module in ("params.py", "logic.py", "__init__.py"):  # the plain-Python parts import no ROS
        assert ros_imports(PKG / NAME / module) == set(), module
