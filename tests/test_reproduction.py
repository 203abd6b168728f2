"""The reproductions: docs/results.md matches the scripts, docs/paper.md the code."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path
from types import ModuleType

import numpy as np
import pytest
from scenarios import load_script

ROOT = Path(__file__).resolve().parents[1]
RESULTS_DOC = ROOT / "docs" / "results.md"
PAPER_DOC = ROOT / "docs" / "paper.md"
# `path:N` optionally followed by a code excerpt in backticks.
LINE_REF = re.compile(r"`((?:tsctl|scripts)/[\w/]+\.py):(\d+)`(?: `([^`]+)`)?")
NAME_REF = re.compile(r"`((?:tsctl|scripts)/[\w/]+\.py)::([\w.]+)`")


@pytest.fixture(scope="module")
def script() -> ModuleType:
    """Import the reproduction script as a module."""
    return load_script("reproduce_paper")


@pytest.fixture(scope="module")
def study(script: ModuleType):  # type: ignore[no-untyped-def]
    """Every simulation of the reproduction, run once (about 15 s)."""
    return script.run_study()


STALE = ("docs/results.md differs from a fresh run (diff below). First find out why: a "
         "change of these numbers you did not mean (a metric, a controller, a default) is a "
         "bug to fix, and regenerating the doc would only write the wrong numbers in. Only "
         "once the change is intended and understood, run python scripts/reproduce_paper.py "
         "--write-docs and say in the commit what changed and why.\n")
"""The failure message of the snapshot: check that the change is intended before anything."""


def test_results_doc_matches_a_fresh_run(script: ModuleType, study) -> None:  # type: ignore[no-untyped-def]
    """The generated block of docs/results.md is what the script produces now."""
    import difflib

    doc = RESULTS_DOC.read_text(encoding="utf-8")
    old, new = script.current_block(doc, script.BEGIN, script.END), script.render_block(study)
    assert old == new, STALE + "".join(difflib.unified_diff(
        old.splitlines(True), new.splitlines(True), "committed", "fresh run"))


def test_check_mode_flags_a_stale_doc(script: ModuleType, study, tmp_path: Path,  # type: ignore[no-untyped-def]
                                      monkeypatch: pytest.MonkeyPatch,
                                      capsys: pytest.CaptureFixture[str]) -> None:
    """--check exits 0 on the committed doc and 1 with a diff on an edited one."""
    doc = tmp_path / "results.md"
    doc.write_text(RESULTS_DOC.read_text(encoding="utf-8"), encoding="utf-8")
    monkeypatch.setattr(script, "run_study", lambda: study)
    monkeypatch.setattr(script, "DOC_PATH", doc)
    monkeypatch.setattr(script, "ROOT", tmp_path)
    assert script.main(["--check"]) == 0
    rows = doc.read_text(encoding="utf-8").replace("| +20 % | time-scaling |",
                                                   "| +20 % | time-scaling | 9.99 |", 1)
    doc.write_text(rows, encoding="utf-8")
    capsys.readouterr()
    assert script.main(["--check"]) == 1
    assert "9.99" in capsys.readouterr().out
    assert script.main(["--write-docs", "--no-figures"]) == 0
    assert script.main(["--check"]) == 0
    assert doc.read_text(encoding="utf-8") == RESULTS_DOC.read_text(encoding="utf-8")


def test_time_scaling_saturates_only_where_the_limits_cross(script: ModuleType, study) -> None:  # type: ignore[no-untyped-def]
    """The time-scaling command exceeds 2 V only at steps where (20)-(21) crossed."""
    for label, _ in script.PLANT_ERRORS:
        result = study.main[label, "time-scaling"]
        assert result.crossed.any(), label
        assert script.saturation_outside_crossings(result) == 0, label


def test_time_scaling_beats_classical_at_every_plant_error(script: ModuleType, study) -> None:  # type: ignore[no-untyped-def]
    """Over the last 3 s the time-scaling RMS error is below a third of the classical one."""
    for label, _ in script.PLANT_ERRORS:
        ts = study.main[label, "time-scaling"].metrics(last=3.0).rms_error
        classical = study.main[label, "classical"].metrics(last=3.0).rms_error
        assert ts < classical / 3.0, (label, ts, classical)


def test_exact_model_error_is_all_due_to_crossings(study) -> None:  # type: ignore[no-untyped-def]
    """Exact model, unsaturated actuator: ‖e‖ < 0.02 rad throughout, < 0.01 rad RMS at the end."""
    ideal = study.ideal["0 %"]
    assert ideal.crossed.any()
    assert ideal.error_norm.max() < 0.02
    assert ideal.metrics(last=3.0).rms_error < 0.01
    assert study.main["0 %", "time-scaling"].metrics(last=3.0).rms_error > 0.1


def test_crossing_windows_partition_the_run(script: ModuleType, study) -> None:  # type: ignore[no-untyped-def]
    """During, after and elsewhere are disjoint and cover every step."""
    result = study.main["+20 %", "time-scaling"]
    during, follow, rest = script.crossing_windows(result)
    total = during.astype(int) + follow.astype(int) + rest.astype(int)
    assert np.all(total == 1)
    assert np.array_equal(during, result.crossed)


def test_sig_keeps_three_significant_digits(script: ModuleType) -> None:
    """Numbers print with 3 significant digits and their trailing zeros."""
    assert script.sig(1.1) == "1.10"
    assert script.sig(0.23946) == "0.239"
    assert script.sig(63.26) == "63.3"
    assert script.sig(100.0) == "100"
    assert script.sig(0.0) == "0.00"


def test_paper_doc_lists_every_numbered_equation() -> None:
    """docs/paper.md has a table row for each of the paper's equations (1)-(42)."""
    text = PAPER_DOC.read_text(encoding="utf-8")
    rows = set(re.findall(r"^\| \((\d+)\) \|", text, flags=re.MULTILINE))
    missing = [n for n in range(1, 43) if str(n) not in rows]
    assert not missing, f"equations without a row in docs/paper.md: {missing}"


