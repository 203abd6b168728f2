"""Smoke test of the benchmark: it runs with tiny counts and reports the documented keys.

No timing is asserted: speed is reported by ``scripts/bench.py``, never tested.
"""

from __future__ import annotations

import json

import pytest

import benchmarks.__main__ as bench
from benchmarks import report as bench_report
from benchmarks.report import RESULTS_BEGIN, RESULTS_END, results_block
from benchmarks.timing import stats
from tsctl.exceptions import ConfigError

STEP_KEYS = {"median_ns", "q1_ns", "q3_ns", "min_ns", "max_ns", "samples"}


def test_quick_benchmark_reports_every_documented_key(tmp_path, capsys):
    """``--quick --json`` prints the table and writes every figure with its floor ratio."""
    out = tmp_path / "bench.json"
    assert bench.main(["--quick", "--no-long-chain", "--json", str(out)]) == 0
    assert "time-scaling" in capsys.readouterr().out
    report = json.loads(out.read_text())
    assert set(report) == {"machine", "settings", "robots", "runs", "targets", "viable",
                           "scenarios", "observer"}
    for label, r in report["observer"].items():
        assert r["plain"] > 0 and r["observer"] > 0, label
        assert r["added_ns"] == r["observer"] - r["plain"]
    assert {"paper/classical", "paper/time-scaling"} <= set(report["scenarios"])
    timed = {label: r for label, r in report["scenarios"].items() if "diverged_s" not in r}
    assert {"paper/classical", "paper/time-scaling"} <= set(timed)  # a diverged run: its time
    for label, r in report["scenarios"].items():
        assert r["diverged_s"] > 0 if label not in timed else \
            r["real_time_factor"] > 0 and r["steps"] > 0, label
    assert {"python", "numpy", "pinocchio", "cpu_count"} <= set(report["machine"])
    assert set(report["robots"]) == {"citedi_2dof", "ur5", "panda"}
    for label, r in report["robots"].items():
        for key in ("floor_controller", "floor_plant", "classical_step", "time_scaling_step",
                    "lookahead_step", "plant_step"):
            assert STEP_KEYS <= set(r[key]), (label, key)
            assert r[key]["median_ns"] > 0, (label, key)
        for key in ("classical_step", "time_scaling_step", "lookahead_step", "plant_step",
                    "mujoco_plant_step"):  # MuJoCo is in the test extra
            assert r[key]["floor_ratio"] > 0, (label, key)
        assert r["floor_mujoco"]["median_ns"] > 0, label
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
    for r in timed.values():
        assert r["best_real_time_factor"] >= r["real_time_factor"]
    block = results_block(report)  # the generated tables of docs/performance.md
    assert block.startswith(RESULTS_BEGIN) and block.endswith(RESULTS_END)
    slowest = min(r["real_time_factor"] for r in timed.values())
    assert f"| {slowest:.3g}× |" in block  # the target row states the measured figure
    rows = [line for line in block.splitlines() if line.startswith("| panda | 7 |")]
    assert [line.split(" | ")[2] for line in rows] == ["classical", "time-scaling",
                                                        "lookahead", "plant",
                                                        "plant (mujoco)"]


def test_write_docs_replaces_only_the_generated_block(tmp_path, monkeypatch):
    """The splice keeps the text around the markers and refuses a page without them."""
    page = tmp_path / "docs" / "performance.md"
    page.parent.mkdir()
    page.write_text(f"intro\n{RESULTS_BEGIN}\nold\n{RESULTS_END}\noutro\n")
    monkeypatch.setattr(bench_report, "ROOT", tmp_path)  # the checkout the docs are written to
    bench_report.splice_doc(f"{RESULTS_BEGIN}\nnew\n{RESULTS_END}", RESULTS_BEGIN, RESULTS_END)
    assert page.read_text() == (f"intro\n{RESULTS_BEGIN}\nnew\n{RESULTS_END}"
                                "\noutro\n")
    page.write_text("no markers\n")
    with pytest.raises(ConfigError, match="has no"):
        bench_report.splice_doc("x", RESULTS_BEGIN, RESULTS_END)


