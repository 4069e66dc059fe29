"""The enrolment register of a study folder, and the check of the folder against it.

``DIR/enrolment.jsonl`` (:func:`.store.enrol`: append-only, under a lock) is the source of truth
of who took part and under which number. :func:`audit` checks everything else in ``DIR``
against it and against the study file:

* every folder is a registered participant's (a copied folder, ``sim-0O7`` beside ``sim-007``,
  is a *stray folder*), and every registered participant has a folder;
* the register gives each ID one number and each number one ID (else a *duplicate*);
* ``participant.json`` is there, and its ID, number, order, level and study file's SHA-256 are
  the register's, the study file's and ``protocol.jsonl``'s ``enrolled`` event's;
* every part ``protocol.jsonl`` marks done has its file (``calibration.json``,
  ``run-K-CONDITION.jsonl`` with its ``session_end``, ``questionnaire-K-CONDITION-NAME.json``,
  ``post-NAME.json``), and the answers (and scores) a file holds are the ones the protocol log
  recorded as they were given; no answer belongs to a part this participant's order does not
  have, and no questionnaire or run file is there that the protocol has no part for;
* every stored answer (in the part's file and in ``protocol.jsonl``) fits its item's scale and
  type — a rating a whole number 1 to 5, a level a multiple of its step in 0–100, a choice one of
  its options, ... (:meth:`.instruments.Item.check`), and names an item the part has (else an
  *invalid answer*: a 7 on a 1–5 scale, or ``"4"`` for 4, would move a mean or count as skipped);
* nothing hidden lies in the folder or a participant's: a dot-folder (``.sim-007``) or dot-file
  is a *hidden entry*, reported (the register's own ``.enrolment.lock`` excepted), never skipped.

Each finding is a :class:`Problem` naming the participant or folder it concerns, the file and
what is wrong. ``empc study analyze`` stops on any, or with ``--allow-incomplete`` leaves out
every participant or folder with one and lists them in its report: the number of participants
never changes silently.
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..errors import ConfigError
from .instruments import score_instrument
from .store import read_events
from ..events import SESSION_END

__all__ = ["Problem", "Audit", "read_register", "audit", "REGISTER"]

REGISTER = "enrolment.jsonl"

#: The hidden files the study store itself keeps (in the study folder); any other is reported.
_OWN_HIDDEN = {".enrolment.lock"}

_WRITTEN = re.compile(r"^(questionnaire-.+\.json|post-.+\.json|run-.+\.jsonl)$")


@dataclass(frozen=True)
class Problem:
    """One disagreement in a study folder.

    Attributes:
        subject: the participant ID or folder name that is left out with ``--allow-incomplete``.
        kind: ``register``, ``duplicate``, ``stray folder``, ``missing file``, ``stray file``,
            ``disagreement``, ``invalid answer`` or ``hidden entry``.
        path: the file or folder concerned.
        text: what is wrong, in words.
    """

    subject: str
    kind: str
    path: Path
    text: str

    def __str__(self) -> str:
        return f"{self.subject}: {self.kind}: {self.path}: {self.text}"


@dataclass
class Audit:
    """What :func:`audit` found in a study folder.

    Attributes:
        root: the study folder.
        enrolled: participant ID → enrolment number, from the register, in the register's order.
        infos: participant ID → its ``participant.json`` (those that could be read).
        problems: every :class:`Problem`, in the order found.
    """

    root: Path
    enrolled: dict[str, int]
    infos: dict[str, dict[str, Any]] = field(default_factory=dict)
    problems: list[Problem] = field(default_factory=list)

    def add(self, subject: str, kind: str, path: Path, text: str) -> None:
        self.problems.append(Problem(subject, kind, path, text))

    @property
    def left_out(self) -> dict[str, list[Problem]]:
        """Participant ID or folder name → its problems."""
        out: dict[str, list[Problem]] = {}
        for problem in self.problems:
            out.setdefault(problem.subject, []).append(problem)
        return out

    def participants(self) -> list[str]:
        """The registered participants without a problem, by enrolment number."""
        bad = self.left_out
        return [pid for pid, _ in sorted(self.enrolled.items(), key=lambda kv: kv[1]) if pid not in bad]


def read_register(root: Path) -> tuple[dict[str, int], list[Problem]]:
    """The register of ``root`` (participant ID → number) and its own problems: an ID given two
    numbers, a number given two IDs, an entry without an ID or a number. A line cut by a crash is
    no entry (its enrolment did not complete and was made again on the next run)."""
    path = root / REGISTER
    if not path.is_file():
        found = sorted(p.name for p in root.iterdir() if p.is_dir() and not p.name.startswith("."))
        raise ConfigError(f"{root}: holds no participant register ({REGISTER}, which `empc study run` keeps of who "
                          "took part and their numbers)" + (f"; the folders {', '.join(found)} are not counted without "
                                                            "it" if found else "; give the --out folder of `empc study run`"))
    enrolled: dict[str, int] = {}
    by_number: dict[int, str] = {}
    problems: list[Problem] = []
    for n, event in enumerate(read_events(path), 1):
        if event.get("event") != "enrolled":
            continue
        pid, number = event.get("participant"), event.get("index")
        if not isinstance(pid, str) or type(number) is not int or number < 0:
            problems.append(Problem(str(pid), "register", path, f"entry {n} ({json.dumps(event)}) needs a participant "
                                    "ID and a whole number ≥ 0"))
            continue
        if pid in enrolled and enrolled[pid] != number:
            problems.append(Problem(pid, "duplicate", path, f"{pid} is enrolled twice, as number {enrolled[pid]} and "
                                    f"as number {number}"))
            continue
        if number in by_number and by_number[number] != pid:
            other = by_number[number]
            text = f"number {number} is given to both {other} and {pid}"
            problems.append(Problem(other, "duplicate", path, text))
            problems.append(Problem(pid, "duplicate", path, text))
            continue
        enrolled.setdefault(pid, number)
        by_number.setdefault(number, pid)
    return enrolled, problems


def _same(a: Any, b: Any) -> bool:
    """JSON equality that tells ``true`` from ``1`` and ``1`` from ``1.0``."""
    return json.dumps(a, sort_keys=True) == json.dumps(b, sort_keys=True)


def _read_json(path: Path) -> tuple[Any, str | None]:
    try:
        return json.loads(path.read_text(encoding="utf-8")), None
    except FileNotFoundError:
        return None, None
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        return None, f"cannot be read ({exc})"


def audit(root: str | Path, study: Any, digest: str) -> Audit:
    """Check the study folder ``root`` against its register, the study ``study`` (a
    :class:`~.schema.StudyConfig`) and its file's SHA-256 ``digest``."""
    root = Path(root)
    if not root.is_dir():
        raise ConfigError(f"{root}: not a folder; give the --out folder of `empc study run`")
    enrolled, problems = read_register(root)
    found = Audit(root, enrolled, problems=problems)
    folders = sorted(p for p in root.iterdir() if p.is_dir() and not p.name.startswith("."))
    for folder in folders:
        if folder.name not in enrolled:
            found.add(folder.name, "stray folder", folder, _stray_text(folder, enrolled))
    for entry in sorted(p for p in root.iterdir() if p.name.startswith(".") and p.name not in _OWN_HIDDEN):
        found.add(entry.name, "hidden entry", entry, _hidden_text(entry, enrolled))
    for pid, number in sorted(enrolled.items(), key=lambda kv: kv[1]):
        _participant(found, root / pid, pid, number, study, digest)
    return found


