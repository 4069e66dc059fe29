"""``empc study power``: how often each difference comes out significant with N simulated
participants — a sample-size aid for a lab, under the simulated population's assumptions."""

from __future__ import annotations

import csv
import io
import tempfile
from pathlib import Path


from ..atomic import begin_outputs, finish_outputs, write_text_atomic
from .analysis import analyze
from .runs import run_simulated
from .schema import StudyConfig, load_study

__all__ = ["power"]


def _with_seed(study: StudyConfig, seed: int) -> StudyConfig:
    return study.model_copy(update={"simulated": study.simulated.model_copy(update={"seed": seed})})


def _one_study(item: tuple[StudyConfig, str, int, int, float]) -> dict[tuple[str, str], list[bool]]:
    """One simulated study of ``n`` participants with population seed ``seed``: per (item,
    comparison), whether each test's p < alpha (a module-level function: executors pickle it)."""
    study, study_path, seed, n, alpha = item
    seeded = _with_seed(study, seed)
    with tempfile.TemporaryDirectory(prefix="empc-power-") as tmp:
        run_simulated(seeded, study_path, Path(tmp) / "data", n)
        analyze(Path(tmp) / "data", Path(tmp) / "report", study_path, intervals=False)
        rows = list(csv.DictReader(io.StringIO((Path(tmp) / "report" / "tests.csv").read_text())))
    return {(row["item"], f"{row['condition_a']} vs {row['condition_b']}"):
            [bool(row[c]) and float(row[c]) < alpha for c in ("mwu_p", "mwu_p_holm", "wilcoxon_p", "wilcoxon_p_holm")]
            for row in rows}


def power(study_path: str | Path, n: int, repeat: int, alpha: float = 0.05, out: str | Path | None = None,
          progress: bool = False, executor: str = "serial", workers: int = 1,
          scheduler: str | None = None) -> list[str]:
    """Run ``repeat`` simulated studies of ``n`` participants (population seeds
    ``simulated.seed + r``) on ``executor``; per item, the share of studies where each test's
    p < ``alpha``. Returns the table as lines of text (and writes ``power.csv``, ``power.md``
    to ``out``)."""
    from ..executors import map_ordered

    study = load_study(study_path)
    items = [(study, str(study_path), study.simulated.seed + r, n, alpha) for r in range(repeat)]
    found = map_ordered(_one_study, items, executor, workers=workers, scheduler=scheduler,
                        progress=f"simulated studies of {n}" if progress else None)
    hits: dict[tuple[str, str], list[int]] = {}
    for result in found:
        for key, flags in result.items():
            h = hits.setdefault(key, [0, 0, 0, 0])
            for j, flag in enumerate(flags):
                h[j] += flag
    header = ["item", "comparison", "mwu", "mwu_holm", "wilcoxon", "wilcoxon_holm"]
    table = [[item, comp] + [h / repeat for h in counts] for (item, comp), counts in hits.items()]
    lines = [f"power with {n} simulated participants, {repeat} simulated studies, alpha = {alpha}: "
             "share of studies with p < alpha",
             f"{'item':<26} {'comparison':<28} {'MWU':>6} {'Holm':>6} {'Wilcoxon':>9} {'Holm':>6}"]
    lines += [f"{r[0]:<26} {r[1]:<28} {r[2]:>6.2f} {r[3]:>6.2f} {r[4]:>9.2f} {r[5]:>6.2f}" for r in table]
    if out is not None:
        folder = begin_outputs(out)
        from ..atomic import write_csv_atomic

        write_csv_atomic(folder / "power.csv", header, table)
        write_text_atomic(folder / "power.md", "\n".join(["```", *lines, "```", ""]))
        finish_outputs(folder, f"empc study power {study_path} --simulated {n} --repeat {repeat}", ["power.csv", "power.md"])
    return lines
