"""The house's size limits, read from the source: modules, functions, top-level rooms.

No module of ``tsctl/`` over :data:`MAX_MODULE_LINES` lines, no function or method over
:data:`MAX_FUNCTION_CODE` lines of code (its lines but the docstring, blank lines and
comment lines), at most :data:`MAX_TOP_LEVEL` modules directly in ``tsctl/``, and no
benchmark code in the package (the benchmarks live in ``benchmarks/``, outside the
wheel). The import graph's own rules are ``tests/test_imports.py``'s.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "tsctl"
MAX_MODULE_LINES = 500
MAX_FUNCTION_CODE = 60
MAX_TOP_LEVEL = 16
SOURCES = sorted(PACKAGE.rglob("*.py"))


def code_lines(source: str, function: ast.FunctionDef | ast.AsyncFunctionDef) -> int:
    """Lines of code of ``function`` in ``source``: its signature and body.

    Without the docstring, blank lines and lines holding only a comment; nested
    functions count in.
    """
    lines = source.splitlines()[function.lineno - 1:function.end_lineno]
    first = function.body[0]
    skip = set()
    if isinstance(first, ast.Expr) and isinstance(first.value, ast.Constant) \
            and isinstance(first.value.value, str):
        skip = set(range(first.lineno, (first.end_lineno or first.lineno) + 1))
    return sum(1 for number, line in enumerate(lines, function.lineno)
               if number not in skip and line.strip() and not line.strip().startswith("#"))


def functions(file: Path) -> list[tuple[str, int]]:
    """(qualified name, lines of code) of every function and method of ``file``."""
    source = file.read_text(encoding="utf-8")
    found = []

    def visit(node: ast.AST, prefix: str) -> None:
        for child in ast.iter_child_nodes(node):
            if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef)):
                found.append((prefix + child.name, code_lines(source, child)))
                visit(child, f"{prefix}{child.name}.")
            elif isinstance(child, ast.ClassDef):
                visit(child, f"{prefix}{child.name}.")

    visit(ast.parse(source), "")
    return found


def test_code_lines_counts_code_only() -> None:
    """The count leaves out the docstring, blank and comment lines, and keeps the rest."""
    source = ('def f(a,\n      b):\n    """Doc.\n\n    More.\n    """\n\n    # a comment\n'
              '    x = a  # counted\n    return x\n')
    function = ast.parse(source).body[0]
    assert isinstance(function, ast.FunctionDef)
    assert code_lines(source, function) == 4  # two of signature, two of body
    long = "def g():\n" + "    x = 1\n" * (MAX_FUNCTION_CODE + 1)
    g = ast.parse(long).body[0]
    assert isinstance(g, ast.FunctionDef) and code_lines(long, g) == MAX_FUNCTION_CODE + 2


@pytest.mark.parametrize("file", SOURCES, ids=lambda f: str(f.relative_to(ROOT)))
def test_no_module_over_the_line_limit(file: Path) -> None:
    lines = len(file.read_text(encoding="utf-8").splitlines())
    assert lines <= MAX_MODULE_LINES, f"{file.relative_to(ROOT)} has {lines} lines"


@pytest.mark.parametrize("file", SOURCES, ids=lambda f: str(f.relative_to(ROOT)))
def test_no_function_over_the_code_limit(file: Path) -> None:
    long = [f"{name} ({count} lines of code)" for name, count in functions(file)
            if count > MAX_FUNCTION_CODE]
    assert not long, f"{file.relative_to(ROOT)}: {', '.join(long)}"


def test_at_most_sixteen_top_level_modules() -> None:
    top = sorted(f.name for f in PACKAGE.glob("*.py"))
    assert 0 < len(top) <= MAX_TOP_LEVEL, top


def test_no_benchmark_code_in_the_package() -> None:
    """The benchmarks are ``benchmarks/`` beside ``scripts/``; the package never names them."""
    assert (ROOT / "benchmarks" / "__main__.py").is_file()
    named = [str(f.relative_to(ROOT)) for f in SOURCES if "bench" in f.stem]
    importing = [str(f.relative_to(ROOT)) for f in SOURCES
                 if any(isinstance(node, (ast.Import, ast.ImportFrom)) and "benchmarks" in (
                     getattr(node, "module", None) or " ".join(a.name for a in node.names))
                        for node in ast.walk(ast.parse(f.read_text(encoding="utf-8"))))]
    assert not named and not importing, (named, importing)
