"""``empc study analyze``: the paper's table and what the paired design calls for.

From a study folder (one sub-folder per participant, :mod:`.store`):

* ``responses.csv`` — tidy: one row per participant × part × item (value, response time);
* ``table.csv`` — per item and condition: n, mean, sd (ddof = 1), missing;
* ``tests.csv`` — per item and pair of conditions: the Mann-Whitney U test (two-sided, as the
  paper reported), the Wilcoxon signed-rank test (two-sided, on the participants who answered
  both: the paired design), the rank-biserial effect size of each with a 95 % bootstrap
  interval, and Holm-corrected p-values across the items of each test;
* ``omnibus.csv`` — with three or more conditions, per item: Friedman's test (complete cases)
  with Holm across items, and Kruskal-Wallis;
* ``preference.csv``, ``queries.csv`` (asked queries and the share of engagement-only ones per
  condition, from the run logs), ``objective.csv`` (the four metrics per condition from the
  logs), ``missing.csv``, ``left_out.csv`` (with ``--allow-incomplete``: every participant or
  folder left out, and why);
* ``fig_ratings.png`` (like the paper's Fig. 5b), ``report.md``, ``MANIFEST.json`` last.

The participants are the enrolment register's (:mod:`.register`): the folder is checked against
it first, and any disagreement stops the analysis unless ``allow_incomplete`` leaves the
participants concerned out (then listed). An instrument's scores (NASA-TLX, SUS) are analysed
like its items, computed from the answers as recorded.

Statistics are scipy's and statsmodels'. A missing answer is counted in ``missing.csv`` and
the report, never dropped silently.
"""

from __future__ import annotations

import json
import sys
from dataclasses import dataclass
from itertools import combinations
from pathlib import Path
from typing import Any

import numpy as np

from .. import tables
from ..atomic import begin_outputs, finish_outputs, write_csv_atomic, write_text_atomic
from ..errors import ConfigError
from ..metrics import METRIC_NAMES, METRICS
from .instruments import SCORES, score_instrument
from .register import Audit, audit
from .store import read_events, study_digest
from ..events import QUERY, SESSION_END, SESSION_START

__all__ = ["load_responses", "analyze", "item_tests", "PAPER_TABLE"]

# The paper's Table (appendix, "Statistics of User Study"): mean ± sd, Mann-Whitney U p.
PAPER_TABLE = {
    "engagement_tracking": ((2.40, 1.07), (4.00, 0.67), 0.003),
    "task_success": ((4.70, 0.48), (4.50, 0.97), 0.925),
    "interaction_satisfaction": ((2.80, 1.14), (4.00, 1.05), 0.032),
    "agency_satisfaction": ((2.60, 1.26), (4.30, 0.95), 0.007),
}


@dataclass
class Participant:
    pid: str
    info: dict[str, Any]
    answers: list[dict[str, Any]]   # answer events
    done: set[str]
    runs: dict[str, list[dict[str, Any]]]  # condition -> events of its log


def _cell(value: Any) -> Any:
    """An answer as a CSV cell: numbers and text as they are; booleans, lists, mappings and
    None as JSON (``true``, ``null``), so R and JASP read them back unambiguously."""
    if isinstance(value, (int, float, str)) and not isinstance(value, bool):
        return value
    return json.dumps(value)


def _numeric(value: Any) -> float | None:
    if isinstance(value, bool):
        return 1.0 if value else 0.0
    if isinstance(value, (int, float)):
        return float(value)
    return None


def load_responses(root: Path, found: Audit) -> list[Participant]:
    """The participants the audit ``found`` clears, by enrolment number: their
    ``participant.json``, answers, finished parts and run logs."""
    people = []
    for pid in found.participants():
        sub = root / pid
        info = found.infos[pid]
        events = read_events(sub / "protocol.jsonl")
        runs = {name: read_events(sub / f"run-{k}-{name}.jsonl") for k, name in enumerate(info["order"], 1)}
        people.append(Participant(pid, info, [e for e in events if e.get("event") == "answer"],
                                  {e["part"] for e in events if e.get("event") == "part_done"}, runs))
    return people


