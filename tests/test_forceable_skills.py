"""The task-success constraint (eq. 6) checked at config load: a skill that can be forced (its
confidence model declares no floor above ``τ_c``) and that no query assists is refused by
``build_session``, for every seed, before anything runs (docs/plugin-api.md, ``ConfidenceModel.floor``)."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from empc_core.cli import main
from empc_core.config import load_run_config, parse_run_config, read_yaml
from empc_core.contract import forceable_unassisted
from empc_core.domain import (Attempt, AttemptResult, ConfidenceModel, Domain, InteractionType, QueryRequest,
                              QuerySet, Skill, SkillLibrary, TaskPlan, TaskStep, content)
from empc_core.errors import ConfigError, PluginContractError
from empc_core.plugins import get_registry, reset_registry
from empc_core.runner import build_session

ROOT = Path(__file__).resolve().parents[1]

#: the floor the test domain's confidence model declares for ``wave`` (absent: no floor method)
FLOOR: dict[str, object] = {}


class WaveConfidence(ConfidenceModel):
    """``grip`` is unsure (0); ``wave`` is given ``FLOOR["wave"]`` itself (or 0.95)."""

    def confidence(self, attempt, rng):
        if attempt.step.skill == "grip":
            return 0.0
        value = FLOOR.get("wave")
        return value if isinstance(value, float) and 0.0 <= value <= 1.0 else 0.95

    def floor(self, skill):
        return FLOOR["wave"] if skill == "wave" else None


class NoFloor(ConfidenceModel):
    """A model written before ``floor`` existed: it does not define one; never sure (0)."""

    def confidence(self, attempt, rng):
        return 0.0


class Waving(Domain):
    """``grip`` (assisted by ``point``) and ``wave`` (no query assists it), in turn."""

    name = "waving"

    def __init__(self, options, context):
        self.skills = SkillLibrary([Skill("grip"), Skill("wave")])
        assisted = frozenset(options.get("point_assists", ["grip"]))
        self.queries = QuerySet([InteractionType("point", 2, 2, 1.0, assisted, "points"),
                                 InteractionType("chat", 1, 1, 0.5, frozenset(), "choice")], self.skills)
        self.confidence_model = NoFloor() if options.get("old_model") else WaveConfidence()
        self.steps = context.steps

    def task_plan(self, rng):
        return TaskPlan([TaskStep(t, "grip" if t % 2 else "wave", f"item_{t}") for t in range(1, self.steps + 1)],
                        self.skills)

    def prepare_attempt(self, step, index, rng):
        return Attempt(step, index)

    @content("chat")
    def _which(self, query, attempt):
        return QueryRequest(query, attempt.step, attempt.index, "Which?", options=["a", "b"], truth="a")

    @content("point")
    def _where(self, query, attempt):
        return QueryRequest(query, attempt.step, attempt.index, "Where?", fields={"points": 1},
                            truth={"points": [[1.0, 2.0]]})

    def execute(self, attempt, answer, rng):
        return AttemptResult(attempt.step.skill == "wave" or answer is not None, used_answer=answer is not None)


@pytest.fixture
def waving():
    get_registry().add("domain", "waving", Waving, "acme-robots")
    FLOOR.clear()
    yield
    FLOOR.clear()
    reset_registry()


def _config(tmp_path: Path, tau_c: float = 0.5, policy: str = "empc", **options) -> Path:
    path = tmp_path / "waving.yaml"
    lines = ["domain:", "  name: waving"]
    if options:
        lines.append("  options:")
        lines += [f"    {key}: {value}" for key, value in options.items()]
    lines += [f"task: {{steps: 6, max_retries: 0, tau_c: {tau_c}}}", f"policy: {{name: {policy}}}", "seed: 3"]
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def _refusal(path: Path, tau_c: float, floor: str) -> str:
    """The message worked out by hand for ``wave`` unassisted with floor ``floor``."""
    return (f"{path}: domain 'waving' (plugin 'acme-robots'): no query is task-assistive for skill 'wave', "
            f"yet the task-success constraint can force one: an attempt whose confidence is <= task.tau_c = "
            f"{tau_c} with the retries used up must ask a query that assists its skill, and the confidence "
            f"model promises no floor above {tau_c} (floor('wave') = {floor}). Add a query whose assists "
            f"include 'wave' (the query set: point assists ['grip']; chat engagement-only), or, if the "
            f"confidence of 'wave' never falls to {tau_c} or below, declare that floor with "
            f"ConfidenceModel.floor (docs/plugin-api.md)")


def test_an_unassisted_skill_without_a_floor_is_refused_at_load_with_the_exact_message(waving, tmp_path):
    FLOOR["wave"] = None
    path = _config(tmp_path)
    with pytest.raises(ConfigError) as info:
        build_session(load_run_config(path), str(path))
    assert str(info.value) == _refusal(path, 0.5, "None")


def test_the_cli_refuses_it_with_exit_code_2_before_anything_runs(waving, tmp_path, capsys):
    FLOOR["wave"] = 0.2
    path = _config(tmp_path)
    log = tmp_path / "run.jsonl"
    assert main(["run", str(path), "--quiet", "--log", str(log)]) == 2
    err = capsys.readouterr().err
    assert err == f"error: {_refusal(path, 0.5, '0.2')}\n"
    assert "Traceback" not in err
    assert not log.exists() or log.read_text(encoding="utf-8") == ""  # nothing ran


@pytest.mark.parametrize("policy", ["empc", "always_query", "random", "periodic", "no_fake_queries"])
def test_a_floor_above_tau_c_is_accepted_and_every_seed_runs(waving, tmp_path, policy):
    FLOOR["wave"] = 0.95
    path = _config(tmp_path, policy=policy)
    session = build_session(load_run_config(path), str(path))
    for seed in range(20):
        result = session.run(seed)
        # grip (confidence 0, no retries) is forced and assisted at every odd step; wave never asks
        assert [s.success for s in result.steps] == [True] * 6
        assert all("point" in s.queries for s in result.steps if s.skill == "grip")
        assert all("point" not in s.queries for s in result.steps if s.skill == "wave")


def test_the_boundary_floor_equal_to_tau_c_can_be_forced(waving, tmp_path):
    # forced means C <= tau_c: a floor exactly at tau_c still lets C = tau_c happen
    FLOOR["wave"] = 0.5
    path = _config(tmp_path)
    with pytest.raises(ConfigError) as info:
        build_session(load_run_config(path), str(path))
    assert str(info.value) == _refusal(path, 0.5, "0.5")
    path = _config(tmp_path, tau_c=0.49)
    build_session(load_run_config(path), str(path))  # 0.5 > 0.49: wave cannot be forced


def test_a_query_that_assists_the_skill_is_the_other_way_out(waving, tmp_path):
    FLOOR["wave"] = None
    path = _config(tmp_path, point_assists="[grip, wave]")
    session = build_session(load_run_config(path), str(path))
    assert session.run().metrics.skill_success == 1.0


def test_several_skills_are_named_together(tmp_path):
    cfg = parse_run_config({"domain": {"name": "yaml", "options": {
        "skills": {"a": "", "b": "", "c": ""},
        "queries": {"ask": {"q_d": 1, "q_rd": 1, "impact": 0.5, "assists": ["b"], "form": "yes_no"}},
        "confidence": {"model": "oracle"}, "p_success": 0.5, "p_assisted": 1.0, "plan": ["a", "b", "c"]}}})
    with pytest.raises(ConfigError) as info:
        build_session(cfg, "two.yaml")
    message = str(info.value)
    assert message.startswith("two.yaml: domain 'yaml' (plugin 'empc'): no query is task-assistive for "
                              "skills 'a', 'c', yet ")
    assert "(floor('a') = 0.0, floor('c') = 0.0)" in message
    assert "Add a query whose assists include 'a', 'c' (the query set: ask assists ['b'])" in message


def test_a_model_without_floor_keeps_working_when_every_skill_is_assisted(waving, tmp_path):
    # the plugin contract only grew: a model from before floor() existed still loads and runs
    path = _config(tmp_path, old_model="true", point_assists="[grip, wave]")
    assert ConfidenceModel.floor(NoFloor(), "wave") is None
    assert build_session(load_run_config(path), str(path)).run().metrics.skill_success == 1.0
    path = _config(tmp_path, old_model="true")
    with pytest.raises(ConfigError, match=r"floor\('wave'\) = None"):
        build_session(load_run_config(path), str(path))


@pytest.mark.parametrize("bad", [math.nan, 1.4, -1.0, "high", True])
def test_a_floor_that_is_not_a_fraction_is_the_plugins_mistake(waving, tmp_path, bad):
    FLOOR["wave"] = bad
    path = _config(tmp_path)
    with pytest.raises(PluginContractError) as info:
        build_session(load_run_config(path), str(path))
    assert str(info.value) == (f"domain 'waving' (plugin 'acme-robots'): confidence_model.floor returned {bad!r} "
                               "for skill 'wave'; it must be None (no promise) or a finite number in [0, 1]")


def test_the_yaml_domain_floors_follow_its_confidence_models():
    def domain(confidence, p_success):
        cfg = parse_run_config({"domain": {"name": "yaml", "options": {
            "skills": {"a": "", "b": ""},
            "queries": {"ask": {"q_d": 1, "q_rd": 1, "impact": 0.5, "assists": ["b"], "form": "yes_no"}},
            "confidence": confidence, "p_success": p_success, "p_assisted": 1.0, "plan": ["a", "b"]}}})
        return cfg, build_session(cfg, "y.yaml").domain if not _refused(cfg) else None

    def _refused(cfg):
        try:
            build_session(cfg, "y.yaml")
        except ConfigError:
            return True
        return False

    # constant: the value itself; refused only when it is <= tau_c
    assert domain({"model": "constant", "value": 0.7}, 0.5)[1].confidence_model.floor("a") == 0.7
    assert domain({"model": "constant", "value": 0.5}, 0.5)[1] is None
    # oracle: 1 exactly for a skill that always succeeds
    d = domain({"model": "oracle"}, {"a": 1.0, "b": 0.3})[1]
    assert (d.confidence_model.floor("a"), d.confidence_model.floor("b")) == (1.0, 0.0)
    assert domain({"model": "oracle"}, {"a": 0.99, "b": 0.3})[1] is None
    # noisy binary: C = 0 needs a success with tpr < 1 or a failure with fpr < 1
    assert domain({"model": "noisy_binary", "tpr": 1.0, "fpr": 0.1}, {"a": 1.0, "b": 0.5})[1] is not None
    assert domain({"model": "noisy_binary", "tpr": 0.9, "fpr": 0.1}, {"a": 1.0, "b": 0.5})[1] is None
    assert domain({"model": "noisy_binary", "tpr": 0.0, "fpr": 1.0}, {"a": 0.0, "b": 0.5})[1] is not None


def test_hair_grooming_at_tau_c_1_forces_every_skill_and_is_refused():
    # C = 1 <= tau_c = 1: even the always-sure spray and smoothing pass can be forced
    cfg = load_run_config(ROOT / "configs" / "hair_grooming.yaml")
    cfg = cfg.model_copy(update={"task": cfg.task.model_copy(update={"tau_c": 1.0})})
    with pytest.raises(ConfigError) as info:
        build_session(cfg, "hair.yaml")
    assert "no query is task-assistive for skills 'detangle_spray', 'smooth', yet" in str(info.value)
    assert "(floor('detangle_spray') = 1.0, floor('smooth') = 1.0)" in str(info.value)


@pytest.mark.slow
def test_every_shipped_run_config_loads_and_no_skill_is_left_unassisted():
    configs = [p for p in sorted((ROOT / "configs").glob("*.yaml")) if "domain" in read_yaml(p)]
    assert {p.stem for p in configs} >= {"feeding", "hair_grooming", "assembly", "meal_prep"}
    for path in configs:
        cfg = load_run_config(path)
        session = build_session(cfg, str(path))
        assert forceable_unassisted(session.domain, cfg.task.tau_c, session.domain_label) == {}


@pytest.mark.slow
def test_hair_grooming_never_stops_for_want_of_a_query_even_without_retries():
    # before the floors, E-MPC stopped 18 of 30 such runs: "skill 'smooth' needs a task-assistive query"
    cfg = load_run_config(ROOT / "configs" / "hair_grooming.yaml")
    cfg = cfg.model_copy(update={"task": cfg.task.model_copy(update={"max_retries": 0})})
    session = build_session(cfg, "hair.yaml")
    for seed in range(6):
        session.run(seed)