def _stray_text(folder: Path, enrolled: dict[str, int]) -> str:
    info, _ = _read_json(folder / "participant.json")
    answers = sum(e.get("event") == "answer" for e in read_events(folder / "protocol.jsonl"))
    text = f"not in the register {REGISTER}"
    if isinstance(info, dict) and isinstance(info.get("participant"), str):
        said = info["participant"]
        text += f"; its participant.json says it is {said}"
        if said in enrolled and said != folder.name:
            text += f", who is registered with a folder of their own ({said}/): a copy of it?"
    return text + f"; it holds {answers} answers, none of them counted"


def _hidden_text(entry: Path, enrolled: dict[str, int]) -> str:
    """What a hidden entry is: a dot-folder that looks like a participant's, or a file."""
    if not entry.is_dir():
        return "a hidden file the study does not write; nothing in it is counted: remove it or say what it is"
    text = _stray_text(entry, enrolled).replace(f"not in the register {REGISTER}", "a hidden folder", 1)
    name = entry.name.lstrip(".")
    if name in enrolled:
        text += f"; its name is registered participant {name}'s with the dot: a hidden copy?"
    return text


def _participant(found: Audit, folder: Path, pid: str, number: int, study: Any, digest: str) -> None:
    add = lambda kind, path, text: found.add(pid, kind, path, text)  # noqa: E731
    if not folder.is_dir():
        add("missing file", folder, f"{pid} is enrolled as number {number} in {REGISTER}, but has no folder")
        return
    events = read_events(folder / "protocol.jsonl")
    answers = [e for e in events if e.get("event") == "answer"]
    info, error = _read_json(folder / "participant.json")
    if info is None or not isinstance(info, dict):
        add("missing file", folder / "participant.json",
            (error or "missing") + f"; {pid} is enrolled as number {number} in {REGISTER}, and protocol.jsonl holds "
            f"{len(answers)} of their answers")
        return
    found.infos[pid] = info
    where = folder / "participant.json"
    if info.get("participant") != pid:
        add("disagreement", where, f"says participant {info.get('participant')!r}; the folder and the register say {pid!r}")
    if info.get("index") != number:
        add("disagreement", where, f"says enrolment number {info.get('index')!r}; the register says {number}")
    if info.get("study_sha256") != digest:
        add("disagreement", where, f"{pid} ran the study file with SHA-256 {str(info.get('study_sha256'))[:12]}…, "
            f"not the one analysed ({digest[:12]}…)")
    order = info.get("order")
    if not isinstance(order, list) or sorted(map(str, order)) != sorted(study.condition_names):
        add("disagreement", where, f"order {order!r} is not an order of the study's conditions {study.condition_names}")
        return
    if study.between is not None:
        between = info.get("between") or {}
        if between.get("key") != study.between.key or between.get("level") not in study.between.levels:
            add("disagreement", where, f"between {info.get('between')!r}: the study's factor is {study.between.key} "
                f"with levels {study.between.levels}")
    if not events:
        add("missing file", folder / "protocol.jsonl", "missing or empty; it is the record of every answer as given")
        return
    enrolled_event = next((e for e in events if e.get("event") == "enrolled"), None)
    if enrolled_event is not None:
        for key in ("index", "order", "between"):
            if key in enrolled_event and not _same(enrolled_event[key], info.get(key)):
                add("disagreement", folder / "protocol.jsonl", f"enrolled with {key} {enrolled_event[key]!r}; "
                    f"participant.json says {info.get(key)!r}")
    _parts(found, folder, pid, study, order, events)