def _tags(line: str) -> set[int]:
    """Equation numbers a code line cites: ``(n)`` and ranges ``(a)-(b)``."""
    out = {int(n) for n in re.findall(r"\((\d+)\)", line)}
    for a, b in re.findall(r"\((\d+)\)-\((\d+)\)", line):
        out.update(range(int(a), int(b) + 1))
    return out


def test_paper_doc_line_references_point_at_the_code() -> None:
    """Each `file:N` of docs/paper.md cites the row's equation or holds the excerpt."""
    bad = []
    for row in PAPER_DOC.read_text(encoding="utf-8").splitlines():
        eq = re.match(r"^\| \((\d+)\) \|", row)
        for path, line_no, excerpt in LINE_REF.findall(row):
            lines = (ROOT / path).read_text(encoding="utf-8").splitlines()
            n = int(line_no)
            line = lines[n - 1] if 0 < n <= len(lines) else ""
            if excerpt:
                ok = excerpt.strip() in line
            else:
                ok = eq is not None and int(eq.group(1)) in _tags(line)
            if not ok:
                bad.append(f"{path}:{n} ({excerpt or 'tag ' + (eq.group(1) if eq else '?')}): "
                           f"{line.strip()!r}")
    assert not bad, ("stale references in docs/paper.md (python scripts/update_paper_refs.py "
                     "re-points them):\n" + "\n".join(bad))


def test_paper_doc_name_references_exist() -> None:
    """Each `file::name` of docs/paper.md names a function or class defined in that file."""
    bad = []
    for path, name in NAME_REF.findall(PAPER_DOC.read_text(encoding="utf-8")):
        source = (ROOT / path).read_text(encoding="utf-8")
        for part in name.split("."):
            if not re.search(rf"^\s*(?:def|class) {part}\b", source, flags=re.MULTILINE):
                bad.append(f"{path}::{name}")
    assert not bad, f"unknown names in docs/paper.md: {bad}"


@pytest.mark.slow
def test_identification_table_matches_a_fresh_run() -> None:
    """docs/results.md's Table 6 and method.md's identifiability table are a fresh run's.

    ``scripts/reproduce_identification.py --check`` (the adaptive rows, the chaotic
    rows' distributions, the identifiable combinations): every figure the docs give of
    online identification is what the code computes on this machine.
    """
    out = subprocess.run([sys.executable, str(ROOT / "scripts" / "reproduce_identification.py"),
                          "--check"], capture_output=True, text=True, cwd=ROOT, timeout=1800)
    assert out.returncode == 0, out.stdout[-4000:] + out.stderr[-2000:]
