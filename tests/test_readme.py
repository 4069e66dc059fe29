"""The README's Usage commands run as written from a fresh clone: each parses with the `empc`
command's own parser, every input file it names is in the repository, every output is under
out/ (ignored by git), and no two commands share an output folder unless one resumes the other."""

from __future__ import annotations

import re
import shlex
from pathlib import Path

from empc_core.cli import build_parser

ROOT = Path(__file__).resolve().parents[1]
OUTPUT_OPTIONS = ("--out", "--log", "--estimator-state")


def usage_commands() -> list[list[str]]:
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    block = re.search(r"## Usage\n\n```sh\n(.*?)```", text, re.S).group(1)
    commands = []
    for line in block.splitlines():
        line = line.split("#", 1)[0].strip()
        if line:
            words = shlex.split(line)
            assert words[0] == ".venv/bin/empc", line
            commands.append(words[1:])
    return commands


def test_the_usage_block_holds_the_commands():
    assert len(usage_commands()) >= 15


def test_every_usage_command_parses_and_names_files_the_repository_has():
    parser = build_parser()
    for words in usage_commands():
        args = parser.parse_args(words)  # an unknown option or a bad value exits here
        outputs = {words[i + 1] for i, w in enumerate(words[:-1]) if w in OUTPUT_OPTIONS}
        for word in words:
            if re.search(r"\.(ya?ml|jsonl?)$", word) and word not in outputs and not word.startswith("out/"):
                assert (ROOT / word).is_file(), f"README: `empc {' '.join(words)}` names {word}, which is not shipped"
        for out in outputs:
            assert out.startswith("out/"), f"README: `empc {' '.join(words)}` writes {out} outside out/"
        assert args.func is not None


def test_inputs_under_out_are_written_by_an_earlier_command():
    written: set[str] = set()
    for words in usage_commands():
        for i, word in enumerate(words):
            previous = words[i - 1] if i else ""
            if word.startswith("out/") and previous not in OUTPUT_OPTIONS and previous != "--estimator-state":
                assert word in written, f"README: `empc {' '.join(words)}` reads {word} before any command writes it"
        written |= {words[i + 1] for i, w in enumerate(words[:-1]) if w in OUTPUT_OPTIONS}


def test_no_two_commands_write_one_folder_except_a_resumed_participant_study():
    seen: dict[str, list[str]] = {}
    for words in usage_commands():
        if "--out" in words:
            seen.setdefault(words[words.index("--out") + 1], []).append(" ".join(words))
    shared = {out: cmds for out, cmds in seen.items() if len(cmds) > 1}
    assert set(shared) <= {"out/study"}, shared  # the study folder collects every participant, by design