def _parts(found: Audit, folder: Path, pid: str, study: Any, order: list[str], events: list[dict[str, Any]]) -> None:
    from .protocol import parts_of

    add = lambda kind, path, text: found.add(pid, kind, path, text)  # noqa: E731
    parts = {p.name: p for p in parts_of(study, order)}
    given: dict[str, dict[str, Any]] = {}
    for e in events:
        if e.get("event") != "answer":
            continue
        if e.get("part") not in parts:
            add("disagreement", folder / "protocol.jsonl", f"an answer to {e.get('item')!r} in part {e.get('part')!r}, "
                f"which this participant's protocol (order {' then '.join(order)}) does not have")
            continue
        given.setdefault(e["part"], {})[e.get("item")] = e.get("value")
    done = {e.get("part") for e in events if e.get("event") == "part_done"}
    expected = set()
    for name, part in parts.items():
        if part.kind == "run":
            log = f"run-{part.k}-{part.condition}.jsonl"
            expected.add(log)
            if name in done and not any(e.get("event") == SESSION_END.name for e in read_events(folder / log)):
                add("missing file", folder / log, f"protocol.jsonl says {name} is done, but the run's log "
                    + ("is missing" if not (folder / log).exists() else "has no session_end"))
            continue
        file = {"calibration": "calibration.json", "after": f"questionnaire-{part.k}-{part.condition}-{part.instrument}.json",
                "post": f"post-{part.instrument}.json"}.get(part.kind)
        if file is None:
            continue
        expected.add(file)
        data, error = _read_json(folder / file)
        if error:
            add("disagreement", folder / file, error)
            continue
        if data is None:
            if name in done:
                add("missing file", folder / file, f"protocol.jsonl says {name} is done, but its answers' file is missing")
            continue
        _compare(found, pid, folder / file, name, part, data, given.get(name, {}))
        _check_answers(found, pid, folder, file, name, _items(study, part, order), data, given.get(name, {}))
    for path in sorted(folder.iterdir()):
        if _WRITTEN.match(path.name) and path.name not in expected:
            add("stray file", path, f"no part of this participant's protocol (order {' then '.join(order)}) writes it")
        elif path.name.startswith("."):
            add("hidden entry", path, "a hidden " + ("folder" if path.is_dir() else "file") + " the study does not "
                "write (a copy, or a write cut short?); nothing in it is counted: remove it or say what it is")


