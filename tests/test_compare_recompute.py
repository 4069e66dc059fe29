"""Every p-value and interval ``empc compare`` publishes recomputes from the files it wrote."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest

from empc_core.cli import main
from empc_core.experiments.compare import cell_verdict
from empc_core.experiments.paired import paired_difference

ROOT = Path(__file__).resolve().parents[1]


def _rows(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def test_every_p_and_interval_of_compare_recomputes_from_compare_rollouts(tmp_path):
    assert main(["compare", str(ROOT / "configs/meal_prep.yaml"), "--out", str(tmp_path), "--rollouts", "6",
                 "--tau-w", "0.4", "0.5", "--executor", "serial", "--no-progress"]) == 0
    rollouts = _rows(tmp_path / "compare_rollouts.csv")
    by: dict[tuple, list[tuple[float, int, float]]] = {}
    for r in rollouts:
        by.setdefault((r["g_des"], r["method"]), []).append((float(r["tau_w"]), int(r["rollout"]),
                                                             float(r["satisfaction"])))

    def sat(g, m):  # by tau_w, then rollout: the pairing order
        return np.array([v for _, _, v in sorted(by[(g, m)])])

    rows = _rows(tmp_path / "compare.csv")
    checked = 0
    for r in rows:
        if r["method"] == "EMPC":
            assert r["p_value_vs_EMPC"] == r["verdict"] == ""
            continue
        d = paired_difference(sat(r["g_des"], r["method"]), sat(r["g_des"], "EMPC"))
        assert (float(r["satisfaction_diff_vs_EMPC"]), float(r["diff_lo_95"]), float(r["diff_hi_95"]),
                float(r["p_value_vs_EMPC"])) == (d.mean, d.lo, d.hi, d.p), r
        assert (r["verdict"], r["rule"]) == cell_verdict(d, 0.01)
        assert float(r["satisfaction_mean"]) == pytest.approx(sat(r["g_des"], r["method"]).mean(), abs=1e-12)
        checked += 1
    assert checked == len(rows) - len({r["g_des"] for r in rows}) > 0
    assert len(rollouts) == 2 * 6 * len(rows)  # τ_w × rollouts × (persona, method)