def _study_for(root: Path, study_path: str | Path | None) -> tuple[str, Any, str]:
    """The study file to analyse ``root`` with (``study_path``, or the one the participants
    recorded), the study and the file's SHA-256; refused when no participant ran that file."""
    from .register import read_register
    from .schema import load_study

    enrolled, _ = read_register(root)
    recorded: dict[str, str] = {}
    for pid in enrolled:
        try:
            info = json.loads((root / pid / "participant.json").read_text(encoding="utf-8"))
        except (OSError, ValueError):
            continue
        if isinstance(info, dict) and info.get("study_file"):
            recorded.setdefault(str(info["study_file"]), info.get("study_sha256", ""))
    if study_path is None:
        if not recorded:
            raise ConfigError(f"{root}: no participant.json names the study file; give it with --study")
        if len(recorded) > 1:
            raise ConfigError(f"{root}: the participants recorded {len(recorded)} study files "
                              f"({', '.join(sorted(recorded))}); give the one to analyse with --study")
        study_path = next(iter(recorded))
    try:
        study = load_study(study_path)
    except ConfigError as exc:
        raise ConfigError(f"the study file the participants ran ({study_path}) is needed: {exc}; "
                          "give it with --study") from None
    digest = study_digest(study_path)
    ran = set(recorded.values())
    if ran and digest not in ran:
        raise ConfigError(f"{study_path}: SHA-256 {digest[:12]}…, but the participants ran a study file with "
                          f"{', '.join(sorted(d[:12] + '…' for d in ran))}; give the file they ran with --study")
    return str(study_path), study, digest


def _problems_text(found: Audit) -> str:
    lines = [f"{found.root}: {len(found.problems)} problem{'s' if len(found.problems) != 1 else ''} with the "
             f"participants of the enrolment register ({len(found.enrolled)} enrolled); nothing was analysed:"]
    lines += [f"  {p}" for p in found.problems]
    lines.append("Fix them, or give --allow-incomplete to analyse the others; the report then lists what was left "
                 "out and why.")
    return "\n".join(lines)


def _rank_biserial_u(a: np.ndarray, b: np.ndarray, axis: int = -1) -> np.ndarray | float:
    """``2 U / (n_a n_b) − 1``, ``U`` the Mann-Whitney statistic of ``b`` (pairs with ``b > a``,
    ties counted ½): positive when ``b`` is higher. ``a`` of shape (..., n_a), ``b`` (..., n_b):
    one value per leading index (the bootstrap's resamples at once)."""
    a, b = np.moveaxis(np.asarray(a, float), axis, -1), np.moveaxis(np.asarray(b, float), axis, -1)
    diff = b[..., None, :] - a[..., :, None]
    u = (diff > 0).sum(axis=(-2, -1)) + 0.5 * (diff == 0).sum(axis=(-2, -1))
    r = 2.0 * u / (a.shape[-1] * b.shape[-1]) - 1.0
    return float(r) if np.ndim(r) == 0 else r


def _rank_biserial_paired(a: np.ndarray, b: np.ndarray, axis: int = -1) -> np.ndarray | float:
    """The matched-pairs rank-biserial correlation of ``d = b − a``: (Σ ranks of ``d > 0`` −
    Σ ranks of ``d < 0``) / Σ ranks, ranks of ``|d|`` among the non-zero differences (0 when
    every ``d`` is 0). Shapes as :func:`_rank_biserial_u`."""
    from scipy.stats import rankdata

    d = np.moveaxis(np.asarray(b, float) - np.asarray(a, float), axis, -1)
    zeros = (d == 0).sum(axis=-1, keepdims=True)
    ranks = rankdata(np.abs(d), axis=-1) - zeros  # a zero |d| ranks below every other: shift them out
    positive = np.where(d > 0, ranks, 0.0).sum(axis=-1)
    negative = np.where(d < 0, ranks, 0.0).sum(axis=-1)
    total = positive + negative
    r = np.divide(positive - negative, total, out=np.zeros_like(total), where=total > 0)
    return float(r) if np.ndim(r) == 0 else r


def _ci(statistic, data, paired: bool, seed: int) -> tuple[float | None, float | None]:
    from scipy.stats import bootstrap

    try:
        res = bootstrap(data, statistic, paired=paired, vectorized=True, n_resamples=2000,
                        confidence_level=0.95, method="percentile", random_state=np.random.default_rng(seed))
    except ValueError:
        return None, None
    low, high = float(res.confidence_interval.low), float(res.confidence_interval.high)
    return (None, None) if not (np.isfinite(low) and np.isfinite(high)) else (low, high)


