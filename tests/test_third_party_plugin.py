"""A stranger's plugin: a package in a temporary directory, installed through the ``empc``
entry-point group into a throwaway virtual environment, used for a run, then uninstalled.

The throwaway environment (``python -m venv --without-pip`` in ``tmp_path``) sees this
environment's packages through a ``.pth`` file, so nothing is downloaded and the live
environment is never changed: a crash mid-test leaves nothing registered."""

from __future__ import annotations

import site
import subprocess
import sys
import sysconfig
import textwrap
from pathlib import Path

import pytest

PYPROJECT = """
[build-system]
requires = ["setuptools>=61"]
build-backend = "setuptools.build_meta"

[project]
name = "empc-toy-plugin"
version = "0.3.1"
dependencies = []

[project.entry-points.empc]
toy = "empc_toy_plugin"
"""

MODULE = '''
"""A two-skill toy domain, registered exactly as the guide in docs/plugin-authoring.md says."""
import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from empc_core.domain import (Attempt, AttemptResult, ConfidenceModel, Domain, QueryRequest, QuerySet,
                              QueryType, Skill, SkillLibrary, TaskPlan, TaskStep)
from empc_core.hookspecs import hookimpl


class ToyOptions(BaseModel):
    model_config = ConfigDict(extra="forbid")
    p_success: float = Field(0.5, ge=0, le=1)


class Honest(ConfidenceModel):
    def confidence(self, attempt, rng):
        return float(attempt.latent["ok"])


class Toy(Domain):
    name = "toy"

    def __init__(self, options, context):
        self.options, self.steps = options, context.steps
        self.skills = SkillLibrary([Skill("push"), Skill("pull")])
        self.queries = QuerySet([QueryType("show_me", 2, 2, 1.0, frozenset({"push", "pull"}), "points"),
                                 QueryType("chat", 1, 1, 0.5)], self.skills)
        self.confidence_model = Honest()

    def task_plan(self, rng):
        return TaskPlan([TaskStep(t + 1, ("push", "pull")[t % 2]) for t in range(self.steps)], self.skills)

    def prepare_attempt(self, step, index, rng):
        return Attempt(step, index, latent={"ok": bool(rng.random() < self.options.p_success)})

    def query_request(self, query, attempt):
        return QueryRequest(query, attempt.step, attempt.index, "?", options=["a", "b"], truth="a")

    def execute(self, attempt, answer, rng):
        return AttemptResult(answer is not None or attempt.latent["ok"], used_answer=answer is not None)


def _toy(options, context):
    return Toy(options, context)


_toy.Options = ToyOptions


@hookimpl
def empc_register_domains(register):
    register("toy", _toy)
'''

RUN = """
domain: {name: toy, options: {p_success: 0.2}}
policy: {name: empc}
task: {steps: 6}
"""


def _cli(python, *args, cwd=None):
    return subprocess.run([str(python), "-m", "empc_core.cli", *args], capture_output=True, text=True, cwd=cwd)


def _pip(python, *args):
    # this environment's pip, acting on the throwaway one
    return subprocess.run([sys.executable, "-m", "pip", "--python", str(python), "--disable-pip-version-check",
                           "--no-input", *args], capture_output=True, text=True)


def _throwaway_venv(where: Path) -> Path:
    """A venv without pip whose site-packages adds this environment's (editable installs included)."""
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(where)], check=True)
    python = where / "bin" / "python"
    purelib = subprocess.run([str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                             capture_output=True, text=True, check=True).stdout.strip()
    ours = [sysconfig.get_paths()["purelib"], *site.getsitepackages()]
    lines = "".join(f"import site; site.addsitedir({p!r})\n" for p in dict.fromkeys(ours))
    (Path(purelib) / "_empc_parent_env.pth").write_text(lines)
    return python


@pytest.fixture
def installed_toy(tmp_path):
    src = tmp_path / "empc-toy-plugin"
    (src / "empc_toy_plugin").mkdir(parents=True)
    (src / "pyproject.toml").write_text(textwrap.dedent(PYPROJECT))
    (src / "empc_toy_plugin" / "__init__.py").write_text(MODULE)
    python = _throwaway_venv(tmp_path / "venv")
    res = _pip(python, "install", "--quiet", "--no-deps", "--no-build-isolation", "--no-index", str(src))
    assert res.returncode == 0, res.stderr
    yield tmp_path, python
    # nothing to clean up in this environment: the plugin only ever lived in tmp_path/venv


@pytest.mark.subprocess
def test_install_run_uninstall(installed_toy):
    where, python = installed_toy
    listing = _cli(python, "plugins")
    assert listing.returncode == 0, listing.stdout + listing.stderr
    assert "toy 0.3.1 (empc_toy_plugin)" in listing.stdout and "domains: toy" in listing.stdout
    assert "domains: feeding" in listing.stdout  # this environment's plugins are there too
    # the live environment never saw it
    assert "empc_toy_plugin" not in _cli(sys.executable, "plugins").stdout
    cfg = where / "toy.yaml"
    cfg.write_text(RUN)
    log = where / "toy.jsonl"
    run = _cli(python, "run", str(cfg), "--log", str(log))
    assert run.returncode == 0, run.stderr
    assert "Satisfaction" in run.stdout and "domain toy, policy EMPC, T=6" in run.stdout
    assert log.read_text().count('"event": "step_end"') == 6

    res = _pip(python, "uninstall", "--yes", "empc-toy-plugin")
    assert res.returncode == 0, res.stderr
    after = _cli(python, "plugins")
    assert after.returncode == 0 and "toy" not in after.stdout
    gone = _cli(python, "run", str(cfg))
    assert gone.returncode == 2 and "unknown domain 'toy'; registered domains:" in gone.stderr
