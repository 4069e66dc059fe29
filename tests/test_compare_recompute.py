"""Every p-value and interval ``empc compare`` publishes recomputes from the files it wrote."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest
import yaml

from empc_core.cli import main
from empc_core.experiments.compare import cell_verdict
from empc_core.experiments.paired import paired_difference

ROOT = Path(__file__).resolve().parents[1]


def _rows(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def _small_study(tmp_path):
    """The paper's simulation study with two personas, seven methods and three tuned values: a
    tied ablation, decisive and undecided differences and a tuned method are all still there, and
    the recomputation below does not depend on how many there are."""
    study = yaml.safe_load((ROOT / "empc_core/defaults/paper_sim.yaml").read_text(encoding="utf-8"))
    study["grid"]["g_des"] = [0.2, 0.8]
    keep = ["EMPC", "NoWorkloadCst", "NoEngagementTrack", "NoFakeQueries", "WorkloadAware", "Random", "Periodic"]
    study["methods"] = {name: spec for name, spec in study["methods"].items() if name in keep}
    study["methods"]["WorkloadAware"]["tune"]["values"] = [0.0, 1.0, 4.0]
    path = tmp_path / "small_sim.yaml"
    path.write_text(yaml.safe_dump(study, sort_keys=False), encoding="utf-8")
    return path


def test_every_p_and_interval_of_compare_recomputes_from_compare_rollouts(tmp_path):
    # 3 rollouts at each of 2 τ_w: 6 pairs per (persona, method), enough for an interval and a
    # p-value that are not degenerate, and for the pairing order (τ_w, then rollout) to matter
    out = tmp_path / "out"
    assert main(["compare", str(ROOT / "configs/meal_prep.yaml"), "--out", str(out), "--rollouts", "3",
                 "--simulation-study", str(_small_study(tmp_path)),
                 "--tau-w", "0.4", "0.5", "--executor", "serial", "--no-progress"]) == 0
    rollouts = _rows(out / "compare_rollouts.csv")
    by: dict[tuple, list[tuple[float, int, float]]] = {}
    for r in rollouts:
        by.setdefault((r["g_des"], r["method"]), []).append((float(r["tau_w"]), int(r["rollout"]),
                                                             float(r["satisfaction"])))

    def sat(g, m):  # by tau_w, then rollout: the pairing order
        return np.array([v for _, _, v in sorted(by[(g, m)])])

    rows = _rows(out / "compare.csv")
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
    assert len(rows) == 2 * 7 and len(rollouts) == 2 * 3 * len(rows)  # τ_w × rollouts × (persona, method)
    # the rules the verdicts came from: identical runs, a decisive difference
    assert {"tie", "better"} <= {r["verdict"] for r in rows}
