"""Transparent E-MPC (``EMPCOptions.transparent``, policy ``transparent_empc``): it plans over
every interaction but the engagement-only questions, and ``empc compare --transparent`` /
``empc reproduce --transparent`` put it beside E-MPC and the baselines with paired p-values."""

import csv
import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from empc_core.cli import main
from empc_core.domain import QuerySet
from empc_core.errors import ConfigError
from empc_core.experiments.aggregate import StudyResults
from empc_core.metrics import METRIC_NAMES
from empc_core.experiments.simulation import Method
from empc_core.experiments.transparency import (
    TRANSPARENT_STUDY,
    _Results,
    _write,
    load_transparency_config,
    transparency_jobs,
    with_transparent,
)
from empc_core.interactions import InteractionType
from empc_core.plugins import get_registry

from .test_constraint import OPTIONS, QUERIES, name_of, random_states, state


#: The paper's query set with the feeding domain's transparent interactions
#: (configs/feeding_transparent.yaml): a choice that reorders the plan and an explanation.
WITH_TRANSPARENT = QuerySet([*QUERIES, InteractionType("which_next", 1.0, 1.0, 0.6, form="choice", effect="plan"),
                             InteractionType("explain_next", 0.2, 0.2, 0.3, form="explanation", effect="none")])


def policy(name: str):
    return get_registry().create("policy", name, dict(OPTIONS))


def test_the_policy_is_registered_with_its_name_and_option():
    p = policy("transparent_empc")
    assert p.name == "TransparentEMPC"
    assert p.options.transparent and p.options.fake_queries
    assert not policy("empc").options.transparent


def test_action_sets_of_the_three_variants():
    s = state(queries=WITH_TRANSPARENT)
    names = {n: [None if q is None else q.name for q in policy(n).actions(s)]
             for n in ("empc", "no_fake_queries", "transparent_empc")}
    assert names == {"empc": [None, "shape_mcq", "draw_points", "which_next", "explain_next"],
                     "no_fake_queries": [None, "draw_points"],
                     "transparent_empc": [None, "draw_points", "which_next", "explain_next"]}


def test_on_the_papers_query_set_it_decides_as_no_fake_queries():
    transparent, ablated = policy("transparent_empc"), policy("no_fake_queries")
    for s in random_states(seed=11, n=200):
        a, b = transparent.decide(s), ablated.decide(s)
        assert name_of(a) == name_of(b)
        assert a.explanation["planned"] == b.explanation["planned"]


@pytest.mark.slow
def test_with_a_transparent_interaction_it_asks_it_and_never_a_fake_question():
    transparent, ablated = policy("transparent_empc"), policy("no_fake_queries")
    asked = 0
    for s in random_states(seed=12, n=300):
        s = replace(s, queries=WITH_TRANSPARENT)
        d = transparent.decide(s)
        assert all(q != "shape_mcq" for q in d.explanation["planned"])
        if s.forced:
            assert d.query is not None and d.query.is_task_assistive(s.skill)
        asked += name_of(d) in ("which_next", "explain_next")
        assert set(ablated.decide(s).explanation["planned"]) <= {None, "draw_points"}
    assert asked > 0


def test_at_low_g_des_it_explains_where_e_mpc_asks_the_fake_question():
    # g = 0.1 below g_des = 0.2: E-MPC raises it with the cheap engagement-only question;
    # NoFakeQueries can only draw; transparent E-MPC uses the explanation instead
    s = state(g_des=0.2, queries=WITH_TRANSPARENT)
    assert name_of(policy("no_fake_queries").decide(s)) == "draw_points"
    assert name_of(policy("transparent_empc").decide(s)) == "explain_next"
    assert name_of(policy("empc").decide(state(g_des=0.2))) == "shape_mcq"


def test_with_transparent_puts_it_after_e_mpc_and_needs_e_mpc():
    methods = {"EMPC": Method(policy="empc"), "NeverQuery": Method(policy="never_query")}
    assert list(with_transparent(methods)) == ["EMPC", "TransparentEMPC", "NeverQuery"]
    assert with_transparent(methods)["TransparentEMPC"].policy == "transparent_empc"
    with pytest.raises(ConfigError, match=r"no 'EMPC' to compare with; methods are \['NeverQuery'\]"):
        with_transparent({"NeverQuery": Method(policy="never_query")})


