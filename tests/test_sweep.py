"""Sweeps: the file format, the expansion, the table, and real Dask clusters.

The cluster tests run one small sweep three ways: on the default local cluster, through
``--scheduler`` on a real ``dask scheduler`` and ``dask worker`` started here, and
killed mid-way then resumed; the three tables must be identical (but for wall times).
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from tsctl.cli import main
from tsctl.exceptions import ConfigError, MissingExtra
from tsctl.sweep import expand, load_sweep, parse_sweep, read_rows, run_sweep
from tsctl.sweep.table import Table, cell, columns

SMALL = """
name = "small"
seed = 11
[set]
"run.duration" = 1.5
"run.metrics_window" = 0.0
[axes]
"model_error.mass_scale" = [0.0, 0.8, 1.6, 2.0]
[random]
n = 2
"model_error.payload_mass" = { uniform = [0.0, 0.4] }
"""
"""16 runs of the paper arm: 4 masses (0 is invalid) x 2 samples x 2 controllers."""

BIN = Path(sys.executable).parent
BOUND = 120.0  # [s] bound on each subprocess of the cluster tests


def write(tmp_path: Path, text: str, name: str = "sweep.toml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def comparable(path: Path) -> list[dict[str, str]]:
    """The rows of a table without wall times (the only column that may differ) and files."""
    return [{k: v for k, v in row.items() if k not in ("wall_s", "npz")}
            for row in read_rows(path)]


def differences(a: Path, b: Path) -> list[str]:
    """Run and column of every cell where two tables differ (wall times aside)."""
    rows_a, rows_b = comparable(a), comparable(b)
    if len(rows_a) != len(rows_b):
        return [f"{len(rows_a)} rows against {len(rows_b)}"]
    return [f"run {x['run']} {k}: {x[k]} != {y.get(k)}"
            for x, y in zip(rows_a, rows_b, strict=True) for k in x if x[k] != y.get(k)]


BAD = [
    ('[axes]\n"model_error.mas_scale" = [1.0]', "model_error.mas_scale"),
    ('[axes]\n"plant.mass" = [1.0]', "plant.mass"),
    ('[axes]\n"gains.kp" = []', '"gains.kp": the axis is empty'),
    ('[zip]\n"gains.kp" = [1.0, 2.0]\n"gains.kv" = [1.0]', '"gains.kv" has 1 values'),
    ('[random]\nn = 3\n"gains.kp" = { uniform = [2.0, 1.0] }', '"gains.kp": uniform'),
    ('[random]\nn = 3\n"gains.kp" = { normal = [70.0, 0.0] }', '"gains.kp": normal'),
    ('[random]\nn = 3\n"gains.kp" = { log_uniform = [0.0, 1.0] }', '"gains.kp": log_uniform'),
    ('[random]\nn = 3\n"gains.kp" = { gauss = [1.0, 2.0] }', "unknown distribution 'gauss'"),
    ('[random]\n"gains.kp" = { uniform = [1.0, 2.0] }', "[random] needs n"),
    ('speed = 3', "unknown key 'speed'"),
    ('[axes]\ncontroller = ["clasical"]', "unknown controller 'clasical'"),
    ('[axes]\n"gains.kp" = { start = 1.0, stop = 0.0, step = 0.5 }', '"gains.kp": step'),
    ('[set]\n"gains.kp" = 1.0\n[axes]\n"gains.kp" = [1.0]', '"gains.kp" is also in [set]'),
    ('[axes]\n"gains.kp" = [50.0, nan]', '[axes] "gains.kp": nan is not a finite number'),
    ('[set]\n"gains.kp" = [50.0, inf]', '[set] "gains.kp": inf is not a finite number'),
    ('[zip]\n"gains.kp" = [50.0, 60.0]\n"gains.kv" = [3.0, -inf]', '"gains.kv": -inf'),
]


@pytest.mark.parametrize("text, key", BAD, ids=[k for _, k in BAD])
def test_bad_sweep_files_give_one_line_errors_naming_the_key(tmp_path, capsys, text, key):
    """Each bad sweep file is a usage error (exit 2) in one line that names the key."""
    code = main(["sweep", str(write(tmp_path, text)), "--dry-run"])
    err = capsys.readouterr().err.strip()
    assert code == 2 and key in err and len(err.splitlines()) == 1, err


def test_product_zip_and_random_expansion():
    """Grid axes cross as a product (last fastest), zip rows together, samples are seeded."""
    data = {"seed": 5, "axes": {"gains.kp": [50.0, 70.0], "controller": ["classical"]},
            "zip": {"gains.kpc": [5.0, 10.0], "gains.kr": [2.5, 5.0]},
            "random": {"n": 3, "model_error.payload_mass": {"log_uniform": [0.01, 1.0]},
                       "model_error.friction_scale": {"normal": [1.0, 0.1]}}}
    runs = expand(parse_sweep(data))
    assert len(runs) == 2 * 2 * 3 and len({r.run_id for r in runs}) == len(runs)
    assert [r.index for r in runs] == list(range(len(runs)))
    assert [dict(r.values)["gains.kp"] for r in runs[::6]] == [50.0, 70.0]
    assert [(dict(r.values)["gains.kpc"], dict(r.values)["gains.kr"]) for r in runs[:6:3]] \
        == [(5.0, 2.5), (10.0, 5.0)]
    payload = [dict(r.values)["model_error.payload_mass"] for r in runs[:3]]
    assert all(0.01 <= p <= 1.0 for p in payload) and len(set(payload)) == 3
    again = expand(parse_sweep(data))
    assert [r.run_id for r in again] == [r.run_id for r in runs]  # a pure function
    other = expand(parse_sweep({**data, "seed": 6}))
    assert dict(other[0].values) != dict(runs[0].values)
    assert runs[0].scenario["gains"]["kp"] == 50.0 and runs[0].scenario["run"][
        "controllers"] == ["classical"]


def test_controller_axis_takes_the_registry_and_aliases():
    """A controller axis accepts every registered name; 'all' expands to the registry."""
    from tsctl.scenario import controller_names

    runs = expand(parse_sweep({"axes": {"controller": ["all"]}}))
    assert [r.controller for r in runs] == controller_names()
    base = expand(parse_sweep({}))  # no axis: the base scenario's controllers
    assert [r.controller for r in base] == ["classical", "time-scaling"]
    fixed = expand(parse_sweep({"set": {"controller": "all"}}))  # [set] takes aliases too
    assert [r.controller for r in fixed] == controller_names()


def test_a_robot_or_path_kind_axis_builds_each_run_as_tsctl_run_does():
    """A run of a sweep over robots or path kinds is the scenario of ``tsctl run --robot``.

    The base's path joints, centre and radius belong to its robot (the paper's arm's
    joint1, joint2): before, a sweep over robot.spec kept them, so the UR5's runs failed
    ('joint1' is not a movable joint) and a robot with a joint1 ran the paper's circle.
    """
    from tsctl.scenario import Scenario, apply_overrides, from_dict

    runs = expand(parse_sweep({"axes": {"robot.spec": ["ur5", "z1"],
                                        "path.kind": ["circle", "point-to-point"]},
                               "set": {"controller": "time-scaling"}}))
    assert len(runs) == 4
    for run in runs:
        chosen = dict(run.values)
        built = from_dict(run.scenario)
        expected = apply_overrides(Scenario.paper(), {**chosen,
                                                      "run.controllers": ["time-scaling"]})
        assert built == expected, chosen
        assert built.path.joints is None and built.robot.joints is None, chosen


def test_ranges_include_both_ends():
    """{start, stop, num} is a linspace; {start, stop, step} stops at stop."""
    spec = parse_sweep({"axes": {"model_error.mass_scale": {"start": 0.5, "stop": 2.0,
                                                            "num": 7},
                                 "gains.kp": {"start": 10, "stop": 30, "step": 10}}})
    axes = dict(spec.axes)
    assert axes["model_error.mass_scale"] == (0.5, 0.75, 1.0, 1.25, 1.5, 1.75, 2.0)
    assert axes["gains.kp"] == (10.0, 20.0, 30.0)


def test_table_keeps_complete_rows_only(tmp_path):
    """A partial last line (a writer killed mid-write) is dropped; cells round-trip."""
    path = tmp_path / "runs.csv"
    names = columns(["gains.kp"], ["rms_error", "window"])
    table = Table(path, names)
    table.append({"run": 0, "run_id": "a", "gains.kp": 0.1, "rms_error": 1 / 3,
                  "window": [0.0, 1.0], "success": True})
    with open(path, "a") as stream:
        stream.write("1,b,0")
    Table(path, names)
    rows = read_rows(path)
    assert len(rows) == 1 and float(rows[0]["rms_error"]) == 1 / 3
    assert rows[0]["window"] == "[0.0, 1.0]" and rows[0]["success"] == "true"
    assert cell(None) == "" and cell(np.float64(0.1)) == "0.1"


def test_missing_dask_names_the_extra(tmp_path, monkeypatch):
    """Without dask.distributed a sweep stops with a one-line error naming the extra."""
    monkeypatch.setitem(sys.modules, "dask.distributed", None)
    spec = parse_sweep({"set": {"run.duration": 0.01}})
    with pytest.raises(MissingExtra, match=r"tsctl\[sweep\]"):
        run_sweep(spec, tmp_path / "out", figures=False)


@pytest.fixture(scope="module")
def local(tmp_path_factory):
    """The small sweep on the default local cluster (one worker process per core)."""
    folder = tmp_path_factory.mktemp("local")
    sweep = write(folder, SMALL)
    summary = run_sweep(sweep, folder / "out", figures=True, save_runs=True)
    return folder / "out", summary


@pytest.mark.slow
def test_local_cluster_sweep_writes_table_summary_and_figures(local):
    """Every run is a row; the invalid mass is a row with its reason; views are written."""
    out, summary = local
    rows = read_rows(out / "runs.csv")
    assert [int(r["run"]) for r in rows] == list(range(16))
    invalid = [r for r in rows if r["model_error.mass_scale"] == "0.0"]
    assert {r["status"] for r in invalid} == {"invalid"}
    assert all("mass_scale" in r["reason"] for r in invalid)
    ok = [r for r in rows if r["status"] == "ok"]
    assert len(ok) == 12 and all(float(r["rms_error"]) > 0 for r in ok)
    assert summary["status"] == {"invalid": 4, "ok": 12} and summary["ran"] == 16
    assert summary["workers"] == os.cpu_count() or summary["workers"] >= 1
    assert {"metrics_vs_model_error_mass_scale.png", "success_map.png",
            "random_model_error_payload_mass.png"} <= {p.name for p in
                                                       (out / "figures").iterdir()}
    assert (out / "summary.json").is_file()
    saved = sorted(p.name for p in (out / "runs").glob("*.npz"))  # --save-runs: each ok run
    assert saved == sorted(f"{r['run_id']}.npz" for r in ok) == sorted(r["npz"] for r in ok)


@pytest.fixture
def cluster(tmp_path):
    """A real `dask scheduler` and one `dask worker` on 127.0.0.1; killed at the end."""
    file = tmp_path / "scheduler.json"
    quiet = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL}
    scheduler = subprocess.Popen([str(BIN / "dask"), "scheduler", "--host", "127.0.0.1",
                                  "--port", "0", "--no-dashboard", "--scheduler-file",
                                  str(file)], **quiet)
    worker = None
    try:
        deadline = time.monotonic() + BOUND
        while not file.exists() and time.monotonic() < deadline:
            time.sleep(0.1)
        assert file.exists(), "the scheduler did not start"
        worker = subprocess.Popen([str(BIN / "dask"), "worker", "--scheduler-file",
                                   str(file), "--nworkers", "1", "--nthreads", "1",
                                   "--no-dashboard"], **quiet)
        import json

        from dask.distributed import Client

        address = json.loads(file.read_text())["address"]
        with Client(address, timeout="30s") as client:
            client.wait_for_workers(1, timeout=BOUND)
        yield address
    finally:
        for process in (worker, scheduler):
            if process is not None:
                process.terminate()
                try:
                    process.wait(timeout=20)
                except subprocess.TimeoutExpired:
                    process.kill()


@pytest.mark.slow
def test_sweep_through_scheduler_equals_the_local_cluster(local, cluster, tmp_path, capsys):
    """`tsctl sweep --scheduler` on a real dask scheduler + worker gives the same table."""
    sweep = write(tmp_path, SMALL)
    code = main(["sweep", str(sweep), "--out", str(tmp_path / "out"), "--scheduler", cluster,
                 "--no-figures"])
    assert code == 0, capsys.readouterr().err
    assert not differences(tmp_path / "out" / "runs.csv", local[0] / "runs.csv")


@pytest.mark.slow
def test_resume_after_kill_completes_without_repeats(local, tmp_path):
    """A sweep killed mid-way keeps its rows; --resume runs only the rest, loses none."""
    sweep, out = write(tmp_path, SMALL), tmp_path / "out"
    command = [sys.executable, "-m", "tsctl", "sweep", str(sweep), "--out", str(out),
               "--workers", "1", "--no-figures", "--quiet"]
    process = subprocess.Popen(command, start_new_session=True, stderr=subprocess.PIPE,
                               text=True)
    table, deadline = out / "runs.csv", time.monotonic() + BOUND
    try:
        while time.monotonic() < deadline and process.poll() is None:
            if table.exists() and len(read_rows(table)) >= 3:
                break
            time.sleep(0.02)
        process.send_signal(signal.SIGTERM)
        code = process.wait(timeout=BOUND)
        message = process.stderr.read() if process.stderr else ""
    finally:
        if process.poll() is None:
            os.killpg(process.pid, signal.SIGKILL)
    before = {r["run_id"]: r for r in read_rows(table)}
    assert code == 143 and "--resume" in message, message  # SIGTERM: 143, as for tsctl run
    assert 3 <= len(before) < 16, f"killed after {len(before)} of 16 runs"
    summary = run_sweep(sweep, out, resume=True, workers=1, figures=False)
    after = read_rows(table)
    assert summary["skipped"] == len(before) and summary["ran"] == 16 - len(before)
    assert len(after) == 16 and len({r["run_id"] for r in after}) == 16
    for row in after:  # rows written before the kill are kept as they were
        if row["run_id"] in before:
            assert row == before[row["run_id"]]
    assert not differences(table, local[0] / "runs.csv")


def test_resume_refuses_a_table_of_another_sweep(tmp_path):
    """--resume on a table whose runs this sweep does not define is a one-line error."""
    out = tmp_path / "out"
    out.mkdir()
    names = columns([], [])
    Table(out / "runs.csv", names).append({"run": 0, "run_id": "ffff"})
    spec = load_sweep(write(tmp_path, '[set]\n"run.duration" = 0.01'))
    with pytest.raises(ConfigError, match="does not define"):
        run_sweep(spec, out, resume=True, figures=False)


@pytest.mark.parametrize("axes", [{"gains.kp": [50.0, 70.0], "gains.kv": [3.0, 4.0]},
                                  {"gains.kp": [50.0, 70.0]}])
def test_figures_from_a_table(tmp_path, axes):
    """The views of a table over two grid axes (cells), or one (axis x controller)."""
    from tsctl.sweep.figures import sweep_figures

    spec = parse_sweep({"axes": axes})
    table = Table(tmp_path / "runs.csv", columns(spec.axis_keys, ["rms_error"]))
    for run in expand(spec):
        ok = run.index % 3 != 0
        table.append({"run": run.index, "run_id": run.run_id, "controller": run.controller,
                      **dict(run.values), "status": "ok" if ok else "diverged",
                      "success": ok, "saturated_steps": run.index,
                      "rms_error": 0.01 * run.index})
    paths = sweep_figures(spec, tmp_path / "runs.csv", tmp_path / "figures")
    names = {p.name for p in paths}
    assert "success_map.png" in names and "metrics_vs_gains_kp.png" in names
    assert all(p.stat().st_size > 1000 for p in paths)


def test_success_rule_with_speed_and_final_error():
    """[success] velocity_ratio and final_error narrow success, each by its own metric."""
    from types import SimpleNamespace

    from tsctl.sweep.spec import Success
    from tsctl.sweep.task import outcome

    def fake(rms: float, ratio: float, final: float):
        metrics = SimpleNamespace(to_dict=lambda: {"rms_error": rms, "max_velocity_ratio": ratio,
                                                   "final_error": final})
        return SimpleNamespace(metrics=lambda window: metrics, t=np.arange(3) * 1e-3,
                               saturated=np.zeros((3, 2), dtype=bool))

    rule = Success(startup=0.0, rms=0.01, velocity_ratio=1.02, final_error=0.005)
    assert outcome(fake(0.005, 1.0, 0.001), None, rule)["success"]
    assert not outcome(fake(0.005, 1.03, 0.001), None, rule)["success"]
    assert not outcome(fake(0.005, 1.0, 0.006), None, rule)["success"]
    assert not outcome(fake(0.02, 1.0, 0.001), None, rule)["success"]
    assert outcome(fake(0.005, 1.5, 0.5), None, Success(startup=0.0, rms=0.01))["success"]
    spec = parse_sweep({"success": {"velocity_ratio": 1.02, "final_error": 0.005}})
    assert (spec.success.velocity_ratio, spec.success.final_error) == (1.02, 0.005)
    for key in ("velocity_ratio", "final_error"):
        with pytest.raises(ConfigError, match=f"success.{key}"):
            parse_sweep({"success": {key: 0.0}})


def test_a_zipped_controller_axis_keeps_its_repeats():
    """[zip] controller may name a controller twice, each paired with its own values."""
    spec = parse_sweep({"zip": {"controller": ["lookahead", "time-scaling", "time-scaling"],
                                "run.adapt": [True, True, False]}})
    runs = expand(spec)
    assert [(r.controller, dict(r.values)["run.adapt"]) for r in runs] == [
        ("lookahead", True), ("time-scaling", True), ("time-scaling", False)]
    with pytest.raises(ConfigError, match="stands for several controllers"):
        parse_sweep({"zip": {"controller": ["both", "lookahead"], "run.adapt": [True, False]}})


def test_a_sweep_never_drives_a_robot(tmp_path: Path) -> None:
    """[hardware] keys are refused in a sweep; a robot run's scenario.toml is simulated."""
    with pytest.raises(ConfigError, match="a sweep simulates its runs"):
        parse_sweep({"axes": {"hardware.host": ["127.0.0.1"]}})
    from tsctl.scenario import Scenario, apply_overrides
    from tsctl.sweep.expand import base_scenario

    robot_run = apply_overrides(Scenario.paper(), {"hardware.host": "127.0.0.1"})
    file = tmp_path / "scenario.toml"
    file.write_text(robot_run.to_toml())
    spec = parse_sweep({"scenario": str(file), "axes": {"gains.kp": [50.0, 70.0]}})
    assert base_scenario(spec).hardware.host is None
    assert all("hardware" not in run.scenario for run in expand(spec))


