"""Smoke test of the benchmark: it runs with tiny counts and reports the documented keys.

No timing is asserted: speed is reported by ``scripts/bench.py``, never tested.
"""

from __future__ import annotations

import json

from tsctl import bench

STEP_KEYS = {"median_ns", "q1_ns", "q3_ns", "min_ns", "max_ns", "samples"}


def test_quick_benchmark_reports_every_documented_key(tmp_path, capsys):
    """``--quick --json`` prints the table and writes every figure with its floor ratio."""
    out = tmp_path / "bench.json"
    assert bench.main(["--quick", "--no-long-chain", "--json", str(out)]) == 0
    assert "time-scaling" in capsys.readouterr().out
    report = json.loads(out.read_text())
    assert set(report) == {"machine", "settings", "robots", "runs", "targets", "viable",
                           "scenarios"}
    assert {"paper/classical", "paper/time-scaling"} <= set(report["scenarios"])
    for label, r in report["scenarios"].items():
        assert r["real_time_factor"] > 0 and r["steps"] > 0, label
    assert {"python", "numpy", "pinocchio", "cpu_count"} <= set(report["machine"])
    assert set(report["robots"]) == {"citedi_2dof", "ur5", "panda"}
    for label, r in report["robots"].items():
        for key in ("floor_controller", "floor_plant", "classical_step", "time_scaling_step",
                    "lookahead_step", "plant_step"):
            assert STEP_KEYS <= set(r[key]), (label, key)
            assert r[key]["median_ns"] > 0, (label, key)
        for key in ("classical_step", "time_scaling_step", "lookahead_step", "plant_step"):
            assert r[key]["floor_ratio"] > 0, (label, key)
        calls = r["lookahead_calls"]
        for part in ("step", "floor"):
            assert calls[part]["median_ns"] <= calls[part]["p99_ns"] <= calls[part]["max_ns"]
    viable = report["viable"]
    assert viable["points"] == 500 and viable["dof"] == 7
    assert viable["pass"]["median_ns"] > 0 and viable["refresh"]["median_ns"] > 0
    for label, r in report["runs"].items():
        assert {"real_time_factor", "steps", "wall", "result_bytes", "result_bytes_per_step",
                "by_duration"} <= set(r), label
        per_step = {row["result_bytes_per_step"] for row in r["by_duration"]}
        assert len(per_step) == 1, f"{label}: result memory is not linear in the run length"
    assert set(report["targets"]) == {"panda_step_median_ns", "panda_step_floor_ratio",
                                      "panda_real_time_factor",
                                      "scenario_real_time_factor_min"}


def test_stats_of_known_samples():
    """Median, quartiles and extremes of a known sample set."""
    s = bench.stats([5.0, 1.0, 3.0, 2.0, 4.0])
    assert (s["median_ns"], s["q1_ns"], s["q3_ns"], s["min_ns"], s["max_ns"]) == (
        3.0, 2.0, 4.0, 1.0, 5.0)
