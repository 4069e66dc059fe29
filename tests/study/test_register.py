"""The enrolment register is the source of truth of who took part: a copied folder, a missing
file or a questionnaire that disagrees with the protocol log stops the analysis with a report
naming it, or with --allow-incomplete is left out and listed; the number of participants never
changes silently."""

import csv
import json
import shutil
from pathlib import Path

import numpy as np
import pytest
from scipy.stats import mannwhitneyu

from empc_core.cli import main
from empc_core.errors import ConfigError
from empc_core.study.analysis import analyze
from empc_core.study.instruments import score_sus, score_tlx_raw
from empc_core.study.runs import run_simulated
from empc_core.study.schema import load_study, parse_study
from empc_core.study.store import read_events

HERE = Path(__file__).resolve().parent
SHORT = HERE / "short_study.yaml"


def _rows(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


# slow by nature: every test reads one simulated study, made once per worker (the group keeps
# them on one worker under --dist loadgroup)
pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("study_register")]


@pytest.fixture(scope="module")
def clean(tmp_path_factory):
    """Four simulated participants, complete and consistent."""
    root = tmp_path_factory.mktemp("clean") / "data"
    run_simulated(load_study(SHORT), SHORT, root, 4)
    return root


@pytest.fixture
def data(clean, tmp_path):
    copy = tmp_path / "data"
    shutil.copytree(clean, copy)
    return copy


def _refused(data, tmp_path):
    with pytest.raises(ConfigError) as info:
        analyze(data, tmp_path / "report")
    assert not (tmp_path / "report" / "MANIFEST.json").exists()
    return str(info.value)


@pytest.mark.slow
def test_a_consistent_folder_is_analysed_with_every_enrolled_participant(data, tmp_path):
    summary = analyze(data, tmp_path / "report")
    assert summary["participants"] == summary["enrolled"] == 4 and summary["left_out"] == {}
    assert _rows(tmp_path / "report" / "left_out.csv") == []
    info = json.loads((data / "sim-001" / "participant.json").read_text())
    assert info["study_file"] == str(SHORT.resolve()) and Path(info["study_file"]).is_absolute()
    assert len(info["study_sha256"]) == 64
    report = (tmp_path / "report" / "report.md").read_text()
    assert "4 participants (4 simulated) of the 4 in the enrolment register." in report
    assert f"Study file: {SHORT.resolve()} (SHA-256 {info['study_sha256']})" in report
    assert "Every cell has as many participants." in report  # 4 = one complete block of 2 orders x 2 plates


