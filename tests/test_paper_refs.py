"""scripts/update_paper_refs.py re-points docs/paper.md references, across moved modules."""

from __future__ import annotations

from pathlib import Path
from types import ModuleType

import pytest
from scenarios import load_script


@pytest.fixture(scope="module")
def refs() -> ModuleType:
    return load_script("update_paper_refs")


def test_references_follow_a_moved_module(refs: ModuleType, tmp_path: Path,
                                          monkeypatch: pytest.MonkeyPatch) -> None:
    """Old flat module names are replaced by the subpackage module holding the target."""
    target = Path(refs.ROOT, "tsctl/viewer/scene.py").read_text().splitlines()
    excerpt = 'vis["tsctl"].set_transform(translation(-center))'
    line = next(k + 1 for k, text in enumerate(target) if excerpt in text)
    doc = tmp_path / "paper.md"
    doc.write_text(f"| a | `tsctl/viewer_scene.py:1` `{excerpt}` |\n"
                   "| b | `tsctl/scenario_defaults.py::resolve` |\n"
                   "| c | `tsctl/nowhere.py:3` `an excerpt no module holds` |\n")
    monkeypatch.setattr(refs, "DOC", doc)
    assert refs.main(["--check"]) == 1
    assert refs.main([]) == 1  # row c cannot be re-pointed
    rows = doc.read_text().splitlines()
    assert rows[0] == f"| a | `tsctl/viewer/scene.py:{line}` `{excerpt}` |"
    assert rows[1] == "| b | `tsctl/scenario/defaults.py::resolve` |"
    assert rows[2].startswith("| c | `tsctl/nowhere.py:3`")