# ---- the sweep folder: what it is, who owns it, who writes it -------------------------

TINY = """
name = "tiny"
[set]
"run.duration" = 0.05
"run.metrics_window" = 0.0
controller = "classical"
[axes]
"gains.kp" = [60.0, 70.0]
"""
"""Two 50-ms runs of the classical controller: a whole sweep folder in a few seconds."""


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    """A finished sweep folder of TINY, written with --save-runs (copy it before changing)."""
    folder = tmp_path_factory.mktemp("tiny")
    sweep = write(folder, TINY)
    run_sweep(sweep, folder / "out", workers=1, save_runs=True, figures=False)
    return sweep, folder / "out"


def copy_of(tiny, tmp_path: Path) -> tuple[Path, Path]:
    """The tiny sweep file and a copy of its finished folder, in ``tmp_path``."""
    import shutil

    sweep, out = tiny
    shutil.copytree(out, tmp_path / "out")
    return write(tmp_path, sweep.read_text()), tmp_path / "out"


def snapshot(folder: Path) -> dict[str, bytes]:
    """Every file below ``folder`` and its bytes."""
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*"))
            if p.is_file()}


def test_a_sweep_folder_says_what_it_is_and_which_sweep_owns_it(tiny):
    """OUT/tsctl-folder.json names the kind, the sweep, its runs and its [success]."""
    import json

    marker = json.loads((tiny[1] / "tsctl-folder.json").read_text())
    assert marker["kind"] == "sweep" and marker["name"] == "tiny" and marker["runs"] == 2
    assert (marker["success"]["startup"], marker["success"]["rms"]) == (1.0, 0.05)
    assert len(marker["identity"]) >= 12