def item_tests(a: np.ndarray, b: np.ndarray, pa: np.ndarray, pb: np.ndarray, seed: int = 0,
               intervals: bool = True) -> dict[str, Any]:
    """Both tests of one item: ``a``, ``b`` every answer of each condition (unpaired); ``pa``,
    ``pb`` the answers of the participants who answered both, in the same order (paired);
    ``intervals``: the effect sizes' bootstrap intervals too."""
    from scipy.stats import mannwhitneyu

    from ..signed_rank import signed_rank_test

    out: dict[str, Any] = {"n_a": len(a), "n_b": len(b), "n_pairs": len(pa)}
    if len(a) and len(b):
        res = mannwhitneyu(a, b, alternative="two-sided")
        out.update(mwu_u=_finite(res.statistic), mwu_p=_finite(res.pvalue), mwu_r=_rank_biserial_u(a, b))
        if intervals:
            low, high = _ci(_rank_biserial_u, (a, b), False, seed)
            out.update(mwu_r_low=low, mwu_r_high=high)
    if len(pa) and np.any(pa != pb):
        w, p = signed_rank_test(pa, pb, zero_method="wilcox")  # scipy's wilcoxon(pa, pb), bit for bit
        out.update(wilcoxon_w=_finite(w), wilcoxon_p=_finite(p), wilcoxon_r=_rank_biserial_paired(pa, pb))
        if intervals:
            low, high = _ci(_rank_biserial_paired, (pa, pb), True, seed)
            out.update(wilcoxon_r_low=low, wilcoxon_r_high=high)
    elif len(pa):
        out.update(wilcoxon_w=0.0, wilcoxon_p=1.0, wilcoxon_r=0.0)  # every pair equal: no difference at all
    return out


def _holm(pvalues: list[float | None]) -> list[float | None]:
    from statsmodels.stats.multitest import multipletests

    given = [(i, p) for i, p in enumerate(pvalues) if p is not None and np.isfinite(p)]
    out: list[float | None] = [None] * len(pvalues)
    if given:
        adjusted = multipletests([p for _, p in given], method="holm")[1]
        for (i, _), p in zip(given, adjusted):
            out[i] = float(p)
    return out


def _omnibus(measures: list, values: dict, conditions: list[str]) -> list[list[Any]]:
    """With three or more conditions, per item: Friedman's test on the participants who answered
    every condition (the repeated-measures design), Holm across items, and Kruskal-Wallis on
    every answer; empty with two conditions (the pairwise tests say it all)."""
    from scipy.stats import friedmanchisquare, kruskal

    if len(conditions) < 3:
        return []
    rows = []
    for q, item_id, _ in measures:
        groups = [values.get((q, item_id, c), {}) for c in conditions]
        complete = sorted(set.intersection(*(set(g) for g in groups)))
        chi2 = p = h = pk = None
        same = len({v for g in groups for v in g.values()}) <= 1  # every answer equal: no difference at all
        if len(complete) >= 2:
            if same:
                chi2, p = 0.0, 1.0
            else:
                res = friedmanchisquare(*[[g[x] for x in complete] for g in groups])
                chi2, p = _finite(res.statistic), _finite(res.pvalue)
        if all(len(g) for g in groups):
            if same:
                h, pk = 0.0, 1.0
            else:
                res = kruskal(*[list(g.values()) for g in groups])
                h, pk = _finite(res.statistic), _finite(res.pvalue)
        rows.append([q, item_id, len(complete), chi2, p, None, h, pk])
    for row, adjusted in zip(rows, _holm([r[4] for r in rows])):
        row[5] = adjusted
    return rows


def _finite(x: Any) -> float | None:
    """``x`` as a float, or None (an empty cell) when a test could not give a number."""
    x = float(x)
    return x if np.isfinite(x) else None


def _fmt(x: float | None, digits: int = 3) -> str:
    return "" if x is None or not np.isfinite(x) else f"{x:.{digits}f}"


def analyze(folder: str | Path, out: str | Path, study_path: str | Path | None = None,
            intervals: bool = True, allow_incomplete: bool = False, progress: bool = False) -> dict[str, Any]:
    """Write the report of the study in ``folder`` to ``out``; the summary as a dict
    (``intervals=False``: no bootstrap intervals, for the many analyses of a power study).

    The folder is checked against its enrolment register first (:func:`.register.audit`): any
    problem raises :class:`ConfigError` naming each one, unless ``allow_incomplete``, which
    leaves out the participants and folders concerned and lists them (``left_out.csv``, the
    report). ``progress``: a bar on stderr over the tests."""
    root = Path(folder)
    study_file, study, digest, found, people = _participants_to_analyse(root, study_path, allow_incomplete)
    conditions = study.condition_names
    measures, scored = _measures(study)
    out_dir = begin_outputs(out)
    _write_responses(out_dir, people, found)
    values = _answer_values(people, scored)
    table, missing = _write_table(out_dir, measures, values, people, conditions)
    tests, omnibus = _write_tests(out_dir, measures, values, conditions, intervals, progress)
    balance = _balance(study, people)
    prefs, pref_missing, binom_p = _write_preference(out_dir, people, conditions)
    queries, objective = _write_run_logs(out_dir, people, conditions)
    _figure(out_dir / "fig_ratings.png", table, tests, conditions)
    summary = {"participants": len(people), "enrolled": len(found.enrolled), "finished": _finished(study, people),
               "preference": prefs, "preference_binom_p": binom_p, "missing_answers": len(missing),
               "left_out": {subject: [str(x) for x in problems] for subject, problems in found.left_out.items()},
               "balance": balance}
    gaze = _gaze_tables(root, out_dir, study_file, study, people, allow_incomplete)
    if gaze is not None:
        summary["gaze"] = {"frames": gaze["frames"], "chi2_p": gaze["pooled"]["chi2"]["p"]}
    report = _report(study, people, table, tests, prefs, pref_missing, binom_p, queries, objective, missing, conditions,
                     found, balance, study_file, digest)
    if gaze is not None:
        report += _gaze_section(gaze)
    write_text_atomic(out_dir / "report.md", report)
    command = f"empc study analyze {folder} --out {out}" + (" --allow-incomplete" if allow_incomplete else "")
    finish_outputs(out_dir, command, _report_files(omnibus, gaze))
    return summary


