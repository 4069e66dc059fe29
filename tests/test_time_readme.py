"""The script that times the README's commands for docs/cli.md reads the README's Usage as a
person does and never runs what needs a LAN address or a person."""

import importlib.util
import shlex
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
_spec = importlib.util.spec_from_file_location("time_readme", ROOT / "benchmarks" / "time_readme.py")
time_readme = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(time_readme)


def test_it_reads_every_usage_command_in_order_with_its_comment(tmp_path):
    readme = tmp_path / "README.md"
    readme.write_text("# x\n\n## Usage\n\n```sh\n.venv/bin/empc run a.yaml   # one run\n"
                      ".venv/bin/empc study run s.yaml --participant P1 --host 10.0.0.5 --ui\n"
                      "                                  # a person\n\n.venv/bin/empc plugins\n```\n\n## Next\n"
                      "```sh\n.venv/bin/empc not-this\n```\n", encoding="utf-8")
    assert time_readme.usage_commands(readme) == [
        (".venv/bin/empc run a.yaml", "one run"),
        (".venv/bin/empc study run s.yaml --participant P1 --host 10.0.0.5 --ui", "a person"),
        (".venv/bin/empc plugins", ""),
    ]


def test_the_readme_commands_are_all_empc_and_only_loopback_ones_run():
    commands = time_readme.usage_commands(ROOT / "README.md")
    assert len(commands) >= 20 and all(c.startswith(".venv/bin/empc ") for c, _ in commands)
    skipped = [c for c, _ in commands if time_readme._why_not(shlex.split(c))]
    assert skipped and all("--host" in c for c in skipped)
    assert all("192.168." not in c for c, _ in commands if not time_readme._why_not(shlex.split(c)))
    assert time_readme._why_not(shlex.split("empc run x.yaml --ui --host 127.0.0.1")) is None