def _items(study: Any, part: Any, order: list[str]) -> dict[str, Any] | None:
    """The items of a calibration or questionnaire part by id (``None``: not known here)."""
    if part.kind == "calibration":
        return {item.id: item for item in study.calibration}
    group = study.questionnaires.after_condition if part.kind == "after" else study.questionnaires.after_study
    q = next((x for x in group if x.name == part.instrument), None)
    return None if q is None else {item.id: item for item in q.resolved(order)}


def _check_answers(found: Audit, pid: str, folder: Path, file: str, name: str, items: dict[str, Any] | None,
                   data: Any, logged: dict[str, Any]) -> None:
    """Every answer of the part's file and of protocol.jsonl against its item's scale and type."""
    if items is None:
        return
    written = data.get("answers") if isinstance(data, dict) else None
    for where, answers in ((folder / file, written if isinstance(written, dict) else {}),
                           (folder / "protocol.jsonl", logged)):
        for item_id in sorted(answers, key=str):
            value = answers[item_id]
            item = items.get(item_id)
            if item is None:
                found.add(pid, "invalid answer", where, f"{item_id} = {json.dumps(value)} in {name}: the questionnaire "
                          f"has no item {item_id!r} (its items: {', '.join(items)})")
                continue
            why = item.check(value)
            if why:
                found.add(pid, "invalid answer", where, f"{item_id} = {json.dumps(value)} in {name}: {why} "
                          f"(a {item.kind} item; allowed: {item.allowed()})")


def _compare(found: Audit, pid: str, path: Path, name: str, part: Any, data: Any, logged: dict[str, Any]) -> None:
    """The answers (and scores) of a part's file against those ``protocol.jsonl`` recorded."""
    add = lambda text: found.add(pid, "disagreement", path, text)  # noqa: E731
    written = data.get("answers") if isinstance(data, dict) else None
    if not isinstance(written, dict):
        add("holds no answers mapping")
        return
    for item in sorted(set(written) | set(logged)):
        if item not in logged:
            add(f"{item} = {json.dumps(written[item])}, but protocol.jsonl has no answer to {item} in {name}")
        elif item not in written:
            add(f"{item} is missing; protocol.jsonl recorded {json.dumps(logged[item])} in {name}")
        elif not _same(written[item], logged[item]):
            add(f"{item} = {json.dumps(written[item])}, but protocol.jsonl recorded {json.dumps(logged[item])} "
                f"when it was given ({name})")
    if part.kind in ("after", "post"):
        scores = score_instrument(part.instrument, logged)
        if "scores" in data and not _same(data["scores"], scores):
            add(f"scores {json.dumps(data['scores'])}, but the recorded answers score {json.dumps(scores)}")
