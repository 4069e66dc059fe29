"""A stranger's plugin: a package in a temporary directory, installed through the ``empc``
entry-point group, used for a run, then uninstalled."""

from __future__ import annotations

import subprocess
import sys
import textwrap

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


def _cli(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "empc_core.cli", *args], capture_output=True, text=True, cwd=cwd)


def _pip(*args):
    return subprocess.run([sys.executable, "-m", "pip", *args], capture_output=True, text=True)


@pytest.fixture
def installed_toy(tmp_path):
    src = tmp_path / "empc-toy-plugin"
    (src / "empc_toy_plugin").mkdir(parents=True)
    (src / "pyproject.toml").write_text(textwrap.dedent(PYPROJECT))
    (src / "empc_toy_plugin" / "__init__.py").write_text(MODULE)
    res = _pip("install", "--quiet", "--no-deps", "--no-build-isolation", str(src))
    assert res.returncode == 0, res.stderr
    try:
        yield tmp_path
    finally:
        _pip("uninstall", "--yes", "empc-toy-plugin")


def test_install_run_uninstall(installed_toy):
    listing = _cli("plugins")
    assert listing.returncode == 0, listing.stdout + listing.stderr
    assert "toy 0.3.1 (empc_toy_plugin)" in listing.stdout and "domains: toy" in listing.stdout
    cfg = installed_toy / "toy.yaml"
    cfg.write_text(RUN)
    log = installed_toy / "toy.jsonl"
    run = _cli("run", str(cfg), "--log", str(log))
    assert run.returncode == 0, run.stderr
    assert "Satisfaction" in run.stdout and "domain toy, policy EMPC, T=6" in run.stdout
    assert log.read_text().count('"event": "step_end"') == 6

    _pip("uninstall", "--yes", "empc-toy-plugin")
    after = _cli("plugins")
    assert "toy" not in after.stdout
    gone = _cli("run", str(cfg))
    assert gone.returncode == 2 and "unknown domain 'toy'; registered domains:" in gone.stderr
