"""Every public function and class of the API documents its parameters, in one style.

The house style is a numpydoc-like section: the title ``Parameters`` underlined with
dashes, then one entry per parameter, its name (or comma-separated names, ``*args`` and
``**options`` with their stars) and a colon alone on a line at the section's indentation,
its description indented below (``q0, v0:`` then ``Initial joint positions [rad] ...``).
A class documents its constructor's parameters (dataclass fields included) in its own
docstring. The public methods (not starting with ``_``) of the API classes and of their
bases in tsctl that take parameters document them too, in the docstring of the class that
defines them; properties need none. An override without a docstring of its own
(``__doc__`` is ``None``) is checked against the docstring it inherits
(:func:`inspect.getdoc`), for the override's signature: it may rely on its base's section
only when that section fits it. ``:param`` fields and Google ``Args:`` sections are
rejected anywhere under ``tsctl/``.
"""

from __future__ import annotations

import importlib
import inspect
import re
from pathlib import Path
from typing import Any

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "tsctl"

API: dict[str, list[str] | None] = {  # module → its API names (None: its __all__)
    "tsctl": None,
    "tsctl.paths": None,
    "tsctl.timing": None,
    "tsctl.scenario": ["run_scenario", "load_scenario", "apply_overrides", "make_controller",
                       "register_controller", "Scenario"],
    "tsctl.sweep": ["run_sweep", "load_sweep", "plan"],
    "tsctl.estimation": ["observed", "ObserverOptions"],
    "tsctl.simulation": ["Sensing", "Simulator", "sensing_preset"],
    "tsctl.identification": ["AdaptationOptions"],
    "tsctl.planning": ["plan_toppra"],
    "tsctl.model_error": ["make_plant_engine"],
    "tsctl.viewer": ["play", "play_run", "write_html", "write_run_html"],
}
_HEAD = re.compile(r"^(?P<indent>[ \t]*)Parameters\n(?P=indent)-{10}-*[ \t]*\n", re.M)
_ENTRY = re.compile(r"\*{0,2}\w+(, *\*{0,2}\w+)*:")


def documented(doc: str | None) -> list[str] | None:
    """The names a docstring's Parameters section documents (``None``: it has none).

    Entries are lines at the section's indentation, ``name:`` or ``a, b:``; their
    descriptions are indented deeper. The section ends at the first other line at its
    indentation (the next section's title) or at a line indented less.
    """
    if not doc:
        return None
    head = _HEAD.search(doc)
    if head is None:
        return None
    indent, names = head.group("indent"), []
    for line in doc[head.end():].splitlines():
        if not line.strip():
            continue
        if not line.startswith(indent):
            break
        rest = line[len(indent):]
        if rest[0] in " \t":
            continue
        if not _ENTRY.fullmatch(rest.rstrip()):
            break
        names += [name.strip() for name in rest.rstrip()[:-1].split(",")]
    return names


def signature_names(obj: Any) -> list[str]:
    """The parameter names of a callable, ``*args`` and ``**kwargs`` with their stars."""
    stars: dict[Any, str] = {inspect.Parameter.VAR_POSITIONAL: "*",
                             inspect.Parameter.VAR_KEYWORD: "**"}
    return [stars.get(p.kind, "") + p.name
            for p in inspect.signature(obj).parameters.values()
            if p.name not in ("self", "cls")]


def problems(doc: str | None, names: list[str]) -> list[str]:
    """What is wrong with a docstring's Parameters section for a signature's ``names``."""
    found = documented(doc)
    if found is None:
        return ["no Parameters section"] if names else []
    out = [f"{name} is not documented" for name in names if name not in found]
    out += [f"{name} is documented but not a parameter" for name in found if name not in names]
    out += [f"{name} is documented twice" for name in sorted(set(found)) if found.count(name) > 1]
    return out


def _resolve(dotted: str) -> Any:
    module, _, name = dotted.rpartition(".")
    return getattr(importlib.import_module(module), name)


def api_objects() -> list[str]:
    """Dotted names of the API's classes and functions (exceptions and constants aside)."""
    out = []
    for module_name, names in API.items():
        module = importlib.import_module(module_name)
        for name in names if names is not None else module.__all__:
            obj = getattr(module, name)
            if inspect.isclass(obj) and issubclass(obj, BaseException):
                continue
            if inspect.isclass(obj) or inspect.isfunction(obj):
                out.append(f"{module_name}.{name}")
    return out


def api_methods() -> list[str]:
    """``module:Class.method`` of the public methods tsctl defines on the API classes.

    Those of every API class (the controllers, :class:`~tsctl.Reference`,
    :class:`~tsctl.Result`, :class:`~tsctl.Robot`, the paths and timing laws, the
    simulator, the option records, ...) and of their tsctl bases; a method is listed
    once, under the class that defines it.
    """
    out: dict[str, None] = {}
    for dotted in api_objects():
        cls = _resolve(dotted)
        if not inspect.isclass(cls):
            continue
        for klass in cls.__mro__:
            if not klass.__module__.startswith("tsctl"):
                continue
            for name, attr in vars(klass).items():
                if name.startswith("_") or isinstance(attr, property):
                    continue
                func = attr.__func__ if isinstance(attr, (staticmethod, classmethod)) else attr
                if inspect.isfunction(func):
                    out[f"{klass.__module__}:{klass.__qualname__}.{name}"] = None
    return sorted(out)