def test_stats_of_known_samples():
    """Median, quartiles and extremes of a known sample set."""
    s = stats([5.0, 1.0, 3.0, 2.0, 4.0])
    assert (s["median_ns"], s["q1_ns"], s["q3_ns"], s["min_ns"], s["max_ns"]) == (
        3.0, 2.0, 4.0, 1.0, 5.0)


def _adaptive_case(median: float, p99: float, update_ms: float, late: int, ratio: float):
    call = {"median_ns": median, "p99_ns": p99, "max_ns": 2 * p99, "calls": 10}
    floor = {"median_ns": 2000.0, "p99_ns": 4000.0, "max_ns": 5000.0, "calls": 10}
    update = {"median_ns": 1e6, "q1_ns": 1e6, "q3_ns": 1e6, "min_ns": 1e6, "max_ns": 2e6,
              "samples": 3}
    unpaced = {"median_ns": 500.0, "p99_ns": 1000.0, "max_ns": 2000.0, "calls": 10}
    catch_up = dict(update, median_ns=2e5, max_ns=4e5)
    return {"step": call, "floor": floor, "floor_unpaced": unpaced,
            "median_floor_ratio": median / 2000.0, "p99_floor_ratio": p99 / 4000.0,
            "median_unpaced_ratio": median / 500.0, "p99_unpaced_ratio": p99 / 1000.0,
            "update_wall": update, "update_cpu": update, "catch_up_wall": catch_up,
            "catch_up_cpu": catch_up, "catch_up_samples": 2.0, "catch_ups": 20,
            "update_parts": {name: {"median_ns": 1.5e5, "max_ns": 1.25e6}
                             for name in ("whole", "samples", "solve", "physical mode",
                                          "viable set", "rest")},
            "update_wall_max_ns": update_ms * 1e6, "updates": 3, "latency": 8,
            "late_steps": late, "skipped": 0, "landed": 3, "landing_periods_max": 8 + late,
            "scenario": {"plain_s": 1.0, "adapt_s": ratio, "ratio": ratio}}


def test_adaptive_block_states_each_target_per_environment():
    """The adaptive block has both environments' figures and each target met or missed."""
    from benchmarks.adaptive import TARGETS
    from benchmarks.report import ADAPTIVE_BEGIN, ADAPTIVE_END, adaptive_block, format_adaptive

    report = {"machine": {"loadavg_start": [1.5, 1.0, 1.0], "cpu_count": 2},
              "targets": TARGETS,
              "environments": {"default": _adaptive_case(9000.0, 30000.0, 2.0, 0, 1.5),
                               "OPENBLAS_NUM_THREADS=1": _adaptive_case(20000.0, 60000.0, 4.0,
                                                                        3, 3.0)}}
    block = adaptive_block(report)
    assert block.startswith(ADAPTIVE_BEGIN) and block.endswith(ADAPTIVE_END)
    assert "load average 1.50" in block and "2 CPUs" in block
    rows = [line for line in block.splitlines() if line.startswith("| default |")]
    assert len(rows) == 6 + 1 + 7  # six figures, the parts of an update, seven targets
    assert "| default | its floor, RNEA + CRBA, in the same paced loop | 2.00 | 4.00 |" in block
    assert "| default | the floor back to back (one call after another) | 0.50 | 1.00 |" in block
    assert "(2 samples), wall | 200.00 | | 400.00 |" in block
    assert "| default | 150 [1250] | 150 [1250] | 150 [1250] | 150 [1250] | 150 [1250] | " \
        "150 [1250] |" in block
    assert "| default | median ≤ 7× the floor's median (the floor in the same paced loop) | " \
        "4.5× (18.0× the back-to-back floor) | met |" in block
    assert "| default | step + read-back median ≤ 15 µs | 9.00 µs | met |" in block
    assert ("| OPENBLAS_NUM_THREADS=1 | step + read-back median ≤ 15 µs | 20.00 µs | "
            "**missed** |") in block
    assert "| OPENBLAS_NUM_THREADS=1 | the model lands within 10 periods | 8 periods, 3 late " \
        "steps | **missed** |" in block
    assert "| default | 8-s Panda scenario with --adapt ≤ 2.5× without | 1.50 s / 1.00 s = " \
        "1.50× | met |" in block
    assert format_adaptive(report).count("MISSED") == 6