def test_jobs_pair_every_method_on_the_same_conditions_and_set_p_success():
    methods = with_transparent({"EMPC": Method(policy="empc")})
    jobs = transparency_jobs({"domain": {"name": "feeding"}}, methods, [0.2, 0.8], [0.5], 3, p_values=[0.6, 0.9],
                             p_success_key="domain.options.p_success")
    assert [j.key for j in jobs] == [(m, g, p, 0.5) for p in (0.6, 0.9) for m in (("EMPC",), ("TransparentEMPC",))
                                     for g in (0.2, 0.8)]
    j = jobs[-1]
    assert j.run["domain"]["options"]["p_success"] == 0.9
    assert j.run["policy"]["name"] == "transparent_empc" and j.run["user"] == {"g_des": 0.8, "tau_w": 0.5}


def _metrics(sat):
    """Rows (N, 4) in METRIC_NAMES order: Satisfaction and Engagement Acc. ``sat``, the others 1."""
    sat = np.asarray(sat, dtype=float)
    cols = {"satisfaction": sat, "engagement_acc": sat}
    return np.column_stack([cols.get(n, np.ones_like(sat)) for n in METRIC_NAMES])


def _tau(row):
    """A row's tau_w: a number, or "all" where every tau_w is pooled."""
    return row["tau_w"] if row["tau_w"] == "all" else float(row["tau_w"])


def test_the_report_pairs_by_seed_and_computes_the_wilcoxon_p(tmp_path):
    # six pairs, transparent − E-MPC = −0.01 .. −0.06 (all below): the exact two-sided signed-rank
    # p is 2 / 2^6 = 0.03125; at tau_w 0.5 alone three pairs: p = 2 / 2^3 = 0.25
    empc = [0.9, 0.8, 0.7]
    raw = {(("EMPC",), 0.5, None, 0.5): _metrics(empc),
           (("EMPC",), 0.5, None, 1.0): _metrics(empc),
           (("TransparentEMPC",), 0.5, None, 0.5): _metrics(np.subtract(empc, [0.01, 0.02, 0.03])),
           (("TransparentEMPC",), 0.5, None, 1.0): _metrics(np.subtract(empc, [0.04, 0.05, 0.06]))}
    res = _Results(StudyResults.from_jobs(raw, {}), [None], [0.5, 1.0])
    _write(tmp_path, "t", "cmd", "intro", res, ["EMPC", "TransparentEMPC"], [0.5], 0.05)
    cost = {(_tau(r), r["metric"]): r for r in csv.DictReader(open(tmp_path / "transparent_cost.csv"))}
    assert float(cost[("all", "satisfaction")]["diff"]) == pytest.approx(-0.035)
    assert float(cost[("all", "satisfaction")]["p_value"]) == pytest.approx(0.03125, abs=1e-12)  # (written in full)
    assert cost[("all", "satisfaction")]["verdict"] == "costs"  # the whole interval below 0
    assert cost[("all", "workload_compliance")]["verdict"] == "tie"  # every pair identical
    assert float(cost[(0.5, "satisfaction")]["p_value"]) == pytest.approx(0.25)
    assert float(cost[("all", "workload_compliance")]["p_value"]) == 1.0
    pooled = {r["method"]: r for r in csv.DictReader(open(tmp_path / "transparent_pooled.csv"))}
    assert float(pooled["EMPC"]["satisfaction_diff_vs_TransparentEMPC"]) == pytest.approx(0.035)
    assert pooled["EMPC"]["p_value_vs_EMPC"] == ""
    md = (tmp_path / "transparent.md").read_text()
    assert "| 0.5 | all | -0.035" in md and "| costs |" in md
    assert json.loads((tmp_path / "MANIFEST.json").read_text())["complete"]


def test_the_packaged_study_names_both_methods_and_offers_the_transparent_interactions():
    cfg = load_transparency_config(TRANSPARENT_STUDY)
    assert list(cfg.methods)[:2] == ["EMPC", "TransparentEMPC"]
    assert cfg.grid.g_des == [0.2, 0.5, 0.8] and cfg.grid.tau_w == [0.25, 0.5, 0.75, 1.0]
    assert cfg.grid.p_success == [0.6, 0.7, 0.8, 0.9, 1.0]
    queries = cfg.base["domain"]["options"]["queries"]
    assert {n: (q["form"], q["effect"]) for n, q in queries.items()} == {
        "which_next": ("choice", "plan"), "bite_size": ("choice", "parameter"), "explain_next": ("explanation", "none")}


@pytest.mark.parametrize("name", ["transparent_paper_queries.yaml", "transparent_low_impact.yaml"])
def test_the_documented_variants_differ_from_the_packaged_study_only_in_the_interactions(name):
    packaged = load_transparency_config(TRANSPARENT_STUDY)
    variant = load_transparency_config(Path(__file__).resolve().parents[1] / "docs" / "examples" / name)
    assert variant.model_dump(exclude={"base"}) == packaged.model_dump(exclude={"base"})
    assert {k: v for k, v in variant.base.items() if k != "domain"} == {
        k: v for k, v in packaged.base.items() if k != "domain"}