def test_run_force_never_deletes_a_sweep_folder(tiny, tmp_path, capsys):
    """`tsctl run --out SWEEP --force` is a usage error that names the folder's kind."""
    _, out = copy_of(tiny, tmp_path)
    before = snapshot(out)
    code = main(["run", "--duration", "0.05", "--no-figures", "--out", str(out), "--force"])
    err = capsys.readouterr().err.strip()
    assert code == 2 and "sweep folder" in err and len(err.splitlines()) == 1, err
    assert snapshot(out) == before


def test_sweep_never_writes_into_a_run_folder(tmp_path, capsys):
    """`tsctl sweep --out RUN_DIR` (a results folder of tsctl run) is refused; nothing changes."""
    run_dir = tmp_path / "run"
    assert main(["run", "--duration", "0.05", "--no-figures", "--out", str(run_dir),
                 "-q"]) == 0
    before = snapshot(run_dir)
    for extra in ([], ["--resume"]):
        code = main(["sweep", str(write(tmp_path, TINY)), "--out", str(run_dir),
                     "--no-figures", *extra])
        err = capsys.readouterr().err.strip()
        assert code == 2 and "results folder of tsctl run" in err, err
        assert len(err.splitlines()) == 1
    assert snapshot(run_dir) == before


def test_sweep_never_writes_into_a_foreign_folder(tmp_path, capsys):
    """A non-empty folder tsctl did not write is not a sweep folder: refused, kept."""
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "notes.txt").write_text("mine")
    code = main(["sweep", str(write(tmp_path, TINY)), "--out", str(mine), "--no-figures"])
    err = capsys.readouterr().err.strip()
    assert code == 2 and "not a sweep folder" in err and len(err.splitlines()) == 1, err
    assert sorted(p.name for p in mine.iterdir()) == ["notes.txt"]