def _participants_to_analyse(root: Path, study_path: str | Path | None,
                             allow_incomplete: bool) -> tuple[str, Any, str, Audit, list[Participant]]:
    """The study file, the study, its SHA-256, the audit against the enrolment register and
    the participants it clears; :class:`ConfigError` for a problem (unless
    ``allow_incomplete``) or when nobody is left."""
    if not root.is_dir():
        raise ConfigError(f"{root}: not a folder; give the --out folder of `empc study run`")
    study_file, study, digest = _study_for(root, study_path)
    found = audit(root, study, digest)
    if found.problems and not allow_incomplete:
        raise ConfigError(_problems_text(found))
    people = load_responses(root, found)
    if not people:
        raise ConfigError(f"{root}: no participant left to analyse: "
                          + ("; ".join(str(p) for p in found.problems) if found.problems else
                             f"the register {root / 'enrolment.jsonl'} lists nobody"))
    return study_file, study, digest, found, people


def _measures(study: Any) -> tuple[list[tuple[str, str, str]], dict[str, Any]]:
    """What is analysed, as (instrument, item or score, kind), and the instruments scored from
    their answers (NASA-TLX, SUS) with their scores."""
    conditions = study.condition_names
    items = {q.name: q.resolved(conditions) for q in study.questionnaires.after_condition}
    scored = {q.name: SCORES[q.name] for q in study.questionnaires.after_condition if q.items is None and q.name in SCORES}
    measures = []
    for q, its in items.items():
        measures += [(q, it.id, it.kind) for it in its if it.kind in ("rating", "yes_no", "level", "scale21")]
        measures += [(q, name, "score") for name in scored.get(q, ())]
    return measures, scored


def _write_responses(out_dir: Path, people: list[Participant], found: Audit) -> None:
    """The tidy responses (``responses.csv``: one row per participant × part × item) and
    ``left_out.csv``."""
    rows = []
    for p in people:
        for e in p.answers:
            part = str(e["part"])
            bits = part.split(":")
            condition = bits[2] if bits[0] == "after" else ""
            position = int(bits[1]) if bits[0] == "after" else ""
            rows.append([p.pid, p.info["index"], p.info.get("simulated", False), (p.info.get("between") or {}).get("level"),
                         part, condition, position, e["item"], _cell(e["value"]), e.get("response_time_s"), e.get("at")])
    write_csv_atomic(out_dir / "responses.csv", ["participant", "index", "simulated", "between", "part", "condition",
                                                 "position", "item", "value", "response_time_s", "at"], rows)
    left_out = [[subject, problem.kind, str(problem.path), problem.text]
                for subject, problems in found.left_out.items() for problem in problems]
    write_csv_atomic(out_dir / "left_out.csv", ["participant_or_folder", "problem", "path", "what"], left_out)


def _answer_values(people: list[Participant], scored: dict[str, Any]) -> dict[tuple[str, str, str], dict[str, float]]:
    """The numeric answers after each condition, keyed (instrument, item or score, condition):
    participant -> value; an instrument's scores computed from its answers as recorded."""
    values: dict[tuple[str, str, str], dict[str, float]] = {}
    for p in people:
        _add_person_values(p, scored, values)
    return values


def _add_person_values(p: Participant, scored: dict[str, Any], values: dict[tuple[str, str, str], dict[str, float]]) -> None:
    by_part: dict[str, dict[str, Any]] = {}
    for e in p.answers:
        bits = str(e["part"]).split(":")
        if bits[0] != "after":
            continue
        by_part.setdefault(e["part"], {})[e["item"]] = e["value"]
        v = _numeric(e["value"])
        if v is not None:
            values.setdefault((bits[3], e["item"], bits[2]), {})[p.pid] = v
    for part, answers in by_part.items():  # the scores from the answers as recorded
        _, _, condition, instrument = part.split(":")
        if instrument not in scored:
            continue
        for name, score in score_instrument(instrument, answers).items():
            values.setdefault((instrument, name, condition), {})[p.pid] = float(score)