def test_a_study_without_transparent_empc_is_refused_naming_the_file(tmp_path):
    bad = tmp_path / "t.yaml"
    bad.write_text(TRANSPARENT_STUDY.read_text().replace("  TransparentEMPC: {policy: transparent_empc}\n", ""))
    with pytest.raises(ConfigError, match=r"t\.yaml.*must include \['TransparentEMPC'\]"):
        load_transparency_config(bad)


ABSTRACT = "domain: {name: feeding}\nresponder: {name: simulated_user}\nuser: {impacts: {draw_points: 1.0, shape_mcq: 0.5}}\n"


@pytest.mark.slow
def test_compare_transparent_end_to_end(tmp_path):
    config = tmp_path / "run.yaml"
    config.write_text(ABSTRACT)
    out = tmp_path / "out"
    assert main(["compare", str(config), "--transparent", "--out", str(out), "--rollouts", "2", "--tau-w", "0.5",
                 "--executor", "serial", "--no-progress"]) == 0
    rows = list(csv.DictReader(open(out / "transparent.csv")))
    methods = [r["method"] for r in rows if float(r["g_des"]) == 0.2]
    assert methods[:2] == ["EMPC", "TransparentEMPC"] and "NoFakeQueries" in methods
    by = {(float(r["g_des"]), r["method"]): r for r in rows}
    for g in (0.2, 0.5, 0.8):  # the paper's query set: transparent E-MPC plans as NoFakeQueries
        assert by[(g, "TransparentEMPC")]["satisfaction_mean"] == by[(g, "NoFakeQueries")]["satisfaction_mean"]
        assert by[(g, "NoFakeQueries")]["p_value_vs_TransparentEMPC"] == "1.0"  # every pair identical (written in full)
    md = (out / "transparent.md").read_text()
    assert "TransparentEMPC and NoFakeQueries gave the same metrics in every rollout" in md
    assert "`empc compare " in md and "--transparent" in md


@pytest.mark.slow
def test_reproduce_transparent_on_a_small_grid(tmp_path):
    study = tmp_path / "study.yaml"
    text = TRANSPARENT_STUDY.read_text()
    text = text.replace("p_success: [0.6, 0.7, 0.8, 0.9, 1.0]", "p_success: [0.7, 0.9]")
    text = text.replace("tau_w: [0.25, 0.5, 0.75, 1.0]", "tau_w: [0.5]").replace("g_des: [0.2, 0.5, 0.8]", "g_des: [0.5]")
    study.write_text(text)
    out = tmp_path / "out"
    assert main(["reproduce", "--transparent", "--config", str(study), "--out", str(out), "--rollouts", "2",
                 "--executor", "serial", "--no-progress"]) == 0
    pooled = list(csv.DictReader(open(out / "transparent_pooled.csv")))
    assert [r["method"] for r in pooled][:3] == ["EMPC", "TransparentEMPC", "NoFakeQueries"]
    cost = list(csv.DictReader(open(out / "transparent_cost.csv")))
    assert {_tau(r) for r in cost} == {0.5, "all"} and len(cost) == 8
    assert sorted(json.loads((out / "MANIFEST.json").read_text())["files"]) == sorted(
        ["transparent.csv", "transparent_pooled.csv", "transparent_cost.csv", "transparent_rollouts.csv",
         "transparent.md"])


def test_the_user_study_adds_transparent_e_mpc_to_the_papers_study():
    from empc_core.study.schema import load_study

    root = Path(__file__).resolve().parents[1] / "configs"
    paper, transparent = load_study(root / "study_paper.yaml"), load_study(root / "study_transparent.yaml")
    assert [(c.name, c.policy.name) for c in transparent.conditions] == [
        *[(c.name, c.policy.name) for c in paper.conditions], ("Transparent-E-MPC", "transparent_empc")]
    # everything but the methods, the transparent interactions and the questions after each is the paper's study
    for key in ("between", "counterbalance", "calibration", "simulated"):
        assert getattr(transparent, key) == getattr(paper, key), key
    run = transparent.run
    queries = run["domain"]["options"].pop("queries")
    assert run == paper.run
    assert {n: q["effect"] for n, q in queries.items()} == {"which_next": "plan", "bite_size": "parameter",
                                                           "explain_next": "none"}
    names = [q.name for q in transparent.questionnaires.after_condition]
    assert names == ["paper_post_method", "transparency"]
