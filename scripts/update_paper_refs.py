"""Re-point the ``file:N`` references of docs/paper.md after the code moved.

A reference followed by a quoted excerpt moves to the line holding that excerpt (the
nearest one if several do); a bare reference in an equation's row moves to the nearest
line citing that equation's tag, e.g. ``# (19)``. A file that no longer exists (a module
moved into a subpackage) is replaced by the one file of ``tsctl/`` that holds the
excerpt, for ``file:N`` references, or defines the name, for ``file::name`` references.
References that cannot be re-pointed are listed and the script exits 1: fix those rows
by hand. ``tests/test_reproduction.py`` checks the result.

Usage: ``python scripts/update_paper_refs.py [--check]``
"""

from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "paper.md"
LINE_REF = re.compile(r"`((?:tsctl|scripts)/[\w/]+\.py):(\d+)`(?: `([^`]+)`)?")
NAME_REF = re.compile(r"`((?:tsctl|scripts)/[\w/]+\.py)::([\w.]+)`")


def moved(path: str, holds: str, problems: list[str]) -> str:
    """``path`` if it exists, else the one module of ``tsctl/`` whose source holds ``holds``."""
    if (ROOT / path).is_file():
        return path
    found = [f.relative_to(ROOT).as_posix() for f in sorted((ROOT / "tsctl").rglob("*.py"))
             if holds in f.read_text(encoding="utf-8")]
    if len(found) != 1:
        problems.append(f"{path} does not exist and {len(found)} modules hold {holds!r}")
        return path
    return found[0]


def repoint_names(row: str, problems: list[str]) -> str:
    """``row`` with each ``file::name`` of a moved file pointing at the file defining it."""
    def fix(match: re.Match[str]) -> str:
        path, name = match.group(1), match.group(2)
        top = name.split(".")[0]
        new = moved(path, f"def {top}(", [])
        if new == path:
            new = moved(path, f"class {top}", problems)
        return match.group(0).replace(path, new, 1)

    return NAME_REF.sub(fix, row)


def tags(line: str) -> set[int]:
    """Equation numbers a code line cites: ``(n)`` and ranges ``(a)-(b)``."""
    out = {int(n) for n in re.findall(r"\((\d+)\)", line)}
    for a, b in re.findall(r"\((\d+)\)-\((\d+)\)", line):
        out.update(range(int(a), int(b) + 1))
    return out


def repoint(row: str, problems: list[str]) -> str:
    """``row`` with each reference moved to the line that now holds its target."""
    eq = re.match(r"^\| \((\d+)\) \|", row)

    def fix(match: re.Match[str]) -> str:
        path, old, excerpt = match.group(1), int(match.group(2)), match.group(3)
        if excerpt:
            path = moved(path, excerpt.strip(), problems)
        if not (ROOT / path).is_file():
            if not excerpt:
                problems.append(f"{path}:{old} does not exist")
            return match.group(0)
        lines = (ROOT / path).read_text(encoding="utf-8").splitlines()
        if excerpt:
            hits = [k + 1 for k, line in enumerate(lines) if excerpt.strip() in line]
        elif eq is not None:
            hits = [k + 1 for k, line in enumerate(lines) if int(eq.group(1)) in tags(line)]
        else:
            hits = [old]
        if not hits:
            problems.append(f"{path}:{old} ({excerpt or 'tag ' + eq.group(1)}) not found")
            return match.group(0)
        new = min(hits, key=lambda k: abs(k - old))
        return f"`{path}:{new}`" + match.group(0)[match.group(0).index("`", 1) + 1:]

    return repoint_names(LINE_REF.sub(fix, row), problems)


def main(argv: list[str] | None = None) -> int:
    """Rewrite docs/paper.md (or, with ``--check``, report whether it is current)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="only report; exit 1 if stale")
    args = parser.parse_args(argv)
    text = DOC.read_text(encoding="utf-8")
    problems: list[str] = []
    new = "\n".join(repoint(row, problems) for row in text.split("\n"))
    for problem in problems:
        print(problem, file=sys.stderr)
    if args.check:
        stale = new != text
        print("docs/paper.md references are stale" if stale else "up to date")
        return 1 if stale or problems else 0
    if new != text:
        DOC.write_text(new, encoding="utf-8")
        print("docs/paper.md references updated")
    return 1 if problems else 0


if __name__ == "__main__":
    raise SystemExit(main())