def _write_table(out_dir: Path, measures: list, values: dict, people: list[Participant],
                 conditions: list[str]) -> tuple[list[list[Any]], list[list[Any]]]:
    """Per item (and instrument score) and condition: n, mean, sd, missing (``table.csv``), and
    each missing answer with why (``missing.csv``)."""
    table, missing = [], []
    for q, item_id, kind in measures:
        for c in conditions:
            got = values.get((q, item_id, c), {})
            absent = [p for p in people if p.pid not in got]
            arr = np.array(list(got.values()))
            table.append([q, item_id, kind, c, len(arr), float(arr.mean()) if len(arr) else None,
                          float(arr.std(ddof=1)) if len(arr) > 1 else None, len(absent)])
            missing += [[person.pid, q, item_id, c, _why_missing(person, q, c, kind)] for person in absent]
    write_csv_atomic(out_dir / "table.csv", ["instrument", "item", "kind", "condition", "n", "mean", "sd", "missing"], table)
    write_csv_atomic(out_dir / "missing.csv", ["participant", "instrument", "item", "condition", "why"], missing)
    return table, missing


def _why_missing(person: Participant, q: str, c: str, kind: str) -> str:
    k = person.info["order"].index(c) + 1
    if f"after:{k}:{c}:{q}" not in person.done:
        return "the questionnaire is not finished"
    return "an item was skipped, so no score" if kind == "score" else "skipped"


_TEST_HEADER = ["instrument", "item", "condition_a", "condition_b", "n_a", "n_b", "n_pairs", "mwu_u", "mwu_p",
                "mwu_p_holm", "mwu_rank_biserial", "mwu_r_ci_low", "mwu_r_ci_high", "wilcoxon_w", "wilcoxon_p",
                "wilcoxon_p_holm", "wilcoxon_rank_biserial", "wilcoxon_r_ci_low", "wilcoxon_r_ci_high"]


def _write_tests(out_dir: Path, measures: list, values: dict, conditions: list[str], intervals: bool,
                 progress: bool) -> tuple[list[list[Any]], list[list[Any]]]:
    """The tests of every item for every pair of conditions (``tests.csv``) and, with three or
    more conditions, the omnibus tests (``omnibus.csv``)."""
    tests = []
    pairs = list(combinations(conditions, 2))
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(pairs) * len(measures), desc="study analyze: tests", unit="test", file=sys.stderr)
    try:
        for ca, cb in pairs:
            tests += _pair_tests(measures, values, ca, cb, intervals, bar)
    finally:
        if bar is not None:
            bar.close()
    write_csv_atomic(out_dir / "tests.csv", _TEST_HEADER, tests)
    omnibus = _omnibus(measures, values, conditions)
    if omnibus:
        write_csv_atomic(out_dir / "omnibus.csv", ["instrument", "item", "n_complete", "friedman_chi2", "friedman_p",
                                                   "friedman_p_holm", "kruskal_h", "kruskal_p"], omnibus)
    return tests, omnibus


def _pair_tests(measures: list, values: dict, ca: str, cb: str, intervals: bool, bar: Any) -> list[list[Any]]:
    """The rows of ``tests.csv`` for conditions ``ca`` and ``cb``: both tests of every item,
    Holm-corrected across the items of each test."""
    found_tests = []
    for q, item_id, _ in measures:
        ga, gb = values.get((q, item_id, ca), {}), values.get((q, item_id, cb), {})
        both = sorted(set(ga) & set(gb))
        res = item_tests(np.array(list(ga.values())), np.array(list(gb.values())),
                         np.array([ga[x] for x in both]), np.array([gb[x] for x in both]), intervals=intervals)
        found_tests.append((q, item_id, res))
        if bar is not None:
            bar.update()
    holm_m = _holm([r.get("mwu_p") for _, _, r in found_tests])
    holm_w = _holm([r.get("wilcoxon_p") for _, _, r in found_tests])
    return [[q, item_id, ca, cb, r["n_a"], r["n_b"], r["n_pairs"], r.get("mwu_u"), r.get("mwu_p"), hm,
             r.get("mwu_r"), r.get("mwu_r_low"), r.get("mwu_r_high"), r.get("wilcoxon_w"),
             r.get("wilcoxon_p"), hw, r.get("wilcoxon_r"), r.get("wilcoxon_r_low"), r.get("wilcoxon_r_high")]
            for (q, item_id, r), hm, hw in zip(found_tests, holm_m, holm_w)]