def test_resume_refuses_a_changed_success_criterion(tiny, tmp_path):
    """--resume with another [success] would mix two criteria in one table: refused."""
    sweep, out = copy_of(tiny, tmp_path)
    before = snapshot(out)
    for change in ("rms = 0.2", "startup = 0.5", "final_error = 0.01"):
        sweep.write_text(TINY + f"[success]\n{change}\n")
        with pytest.raises(ConfigError, match=r"\[success\]") as caught:
            run_sweep(sweep, out, resume=True, workers=1, figures=False)
        assert "\n" not in str(caught.value) and change.split()[0] in str(caught.value)
    assert snapshot(out) == before


def test_resume_refuses_a_sweep_whose_runs_changed(tiny, tmp_path):
    """--resume after an axis gained a value (run indices shift): refused, not mixed."""
    sweep, out = copy_of(tiny, tmp_path)
    sweep.write_text(TINY.replace("[60.0, 70.0]", "[50.0, 60.0, 70.0]"))
    with pytest.raises(ConfigError, match="another sweep"):
        run_sweep(sweep, out, resume=True, workers=1, figures=False)


def test_resume_reruns_the_runs_whose_npz_a_kill_left_without_a_row(tiny, tmp_path):
    """Killed after a run's .npz was written but before its row: --resume reruns it, ok."""
    sweep, out = copy_of(tiny, tmp_path)
    table = out / "runs.csv"
    lines = table.read_text().splitlines(keepends=True)
    table.write_text("".join(lines[:-1]))  # the last run's row never made it to disk
    lost = read_rows(tiny[1] / "runs.csv")[-1]
    assert (out / "runs" / f"{lost['run_id']}.npz").is_file()
    summary = run_sweep(sweep, out, resume=True, workers=1, save_runs=True, figures=False)
    rows = read_rows(table)
    assert summary["ran"] == 1 and [r["status"] for r in rows] == ["ok", "ok"], rows
    assert rows[-1]["run_id"] == lost["run_id"] and rows[-1]["npz"] == lost["npz"]