def checked_doc(owner: type, name: str) -> str | None:
    """The docstring method ``name`` of class ``owner`` is checked against.

    Its own, if it has one; else the one it inherits (:func:`inspect.getdoc`).
    """
    own = inspect.getattr_static(owner, name)
    own = own.__func__ if isinstance(own, (staticmethod, classmethod)) else own
    doc = own.__doc__ if own.__doc__ is not None else inspect.getdoc(getattr(owner, name))
    return inspect.cleandoc(doc) if doc else None


def _method(key: str) -> tuple[Any, str | None]:
    """The function ``module:Class.method`` names and the docstring it is checked against."""
    module, _, qualname = key.partition(":")
    owner_name, _, name = qualname.rpartition(".")
    owner = getattr(importlib.import_module(module), owner_name)
    return getattr(owner, name), checked_doc(owner, name)


@pytest.mark.parametrize("dotted", api_objects())
def test_an_api_object_documents_its_parameters(dotted: str) -> None:
    obj = _resolve(dotted)
    assert problems(inspect.getdoc(obj), signature_names(obj)) == []


@pytest.mark.parametrize("key", api_methods())
def test_an_api_method_documents_its_parameters(key: str) -> None:
    func, doc = _method(key)
    assert problems(doc, signature_names(func)) == []


def test_the_lists_cover_the_api() -> None:
    """The parametrised lists are not empty by mistake (a renamed module, an import)."""
    assert len(api_objects()) >= 40 and len(api_methods()) >= 20


_OTHER_STYLES = re.compile(r"^\s*(:param\b|:type \w+:|(Args|Arguments|Keyword Args):\s*$)",
                           re.M)


def test_no_other_docstring_style_in_the_package() -> None:
    hits = [f"{file.relative_to(PACKAGE.parent)}:{text[:m.start()].count(chr(10)) + 1}"
            for file in sorted(PACKAGE.rglob("*.py"))
            for text in [file.read_text(encoding="utf-8")]
            for m in _OTHER_STYLES.finditer(text)]
    assert hits == []


# --- the checker itself, on synthetic docstrings: it can fail ---

_DOC = '''One line.

    Parameters
    ----------
    q0, v0:
        Initial positions [rad] and velocities [rad/s].
    rate:
        Control rate [Hz].
    **options:
        Passed on.

    Returns
    -------
    float
        Something.
    '''


def test_the_parser_reads_grouped_and_starred_entries() -> None:
    assert documented(inspect.cleandoc(_DOC)) == ["q0", "v0", "rate", "**options"]
    assert documented(_DOC) == ["q0", "v0", "rate", "**options"]  # uncleaned indentation


def test_the_check_passes_a_complete_section() -> None:
    def f(q0: float, v0: float, rate: float, **options: object) -> None: ...
    assert problems(_DOC, signature_names(f)) == []


def test_the_check_finds_a_missing_parameter() -> None:
    def f(q0: float, v0: float, rate: float, steps: int, **options: object) -> None: ...
    assert problems(_DOC, signature_names(f)) == ["steps is not documented"]


def test_the_check_finds_an_extra_parameter() -> None:
    def f(q0: float, rate: float, **options: object) -> None: ...
    assert problems(_DOC, signature_names(f)) == ["v0 is documented but not a parameter"]


def test_the_check_wants_the_stars_of_variadic_parameters() -> None:
    def f(q0: float, v0: float, rate: float, options: object) -> None: ...
    assert problems(_DOC, signature_names(f)) == [
        "options is not documented", "**options is documented but not a parameter"]


def test_the_check_finds_a_missing_section_and_other_styles() -> None:
    def f(x: float) -> None: ...
    assert problems("Do it.", signature_names(f)) == ["no Parameters section"]
    assert problems("Do it.", []) == []  # nothing to document
    google = "Do it.\n\nArgs:\n    x: a number.\n"
    assert problems(google, signature_names(f)) == ["no Parameters section"]
    assert _OTHER_STYLES.search(google) and _OTHER_STYLES.search("Do.\n\n:param x: a number.")


def test_the_check_finds_a_malformed_entry() -> None:
    """``name : type`` (numpydoc's typed entry) is not the house style: it ends the section."""
    def f(x: float) -> None: ...
    doc = "Do it.\n\nParameters\n----------\nx : float\n    A number.\n"
    assert problems(doc, signature_names(f)) == ["x is not documented"]


class _Base:
    """A base class whose method documents its parameter."""

    def step(self, t: float) -> None:
        """Step.

        Parameters
        ----------
        t:
            Time [s].
        """


class _Inherits(_Base):
    """An override without a docstring, of the same signature."""

    def step(self, t: float) -> None:  # noqa: D102
        pass


class _Widens(_Base):
    """An override without a docstring that takes one more parameter."""

    def step(self, t: float, dt: float = 0.0) -> None:  # noqa: D102
        pass


class _Own(_Base):
    """An override with a docstring of its own, without a section."""

    def step(self, t: float) -> None:
        """The base's step."""


def test_an_override_without_a_docstring_is_checked_against_its_base_section() -> None:
    assert problems(checked_doc(_Inherits, "step"), signature_names(_Inherits.step)) == []
    assert problems(checked_doc(_Widens, "step"), signature_names(_Widens.step)) == [
        "dt is not documented"]
    assert problems(checked_doc(_Own, "step"), signature_names(_Own.step)) == [
        "no Parameters section"]