def _write_preference(out_dir: Path, people: list[Participant],
                      conditions: list[str]) -> tuple[dict[str, int], int, float | None]:
    """The preferred method's counts, the participants who gave none, and (two conditions) the
    two-sided binomial test against an even split; ``preference.csv``."""
    prefs = {c: 0 for c in conditions}
    pref_missing = 0
    for p in people:
        chosen = [e["value"] for e in p.answers if e["item"] == "preferred"]
        if chosen and chosen[-1] in prefs:
            prefs[chosen[-1]] += 1
        else:
            pref_missing += 1
    answered_pref = sum(prefs.values())
    binom_p = None
    if len(conditions) == 2 and answered_pref:
        from scipy.stats import binomtest

        binom_p = float(binomtest(prefs[conditions[1]], answered_pref, 0.5).pvalue)
    write_csv_atomic(out_dir / "preference.csv", ["condition", "preferred_by"],
                     [[c, n] for c, n in prefs.items()] + [["(no answer)", pref_missing]])
    return prefs, pref_missing, binom_p


def _write_run_logs(out_dir: Path, people: list[Participant],
                    conditions: list[str]) -> tuple[list[list[Any]], list[list[Any]]]:
    """From the run logs, per condition: the queries asked and the engagement-only ones
    (``queries.csv``), and the objective metrics' mean and sd over finished runs
    (``objective.csv``)."""
    queries, objective = [], []
    for c in conditions:
        asked = eo = runs = finished = 0
        metrics = []
        for p in people:
            events = p.runs.get(c, [])
            if not events:
                continue
            runs += 1
            run_asked, run_eo, run_metrics = _run_log(events)
            asked += run_asked
            eo += run_eo
            metrics += run_metrics
            finished += any(e.get("event") == SESSION_END.name for e in events)
        queries.append([c, runs, asked, eo, eo / asked if asked else None])
        objective.append([c, finished] + _mean_sd_columns(metrics))
    write_csv_atomic(out_dir / "queries.csv", ["condition", "runs", "asked", "engagement_only", "engagement_only_share"], queries)
    write_csv_atomic(out_dir / "objective.csv", ["condition", "finished_runs"] +
                     [f"{m}_{s}" for m in METRIC_NAMES for s in ("mean", "sd")], objective)
    return queries, objective


def _run_log(events: list[dict[str, Any]]) -> tuple[int, int, list[list[float]]]:
    """One run's log: the queries asked, how many of them engagement-only, and the metrics of
    its end (none when it did not finish)."""
    asked = eo = 0
    metrics = []
    only: set = set()
    for e in events:
        if e.get("event") == SESSION_START.name:
            only = set(e.get("engagement_only", []))
        elif e.get("event") == QUERY.name:
            asked += 1
            eo += e["query"] in only
        elif e.get("event") == SESSION_END.name:
            metrics.append([float(e["metrics"][m]) for m in METRIC_NAMES])
    return asked, eo, metrics


def _mean_sd_columns(metrics: list[list[float]]) -> list[float | None]:
    """Each metric's mean and sd (ddof = 1; None for fewer than two runs), both None with no run."""
    arr = np.array(metrics) if metrics else np.zeros((0, len(METRIC_NAMES)))
    return [v for j in range(len(METRIC_NAMES)) for v in
            ((float(arr[:, j].mean()), float(arr[:, j].std(ddof=1)) if len(arr) > 1 else None)
             if len(arr) else (None, None))]


def _finished(study: Any, people: list[Participant]) -> int:
    """The participants who finished: answered the first after-study questionnaire (all, without one)."""
    return (sum(1 for p in people if f"post:{study.questionnaires.after_study[0].name}" in p.done)
            if study.questionnaires.after_study else len(people))


def _gaze_tables(root: Path, out_dir: Path, study_file: str, study: Any, people: list[Participant],
                 allow_incomplete: bool) -> dict[str, Any] | None:
    """The gaze tables too, when the study has head poses (:func:`..gaze.report.gaze_report`);
    None without."""
    from ..gaze.report import gaze_present, gaze_report

    if not gaze_present(root, people):
        return None
    return gaze_report(root, out_dir, study_file, threshold=study.gaze.threshold if study.gaze else 0.3,
                       allow_incomplete=allow_incomplete, write_manifest=False)


def _report_files(omnibus: list, gaze: dict[str, Any] | None) -> list[str]:
    from ..gaze.report import GAZE_FILES

    return ["responses.csv", "table.csv", "missing.csv", "left_out.csv", "tests.csv", "preference.csv", "queries.csv",
            "objective.csv", "fig_ratings.png", "report.md"] + (["omnibus.csv"] if omnibus else []) \
        + (GAZE_FILES if gaze is not None else [])