def test_resume_refuses_a_foreign_csv_as_its_table(tmp_path, capsys):
    """A runs.csv that tsctl did not write: one usage-error line, no 'bug in tsctl'."""
    out = tmp_path / "out"
    out.mkdir()
    (out / "runs.csv").write_text("a,b\n1,2\n")
    code = main(["sweep", str(write(tmp_path, TINY)), "--out", str(out), "--resume",
                 "--no-figures"])
    err = capsys.readouterr().err.strip()
    assert code == 2 and "runs.csv" in err and "bug" not in err, err
    assert len(err.splitlines()) == 1
    assert (out / "runs.csv").read_text() == "a,b\n1,2\n"


@pytest.mark.slow
def test_two_writers_never_share_a_sweep_folder(tmp_path):
    """While a sweep writes OUT, a second sweep (even --resume) and a run into OUT are refused."""
    sweep = write(tmp_path, TINY.replace("0.05", "4.0"))
    out = tmp_path / "out"
    process = subprocess.Popen([sys.executable, "-m", "tsctl", "sweep", str(sweep), "--out",
                                str(out), "--workers", "1", "--no-figures", "--quiet"],
                               start_new_session=True, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + BOUND
        while not (out / "runs.csv").exists() and time.monotonic() < deadline:
            assert process.poll() is None, process.stderr.read() if process.stderr else ""
            time.sleep(0.05)
        with pytest.raises(ConfigError, match="being written by another tsctl process"):
            run_sweep(sweep, out, resume=True, workers=1, figures=False)
        with pytest.raises(ConfigError, match="being written by another tsctl process"):
            run_sweep(sweep, out, workers=1, figures=False)
        assert process.wait(timeout=BOUND) == 0
    finally:
        if process.poll() is None:
            os.killpg(process.pid, signal.SIGKILL)
    rows = read_rows(out / "runs.csv")
    assert [int(r["run"]) for r in rows] == [0, 1]  # each run once


def test_a_stale_lock_of_a_dead_writer_is_taken_over(tmp_path):
    """A lock file left by a killed writer (its process gone) does not block the folder."""
    sweep, out = write(tmp_path, TINY), tmp_path / "out"
    (tmp_path / ".out.lock").write_text("pid 999999999 on this host\n")
    summary = run_sweep(sweep, out, workers=1, figures=False)
    assert summary["runs"] == 2 and not (tmp_path / ".out.lock").exists()


def test_one_exit_code_per_signal_whether_or_not_the_cluster_is_up(tmp_path, monkeypatch,
                                                                    capsys):
    """SIGTERM is 143 and Ctrl-C 130, before the cluster is up as while it runs."""
    import tsctl.sweep as sweep_package
    from tsctl.exceptions import SweepInterrupted, Terminated
    from tsctl.sweep.execute import _sigterm_as_interrupt

    with pytest.raises(Terminated), _sigterm_as_interrupt():  # while the cluster runs
        os.kill(os.getpid(), signal.SIGTERM)
        time.sleep(5)
    file = str(write(tmp_path, TINY))
    for raised, code in ((SweepInterrupted(1, 2, "t", terminated=True), 143),
                         (SweepInterrupted(1, 2, "t"), 130), (Terminated(), 143),
                         (KeyboardInterrupt(), 130)):
        def stop(*args, error=raised, **kwargs):
            raise error

        monkeypatch.setattr(sweep_package, "run_sweep", stop)
        assert main(["sweep", file, "--out", str(tmp_path / "o")]) == code, raised
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith("tsctl: "), err


# ---- sweeps of absurd size, and addresses that are not a Dask scheduler -------------------

HUGE = [
    ('[axes]\n"gains.kp" = { start = 1.0, stop = 2.0, num = 50000 }\n'
     '"gains.kv" = { start = 1.0, stop = 2.0, num = 50000 }', "2.5e+09 runs"),
    ('[random]\nn = 1000000000\n"gains.kp" = { uniform = [50.0, 70.0] }', "[random] n"),
    ('[axes]\n"gains.kp" = { start = 0.0, stop = 1e12, step = 1.0 }', '"gains.kp"'),
    ('[axes]\n"gains.kp" = { start = 1.0, stop = 2.0, num = 1000000000000 }', '"gains.kp"'),
    ('[axes]\n"gains.kp" = { start = 1.0, stop = 2.0, step = 1e-300 }', '"gains.kp"'),
]


def bounded_tsctl(cwd: Path, *argv: str, seconds: float = 60.0) -> tuple[int, str, float]:
    """Exit code, stderr and wall time of ``tsctl argv`` in a subprocess of bounded memory.

    4 GiB of address space: a sweep that tries to hold billions of runs fails instead of
    taking the machine; ``seconds`` bounds a hang (the test then fails on the timeout).
    """
    import resource

    def limit() -> None:
        resource.setrlimit(resource.RLIMIT_AS, (4 * 2**30, 4 * 2**30))

    start = time.monotonic()
    done = subprocess.run([sys.executable, "-m", "tsctl", *argv], capture_output=True,
                          text=True, timeout=seconds, cwd=cwd, preexec_fn=limit)
    return done.returncode, done.stderr, time.monotonic() - start


@pytest.mark.parametrize("text, needle", HUGE, ids=["grid", "random", "range-step",
                                                    "range-num", "tiny-step"])
def test_absurd_sweep_sizes_are_refused_at_once(tmp_path, text, needle):
    """A sweep of billions of runs: --dry-run and a run refuse it in one line, at once."""
    file = str(write(tmp_path, text))
    for extra in (["--dry-run"], ["--no-figures"]):
        code, err, wall = bounded_tsctl(tmp_path, "sweep", file, "--out", "o", *extra)
        lines = err.strip().splitlines()
        assert code == 2 and len(lines) == 1 and needle in lines[0], err
        assert "bug" not in err and wall < 30.0, wall
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("workers", ["0", "-1", "100000"])
def test_workers_out_of_bounds_are_refused(tmp_path, workers):
    """--workers below 1, or far more processes than this machine holds: a usage error."""
    code, err, _ = bounded_tsctl(tmp_path, "sweep", str(write(tmp_path, TINY)), "--out", "o",
                                 "--workers", workers, "--no-figures")
    lines = err.strip().splitlines()
    assert code == 2 and len(lines) == 1 and "--workers" in lines[0], err
    assert not (tmp_path / "o").exists()


def _server(kind: str):  # type: ignore[no-untyped-def]
    """A TCP server on 127.0.0.1 that is no Dask scheduler: silent, HTTP, or garbage."""
    import socket
    import threading
    from http.server import BaseHTTPRequestHandler, HTTPServer

    if kind == "http":
        class Hello(BaseHTTPRequestHandler):
            def do_GET(self) -> None:  # noqa: N802
                self.send_response(200)
                self.end_headers()

            def log_message(self, *args) -> None:  # type: ignore[no-untyped-def]
                pass

        http = HTTPServer(("127.0.0.1", 0), Hello)
        threading.Thread(target=http.serve_forever, daemon=True).start()
        return http.server_address[1], http.shutdown
    listener = socket.socket()
    listener.bind(("127.0.0.1", 0))
    listener.listen()
    kept = []

    def serve() -> None:
        while True:
            try:
                conn, _ = listener.accept()
            except OSError:
                return
            kept.append(conn)
            if kind == "garbage":
                conn.sendall(b"HTTP/1.1 400 Bad Request\r\n\r\n" * 10)

    threading.Thread(target=serve, daemon=True).start()
    return listener.getsockname()[1], listener.close


@pytest.mark.parametrize("kind", ["silent", "http", "garbage"])
def test_a_scheduler_address_that_is_no_scheduler_is_one_line(tmp_path, kind):
    """--scheduler at a server that answers but is no Dask scheduler: one line, bounded."""
    port, stop = _server(kind)
    try:
        code, err, _ = bounded_tsctl(tmp_path, "sweep", str(write(tmp_path, TINY)), "--out",
                                     "o", "--scheduler", f"tcp://127.0.0.1:{port}",
                                     "--no-figures", seconds=BOUND)
    finally:
        stop()
    lines = err.strip().splitlines()
    assert code == 1 and len(lines) == 1 and "not a Dask scheduler" in err, err
    assert "bug" not in err


@pytest.mark.slow
def test_a_scheduler_without_workers_is_one_line(tmp_path, monkeypatch):
    """A real scheduler that has no worker: the sweep says so after a bounded wait."""
    import importlib

    from tsctl.exceptions import TsctlError

    execute_module = importlib.import_module("tsctl.sweep.execute")  # not the function

    file = tmp_path / "scheduler.json"
    scheduler = subprocess.Popen([str(BIN / "dask"), "scheduler", "--host", "127.0.0.1",
                                  "--port", "0", "--no-dashboard", "--scheduler-file",
                                  str(file)], stdout=subprocess.DEVNULL,
                                 stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + BOUND
        while not file.exists() and time.monotonic() < deadline:
            time.sleep(0.1)
        import json

        address = json.loads(file.read_text())["address"]
        monkeypatch.setattr(execute_module, "WORKER_TIMEOUT", 2.0)
        with pytest.raises(TsctlError, match="no worker"):
            run_sweep(write(tmp_path, TINY), tmp_path / "o", scheduler=address,
                      figures=False)
    finally:
        scheduler.terminate()
        scheduler.wait(timeout=20)


@pytest.mark.parametrize("key", ["gains.kp", "model_error.mass_scale", "run.duration",
                                 "sensing.noise", "controller"])
def test_seed_key_must_name_a_seed(tmp_path, capsys, key):
    """Class: seed_key at a gain, a mass or any key that is no seed: one usage-error line."""
    code = main(["sweep", str(write(tmp_path, f'seed_key = "{key}"\n')), "--dry-run"])
    err = capsys.readouterr().err.strip()
    assert code == 2 and "seed_key" in err and "sensing.seed" in err, err
    assert len(err.splitlines()) == 1
    spec = parse_sweep({"seed_key": "sensing.seed", "axes": {"gains.kp": [60.0, 70.0]}})
    assert [r.scenario["sensing"]["seed"] for r in expand(spec)][::2] == [
        r.seed for r in expand(spec)][::2]


@pytest.mark.parametrize("name", ["../../x", "a/b", "/tmp/x", "..", ".hidden", "a\\\\b",
                                  "x\\u0000y", ""])
def test_a_sweep_name_never_leaves_runs(tmp_path, capsys, monkeypatch, name):
    """Class: a sweep name that would write outside runs/ (or hide its folder) is refused."""
    (tmp_path / "cwd").mkdir()
    monkeypatch.chdir(tmp_path / "cwd")
    file = write(tmp_path, f'name = "{name}"\n' + TINY.split("\n", 2)[2])
    for extra in (["--dry-run"], ["--no-figures"]):
        code = main(["sweep", str(file), *extra])
        err = capsys.readouterr().err.strip()
        assert code == 2 and "name" in err and len(err.splitlines()) == 1, err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cwd", "sweep.toml"]
    assert list((tmp_path / "cwd").iterdir()) == []
    with pytest.raises(ConfigError, match="name"):
        parse_sweep({"name": name})


def test_a_sweep_file_stem_that_cannot_name_a_folder_asks_for_a_name(tmp_path, capsys):
    """The default name is the file's stem; one that cannot name a folder says to set name."""
    code = main(["sweep", str(write(tmp_path, TINY.split("\n", 2)[2], ".x.toml")),
                 "--dry-run"])
    err = capsys.readouterr().err.strip()
    assert code == 2 and "name =" in err and len(err.splitlines()) == 1, err


def test_a_folder_given_as_the_sweep_file_says_what_to_give(tiny, tmp_path, capsys):
    """`tsctl sweep DIR`: DIR is a folder; for a sweep folder, the command that resumes it."""
    empty = tmp_path / "empty"
    empty.mkdir()
    code = main(["sweep", str(empty), "--dry-run"])
    err = capsys.readouterr().err.strip()
    assert code == 2 and "is a folder" in err and "SWEEP.toml" in err, err
    code = main(["sweep", str(tiny[1])])
    err = capsys.readouterr().err.strip()
    assert code == 2 and "is a folder" in err and len(err.splitlines()) == 1, err
    assert f"tsctl sweep {tiny[1] / 'sweep.toml'} --out {tiny[1]} --resume" in err, err
    scenario_dir = tmp_path / "scenario_dir"
    scenario_dir.mkdir()
    code = main(["sweep", str(write(tmp_path, f'scenario = "{scenario_dir}"\n')),
                 "--dry-run"])
    err = capsys.readouterr().err.strip()
    assert code == 2 and "is a folder" in err, err


def test_play_says_how_to_replay_a_run_of_a_sweep(tiny, capsys):
    """`tsctl play SWEEP_DIR`: one line naming a saved run's file to give instead."""
    code = main(["play", str(tiny[1])])
    err = capsys.readouterr().err.strip()
    saved = sorted((tiny[1] / "runs").glob("*.npz"))[0]
    assert code == 2 and len(err.splitlines()) == 1, err
    assert "sweep folder" in err and f"tsctl play {saved}" in err, err


def test_play_replays_one_saved_run_of_a_sweep(tiny, tmp_path, capsys):
    """`tsctl play SWEEP/runs/ID.npz --html F` writes that run's animation."""
    pytest.importorskip("meshcat")
    saved = sorted((tiny[1] / "runs").glob("*.npz"))[0]
    assert saved.with_name(f"{saved.stem}.scenario.toml").is_file()
    page = tmp_path / "run.html"
    code = main(["play", str(saved), "--html", str(page), "--no-page-check"])
    captured = capsys.readouterr()
    assert code == 0, captured.err
    assert page.is_file() and page.stat().st_size > 10_000
    assert "classical" in page.read_text(encoding="utf-8")


def test_every_identity_column_of_a_run_is_its_definition():
    """index, point, sample, controller, axis values and seed, as docs/sweeps.md defines them.

    Points are the grid (last axis fastest) x samples; each point runs once per
    controller; a run's seed is SeedSequence([seed, point]) (so it differs between grid
    points of one sample index), shared by the point's controllers, and is what
    seed_key receives; samples are default_rng(seed) draws, one column per axis.
    """
    spec = parse_sweep({"seed": 9, "seed_key": "sensing.seed",
                        "axes": {"gains.kp": [50.0, 70.0],
                                 "controller": ["classical", "time-scaling"]},
                        "random": {"n": 3,
                                   "model_error.payload_mass": {"uniform": [0.0, 0.4]}}})
    runs = expand(spec)
    drawn = np.random.default_rng(9).uniform(0.0, 0.4, 3)
    assert len(runs) == 2 * 3 * 2
    for k, run in enumerate(runs):
        point = k // 2
        assert (run.index, run.point, run.sample) == (k, point, point % 3), run
        assert run.controller == ("classical", "time-scaling")[k % 2]
        values = dict(run.values)
        assert values["gains.kp"] == (50.0, 70.0)[point // 3]
        assert values["model_error.payload_mass"] == drawn[run.sample]
        assert run.seed == int(np.random.SeedSequence([9, point]).generate_state(1)[0])
        assert run.scenario["sensing"]["seed"] == run.seed
        assert run.scenario["run"]["controllers"] == [run.controller]
    same_sample = [r.seed for r in runs if r.sample == 0 and r.controller == "classical"]
    assert len(set(same_sample)) == len(same_sample) == 2  # grid points differ


def test_a_row_records_its_run_and_its_outcome_by_definition():
    """A row's saturated_steps and success are what [success] defines.

    saturated_steps counts the steps with any joint saturated at t >= startup; success
    is status ok, none of those steps and an RMS error below rms.
    """
    from scenarios import hand_made_result

    from tsctl.sweep.spec import Success
    from tsctl.sweep.task import outcome

    result = hand_made_result(True)  # saturated at t = 0.2 (joint 0), 0.4 (both), 0.7
    assert outcome(result, None, Success(0.0, 10.0))["saturated_steps"] == 3
    assert outcome(result, None, Success(0.3, 10.0))["saturated_steps"] == 2
    assert outcome(result, None, Success(0.5, 10.0))["saturated_steps"] == 1
    late = outcome(result, 0.5, Success(0.8, 0.7))
    assert late["saturated_steps"] == 0 and late["status"] == "ok"
    assert late["rms_error"] == pytest.approx(np.sqrt(0.4)) and late["success"] is True
    assert outcome(result, 0.5, Success(0.8, 0.6))["success"] is False  # RMS above rms
    assert outcome(result, 0.5, Success(0.5, 0.7))["success"] is False  # a saturated step


@pytest.mark.slow
def test_a_scheduler_lost_mid_sweep_stops_it_and_keeps_the_finished_rows(tmp_path, cluster):
    """The scheduler going away is no run's fault: one line, exit 1, no `error` rows."""
    text = TINY.replace('"run.duration" = 0.05', '"run.duration" = 100.0').replace(
        '"gains.kp" = [60.0, 70.0]', '"gains.kp" = { start = 50.0, stop = 70.0, num = 40 }')
    sweep, out = write(tmp_path, text), tmp_path / "out"
    process = subprocess.Popen([sys.executable, "-m", "tsctl", "sweep", str(sweep), "--out",
                                str(out), "--scheduler", cluster, "--no-figures", "--quiet"],
                               start_new_session=True, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + BOUND
        while time.monotonic() < deadline and process.poll() is None:
            if (out / "runs.csv").exists() and len(read_rows(out / "runs.csv")) >= 1:
                break
            time.sleep(0.05)
        import json

        from dask.distributed import Client

        with Client(cluster, timeout="10s") as client:  # the scheduler goes away
            client.retire_workers()
            client.shutdown()
        code = process.wait(timeout=BOUND)
        err = process.stderr.read() if process.stderr else ""
    finally:
        if process.poll() is None:
            os.killpg(process.pid, signal.SIGKILL)
    lines = [line for line in err.strip().splitlines() if line]
    assert code == 1 and len(lines) == 1 and "--resume" in lines[0], err
    rows = read_rows(out / "runs.csv")
    assert 1 <= len(rows) < 40 and {r["status"] for r in rows} == {"ok"}, json.dumps(
        [r["reason"] for r in rows if r["status"] != "ok"][:3])


def test_every_shipped_sweep_file_loads_and_plans():
    """Every sweep file of docs/sweeps/ loads and plans; the other robots' come in pairs.

    Each robot of docs/sweeps/others/ has a circle and a point-to-point sweep that draw
    the same plants, the moves with a final-error rule.
    """
    from pathlib import Path

    from tsctl.sweep import load_sweep, plan

    root = Path(__file__).resolve().parents[1] / "docs" / "sweeps"
    files = [p for p in sorted(root.rglob("*.toml")) if not p.stem.endswith("-circle")]
    assert len(files) > 20  # (NAME-circle.toml: the other robots' scenarios)
    for path in files:
        spec = load_sweep(path)
        assert spec.name == path.stem, path
        assert len(plan(spec)) > 0, path
    others = root / "others"
    for circle in sorted(others.glob("*-random.toml")):
        robot = circle.name.removesuffix("-random.toml")
        p2p = load_sweep(others / f"{robot}-p2p.toml")
        ranges = {d.key: (d.a, d.b) for d in load_sweep(circle).random}
        assert {d.key: (d.a, d.b) for d in p2p.random if d.key in ranges} == ranges, robot
        assert p2p.success.final_error is not None, robot