@pytest.mark.slow
def test_the_study_file_is_found_from_any_directory(data, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert analyze(data, tmp_path / "report")["participants"] == 4


def test_a_changed_study_file_is_refused_naming_both_hashes(data, tmp_path):
    edited = tmp_path / "edited.yaml"
    edited.write_text(SHORT.read_text() + "\n# edited\n")
    with pytest.raises(ConfigError, match=r"edited.yaml: SHA-256 [0-9a-f]{12}…, but the participants ran a study file "
                                          r"with [0-9a-f]{12}…; give the file they ran with --study"):
        analyze(data, tmp_path / "report", edited)


def test_a_typod_copy_of_a_folder_stops_the_analysis_naming_it(data, tmp_path):
    shutil.copytree(data / "sim-003", data / "sim-0O3")  # the letter O for the digit 0
    text = _refused(data, tmp_path)
    assert text.startswith(f"{data}: 1 problem with the participants of the enrolment register (4 enrolled); "
                           "nothing was analysed:")
    answers = sum(e["event"] == "answer" for e in read_events(data / "sim-003" / "protocol.jsonl"))
    assert (f"sim-0O3: stray folder: {data / 'sim-0O3'}: not in the register enrolment.jsonl; its participant.json "
            f"says it is sim-003, who is registered with a folder of their own (sim-003/): a copy of it?; it holds "
            f"{answers} answers, none of them counted") in text
    assert "--allow-incomplete" in text


@pytest.mark.slow
def test_with_allow_incomplete_the_copy_is_left_out_and_listed_and_n_stays(data, tmp_path):
    shutil.copytree(data / "sim-003", data / "sim-0O3")
    summary = analyze(data, tmp_path / "report", allow_incomplete=True)
    assert summary["participants"] == 4 and list(summary["left_out"]) == ["sim-0O3"]
    left = _rows(tmp_path / "report" / "left_out.csv")
    assert [(r["participant_or_folder"], r["problem"]) for r in left] == [("sim-0O3", "stray folder")]
    assert {r["participant"] for r in _rows(tmp_path / "report" / "responses.csv")} == {
        "sim-001", "sim-002", "sim-003", "sim-004"}
    assert all(int(r["n"]) == 4 for r in _rows(tmp_path / "report" / "table.csv"))
    report = (tmp_path / "report" / "report.md").read_text()
    assert "4 participants (4 simulated) of the 4 in the enrolment register; left out: sim-0O3 (below)." in report
    assert "## Left out" in report and "- **sim-0O3**: stray folder:" in report
    manifest = json.loads((tmp_path / "report" / "MANIFEST.json").read_text())
    assert "--allow-incomplete" in manifest["command"] and "left_out.csv" in manifest["files"]


def test_a_missing_participant_json_stops_the_analysis_naming_the_participant(data, tmp_path):
    (data / "sim-002" / "participant.json").unlink()
    text = _refused(data, tmp_path)
    answers = sum(e["event"] == "answer" for e in read_events(data / "sim-002" / "protocol.jsonl"))
    assert (f"sim-002: missing file: {data / 'sim-002' / 'participant.json'}: missing; sim-002 is enrolled as number 1 "
            f"in enrolment.jsonl, and protocol.jsonl holds {answers} of their answers") in text
    summary = analyze(data, tmp_path / "report", allow_incomplete=True)
    assert (summary["participants"], summary["enrolled"]) == (3, 4)  # N = 3, said, and why
    report = (tmp_path / "report" / "report.md").read_text()
    assert "3 participants (3 simulated) of the 4 in the enrolment register; left out: sim-002 (below)." in report
    assert "- **sim-002**: missing file:" in report


def test_a_questionnaire_that_disagrees_with_the_protocol_log_is_named_with_both_values(data, tmp_path):
    info = json.loads((data / "sim-004" / "participant.json").read_text())
    name = f"questionnaire-1-{info['order'][0]}-paper_post_method.json"
    path = data / "sim-004" / name
    written = json.loads(path.read_text())
    logged = written["answers"]["engagement_tracking"]
    changed = 1 if logged != 1 else 2
    written["answers"]["engagement_tracking"] = changed
    path.write_text(json.dumps(written))
    text = _refused(data, tmp_path)
    assert (f"sim-004: disagreement: {path}: engagement_tracking = {changed}, but protocol.jsonl recorded {logged} "
            f"when it was given (after:1:{info['order'][0]}:paper_post_method)") in text
    # a yes/no answer turned into 1 is a change too (JSON true is not 1)
    written["answers"]["engagement_tracking"] = logged
    written["answers"]["workload_acceptable"] = int(written["answers"]["workload_acceptable"])
    path.write_text(json.dumps(written))
    assert "workload_acceptable = " in _refused(data, tmp_path)


def test_a_missing_questionnaire_file_of_a_finished_part_is_named(data, tmp_path):
    info = json.loads((data / "sim-001" / "participant.json").read_text())
    name = f"questionnaire-2-{info['order'][1]}-paper_post_method.json"
    (data / "sim-001" / name).unlink()
    assert (f"sim-001: missing file: {data / 'sim-001' / name}: protocol.jsonl says after:2:{info['order'][1]}:"
            "paper_post_method is done, but its answers' file is missing") in _refused(data, tmp_path)


def test_ids_and_numbers_must_agree_with_the_register(data, tmp_path):
    info = json.loads((data / "sim-001" / "participant.json").read_text())
    (data / "sim-001" / "participant.json").write_text(json.dumps({**info, "participant": "sim-01", "index": 5}))
    text = _refused(data, tmp_path)
    assert "sim-001: disagreement: " in text and "says participant 'sim-01'; the folder and the register say 'sim-001'" in text
    assert "says enrolment number 5; the register says 0" in text
    assert "enrolled with index 0; participant.json says 5" in text  # protocol.jsonl's own record


@pytest.mark.slow
def test_a_number_given_twice_and_an_enrolled_participant_without_a_folder(data, tmp_path):
    with open(data / "enrolment.jsonl", "a") as fh:
        fh.write(json.dumps({"event": "enrolled", "participant": "sim-009", "index": 2}) + "\n")
        fh.write(json.dumps({"event": "enrolled", "participant": "P10", "index": 7}) + "\n")
    text = _refused(data, tmp_path)
    assert "sim-003: duplicate: " in text and "number 2 is given to both sim-003 and sim-009" in text
    assert "P10: missing file: " in text and "P10 is enrolled as number 7 in enrolment.jsonl, but has no folder" in text
    summary = analyze(data, tmp_path / "report", allow_incomplete=True)
    assert summary["participants"] == 3 and set(summary["left_out"]) == {"sim-003", "sim-009", "P10"}


def test_answers_to_a_part_the_order_does_not_have_and_stray_files(data, tmp_path):
    info = json.loads((data / "sim-002" / "participant.json").read_text())
    wrong = f"questionnaire-1-{info['order'][1]}-paper_post_method.json"
    (data / "sim-002" / wrong).write_text("{}")
    text = _refused(data, tmp_path)
    assert f"sim-002: stray file: {data / 'sim-002' / wrong}: no part of this participant's protocol" in text


@pytest.mark.slow
def test_the_cli_exits_2_naming_the_problem_and_allow_incomplete_lists_it(data, tmp_path, capsys):
    shutil.copytree(data / "sim-003", data / "sim-0O3")
    assert main(["study", "analyze", str(data), "--out", str(tmp_path / "r"), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and "sim-0O3: stray folder" in err and "Traceback" not in err
    assert main(["study", "analyze", str(data), "--out", str(tmp_path / "r"), "--allow-incomplete", "--no-progress"]) == 0
    out, err = capsys.readouterr()
    assert "4 participants of 4 enrolled (left out: sim-0O3; left_out.csv says why)" in out
    assert "left out sim-0O3: sim-0O3: stray folder" in err


def test_an_empty_folder_has_no_register(tmp_path):
    (tmp_path / "P01").mkdir()
    with pytest.raises(ConfigError, match=r"holds no participant register \(enrolment.jsonl, .*the folders P01 are not "
                                          "counted without it"):
        analyze(tmp_path, tmp_path / "report")


@pytest.mark.slow
def test_instrument_scores_are_analysed_like_items(tmp_path):
    base = load_study(SHORT).model_dump(mode="json", exclude_none=True)
    base["questionnaires"]["after_condition"] = [{"name": "nasa_tlx_raw"}, {"name": "sus"}]
    study_file = tmp_path / "scored.yaml"
    import yaml

    study_file.write_text(yaml.safe_dump(base))
    study = parse_study(base, str(study_file))
    run_simulated(study, study_file, tmp_path / "data", 4)
    analyze(tmp_path / "data", tmp_path / "report")
    responses = _rows(tmp_path / "report" / "responses.csv")

    def scores(condition):
        out = {"tlx_raw": [], "sus": []}
        for pid in sorted({r["participant"] for r in responses}):
            mine = {r["item"]: int(r["value"]) for r in responses if r["participant"] == pid and r["condition"] == condition}
            out["tlx_raw"].append(score_tlx_raw({k[4:]: v for k, v in mine.items() if k.startswith("tlx_")}))
            out["sus"].append(score_sus([mine[f"sus_{i}"] for i in range(1, 11)]))
        return out

    by = {c: scores(c) for c in ("WorkloadAware", "E-MPC")}
    table = {(r["instrument"], r["item"], r["condition"]): r for r in _rows(tmp_path / "report" / "table.csv")}
    tests = {(r["instrument"], r["item"]): r for r in _rows(tmp_path / "report" / "tests.csv")}
    for instrument, score in (("nasa_tlx_raw", "tlx_raw"), ("sus", "sus")):
        for c in by:
            row = table[(instrument, score, c)]
            assert row["kind"] == "score" and int(row["n"]) == 4
            assert float(row["mean"]) == pytest.approx(np.mean(by[c][score]), abs=1e-6)
            assert 0 <= float(row["mean"]) <= 100
        expect = mannwhitneyu(by["WorkloadAware"][score], by["E-MPC"][score], alternative="two-sided")
        assert float(tests[(instrument, score)]["mwu_p"]) == pytest.approx(expect.pvalue, abs=1e-6)
    # the scores are in Holm's family with the items: 6 TLX subscales + 10 SUS items + 2 scores
    assert len(tests) == 18
    report = (tmp_path / "report" / "report.md").read_text()
    assert "| tlx_raw |" in report and "| sus |" in report and "Instrument scores (NASA-TLX 0-100" in report


def _set_answer(folder: Path, part: str, file: str, item: str, value) -> None:
    """Write ``value`` as the answer to ``item`` in both the part's file and protocol.jsonl (a
    consistent but impossible record, as a hand-edited or foreign folder might hold)."""
    path = folder / file
    written = json.loads(path.read_text())
    written["answers"][item] = value
    path.write_text(json.dumps(written))
    log = folder / "protocol.jsonl"
    lines = []
    for line in log.read_text().splitlines():
        event = json.loads(line)
        if event.get("event") == "answer" and event.get("part") == part and event.get("item") == item:
            event["value"] = value
        lines.append(json.dumps(event))
    log.write_text("\n".join(lines) + "\n")


def test_an_out_of_range_rating_in_both_files_is_refused_by_name(data, tmp_path):
    folder = data / "sim-004"
    info = json.loads((folder / "participant.json").read_text())
    part, file = (f"after:1:{info['order'][0]}:paper_post_method",
                  f"questionnaire-1-{info['order'][0]}-paper_post_method.json")
    _set_answer(folder, part, file, "engagement_tracking", 7)
    text = _refused(data, tmp_path)
    assert "disagreement" not in text  # the two files agree; the value is what is wrong
    for where in (folder / file, folder / "protocol.jsonl"):
        assert (f"sim-004: invalid answer: {where}: engagement_tracking = 7 in {part}: not a whole number 1 to 5 "
                "(a rating item; allowed: a whole number 1 to 5)") in text
    summary = analyze(data, tmp_path / "report", allow_incomplete=True)
    assert summary["participants"] == 3 and list(summary["left_out"]) == ["sim-004"]


def test_an_answer_of_the_wrong_type_is_refused_not_counted_as_skipped(data, tmp_path):
    folder = data / "sim-002"
    info = json.loads((folder / "participant.json").read_text())
    part, file = (f"after:2:{info['order'][1]}:paper_post_method",
                  f"questionnaire-2-{info['order'][1]}-paper_post_method.json")
    _set_answer(folder, part, file, "task_success", "4")
    _set_answer(folder, part, file, "workload_acceptable", 1)
    text = _refused(data, tmp_path)
    assert (f"sim-002: invalid answer: {folder / file}: task_success = \"4\" in {part}: not a whole number 1 to 5 "
            "(a rating item; allowed: a whole number 1 to 5)") in text
    assert (f"sim-002: invalid answer: {folder / file}: workload_acceptable = 1 in {part}: not true or false "
            "(a yes_no item; allowed: true or false)") in text


def test_an_answer_to_an_item_the_questionnaire_lacks_and_a_choice_outside_its_options(data, tmp_path):
    folder = data / "sim-001"
    _set_answer(folder, "post:paper_post_study", "post-paper_post_study.json", "preferred", "Robot C")
    _set_answer(folder, "post:paper_post_study", "post-paper_post_study.json", "mood", 3)
    text = _refused(data, tmp_path)
    assert "sim-001: invalid answer: " in text and "preferred = \"Robot C\" in post:paper_post_study: not one of" in text
    assert "mood = 3 in post:paper_post_study: the questionnaire has no item 'mood' (its items: preferred, comments)" in text


def test_a_hidden_copy_of_a_participant_is_reported_not_ignored(data, tmp_path):
    shutil.copytree(data / "sim-003", data / ".sim-003")
    text = _refused(data, tmp_path)
    answers = sum(e["event"] == "answer" for e in read_events(data / "sim-003" / "protocol.jsonl"))
    assert (f".sim-003: hidden entry: {data / '.sim-003'}: a hidden folder; its participant.json says it is sim-003, "
            f"who is registered with a folder of their own (sim-003/): a copy of it?; it holds {answers} answers, "
            "none of them counted; its name is registered participant sim-003's with the dot: a hidden copy?") in text
    summary = analyze(data, tmp_path / "report", allow_incomplete=True)
    assert summary["participants"] == 4 and list(summary["left_out"]) == [".sim-003"]  # N unchanged, and said


def test_hidden_files_are_reported_and_the_registers_lock_is_not(data, tmp_path):
    assert (data / ".enrolment.lock").exists()
    assert analyze(data, tmp_path / "ok")["left_out"] == {}
    (data / "sim-002" / ".questionnaire-1-x.json.k3j2").write_text("{}")  # a write cut short, or a copy
    (data / ".notes").write_text("x")
    text = _refused(data, tmp_path)
    assert (f"sim-002: hidden entry: {data / 'sim-002' / '.questionnaire-1-x.json.k3j2'}: a hidden file the study "
            "does not write") in text
    assert f".notes: hidden entry: {data / '.notes'}: a hidden file the study does not write" in text