def _gaze_section(gaze: dict[str, Any]) -> str:
    """The gaze tables' headline in the report; gaze.md has them in full."""
    from ..gaze.analysis import CATEGORIES, PAPER_HITS

    h = gaze["pooled"]["hits"]
    c2 = gaze["pooled"]["chi2"]
    lines = ["## Gaze (head pose; gaze.md has both tables, per participant and per step)", "",
             *tables.table(["category", "close (%)", "deviated (%)", "paper: close / deviated (%)"],
                           ([c.replace("_", " "), _fmt(h["close"]["rates"][c], 2) or "n/a",
                             _fmt(h["deviated"]["rates"][c], 2) or "n/a",
                             f"{PAPER_HITS[c][0]:.2f} / {PAPER_HITS[c][1]:.2f}"] for c in CATEGORIES))]
    lines += ["", (f"χ² = {c2['chi2']:.2f}, dof = {c2['dof']}, p = {c2['p']:.3g} over {c2['n']} frames"
                   if c2["p"] is not None else f"No χ² test: {c2['why']}") + " (the paper: p < 0.001).", ""]
    if gaze["problems"]:
        lines += [f"{len(gaze['problems'])} gaze problems (gaze_problems.csv).", ""]
    return "\n".join(lines)


def _balance(study: Any, people: list[Participant]) -> dict[str, Any]:
    """The counterbalancing of the analysed participants: the design in words, the count of
    each (order, level) cell as their ``participant.json`` records it, and the imbalance."""
    from .design import balance_note, block_size, cell_counts, describe_design

    levels = study.between.levels if study.between else ()
    cells = cell_counts([(p.info["order"], (p.info.get("between") or {}).get("level")) for p in people],
                        study.condition_names, levels)
    return {"design": describe_design(study.condition_names, levels, study.between.key if study.between else None),
            "block_size": block_size(len(study.condition_names), len(levels)),
            "cells": [["→".join(order), level, n] for (order, level), n in cells.items()],
            "warning": balance_note(cells, block_size(len(study.condition_names), len(levels)))}


def _figure(path: Path, table: list, tests: list, conditions: list[str]) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rated = [r for r in table if r[2] == "rating" and r[0] == "paper_post_method"] or [r for r in table if r[2] == "rating"]
    item_ids = list(dict.fromkeys(r[1] for r in rated))
    fig, ax = plt.subplots(figsize=(1.9 * max(2, len(item_ids)) + 1, 3.6), dpi=120)
    width = 0.8 / max(1, len(conditions))
    for j, c in enumerate(conditions):
        rows = [next((r for r in rated if r[1] == i and r[3] == c), None) for i in item_ids]
        means = [r[5] if r and r[5] is not None else 0 for r in rows]
        sds = [r[6] if r and r[6] is not None else 0 for r in rows]
        ax.bar(np.arange(len(item_ids)) + (j - (len(conditions) - 1) / 2) * width, means, width, yerr=sds, capsize=3,
               label=c)
    for i, item in enumerate(item_ids):
        t = next((r for r in tests if r[1] == item and r[2] == conditions[0]), None) if len(conditions) > 1 else None
        if t is not None and t[8] is not None and t[8] < 0.05:
            ax.text(i, 5.35, "*", ha="center", fontsize=16)
    ax.set_xticks(np.arange(len(item_ids)), [i.replace("_", "\n") for i in item_ids])
    ax.set_ylim(0, 6.6)
    ax.set_ylabel("rating (1-5), mean ± sd")
    ax.set_title("* p < 0.05, Mann-Whitney U (as the paper)", fontsize=9)
    ax.legend(loc="upper right", ncol=len(conditions), fontsize=8)
    fig.tight_layout()
    import io

    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    plt.close(fig)
    from ..atomic import write_bytes_atomic

    write_bytes_atomic(path, buf.getvalue())


def _report(study, people, table, tests, prefs, pref_missing, binom_p, queries, objective, missing, conditions,
            found: Audit, balance: dict[str, Any], study_file: str, digest: str) -> str:
    lines = (_report_head(study, people, conditions, found, study_file, digest) + _report_balance(balance)
             + _report_ratings(table, tests, conditions) + _report_preference(prefs, pref_missing, binom_p)
             + _report_runs(queries, objective))
    lines += ["", "## Missing answers", ""]
    lines += ([f"{len(missing)} answers missing (listed in missing.csv)."] if missing else ["None."])
    lines += ["", "Files: responses.csv (tidy), table.csv, tests.csv, preference.csv, queries.csv, objective.csv, "
              "missing.csv, left_out.csv, fig_ratings.png.", ""]
    return "\n".join(lines)


def _report_head(study, people, conditions, found: Audit, study_file: str, digest: str) -> list[str]:
    """The report's title, who was analysed of whom, the study file, and who was left out and why."""
    simulated = sum(bool(p.info.get("simulated")) for p in people)
    left = found.left_out
    lines = [f"# Study report: {study.name}", "",
             f"{len(people)} participants ({simulated} simulated) of the {len(found.enrolled)} in the enrolment register"
             + (f"; left out: {', '.join(left)} (below)" if left else "") + f". Conditions: {', '.join(conditions)}.",
             f"Study file: {study_file} (SHA-256 {digest}).", ""]
    if left:
        lines += ["## Left out", "", "Analysed with --allow-incomplete; each of these is left out entirely "
                  "(left_out.csv):", ""]
        for subject, problems in left.items():
            lines.append(f"- **{subject}**: " + "; ".join(f"{x.kind}: {x.path}: {x.text}" for x in problems))
        lines.append("")
    return lines


def _report_balance(balance: dict[str, Any]) -> list[str]:
    """The counterbalancing: the design, the participants per (order, level) cell, any imbalance."""
    return ["## Counterbalancing", "", f"{balance['design']}.", "",
            *tables.table(["order", "level", "participants"],
                          ([order, level if level is not None else "-", n] for order, level, n in balance["cells"])),
            "", f"Warning: {balance['warning']}." if balance["warning"] else "Every cell has as many participants.", ""]


def _report_ratings(table, tests, conditions) -> list[str]:
    """With two conditions, the paper's table: each item's mean ± sd per condition, both tests
    with Holm's correction, the paired effect size, and the paper's values beside."""
    if len(conditions) != 2:
        return []
    ids = [t[1] for t in tests if t[2] == conditions[0] and t[3] == conditions[1]]
    label = lambda q, item: item if ids.count(item) <= 1 else f"{q}: {item}"  # noqa: E731
    a, b = conditions
    lines = ["## Ratings (mean ± sd; p: Mann-Whitney U two-sided as the paper, and Wilcoxon signed-rank, "
             "Holm-corrected across items)", "",
             *tables.head(["item", a, b, "MWU p", "MWU p (Holm)", "Wilcoxon p", "Wilcoxon p (Holm)",
                           "rank-biserial r (95 % CI, paired)", f"paper: {a} / {b} / p"])]
    for t in tests:
        ra = next(r for r in table if r[:2] == t[:2] and r[3] == a)
        rb = next(r for r in table if r[:2] == t[:2] and r[3] == b)
        cell = lambda r: "n/a" if r[5] is None else f"{r[5]:.2f} ± {_fmt(r[6], 2) or '-'} (n={r[4]})"  # noqa: E731
        paper = PAPER_TABLE.get(t[1]) if t[0] == "paper_post_method" else None
        paper_text = f"{paper[0][0]:.2f} ± {paper[0][1]:.2f} / {paper[1][0]:.2f} ± {paper[1][1]:.2f} / {paper[2]}" if paper else ""
        ci = f"{_fmt(t[16], 2)} [{_fmt(t[17], 2)}, {_fmt(t[18], 2)}]" if t[16] is not None else ""
        lines.append(tables.row([label(t[0], t[1]), cell(ra), cell(rb), _fmt(t[8]), _fmt(t[9]), _fmt(t[14]),
                                 _fmt(t[15]), ci, paper_text]))
    lines.append("")
    lines.append("Yes/no items are scored 1 = yes, 0 = no. The rank-biserial r is positive when the second "
                 "condition is rated higher." + (" Instrument scores (NASA-TLX 0-100, higher: more workload; SUS "
                                                 "0-100, higher: more usable) are tested like the items and in "
                                                 "Holm's family with them." if any(r[2] == "score" for r in table)
                                                 else ""))
    lines.append("")
    return lines


def _report_preference(prefs, pref_missing, binom_p) -> list[str]:
    """The preferred method's counts and the binomial test against an even split."""
    lines = ["## Preferred method", ""]
    lines += [f"- {c}: {n}" for c, n in prefs.items()]
    if pref_missing:
        lines.append(f"- no answer: {pref_missing}")
    if binom_p is not None:
        lines.append(f"- two-sided binomial test against an even split: p = {binom_p:.3f} (paper: 9 of 10 preferred E-MPC)")
    return lines


def _report_runs(queries, objective) -> list[str]:
    """From the run logs: the queries asked per condition, and the objective metrics."""
    return ["", "## Queries asked (from the run logs)", "",
            *tables.table(["condition", "runs", "asked", "engagement-only", "share"],
                          ([q[0], q[1], q[2], q[3], _fmt(q[4])] for q in queries)),
            "", "The paper: 51.65 % of the queries E-MPC asked were engagement-only.", "",
            "## Objective metrics per condition (mean ± sd over finished runs)", "",
            *tables.table(["condition", "runs", *(m.label for m in METRICS)],
                          ([o[0], o[1], *(f"{_fmt(o[2 + 2 * j])} ± {_fmt(o[3 + 2 * j]) or '-'}"
                                          for j in range(len(METRICS)))] for o in objective))]
