"""Docs that cannot drift: every public name has a docstring, the public functions have numpydoc
sections, and every example in them runs (doctest)."""
import doctest
import inspect
import typing

import pytest
from numpydoc.docscrape import ClassDoc, FunctionDoc

import tpkit

MODULES = [tpkit, tpkit.core, tpkit.lmi, tpkit.sim, tpkit.io, tpkit.models, tpkit.options, tpkit.plot, tpkit.study,
           tpkit.interop, tpkit.exceptions, tpkit.performance, tpkit.integral, tpkit.parameter_dependent]

# The entry points a user starts from carry every section, examples included.
MAIN = {f"tpkit.{n}" for n in ("transform", "transform_samples", "hull", "output_feedback", "max_decay_rate", "load", "simulate_wing")}


def public_names():
    """(qualified name, object) of every name exported by tpkit and its modules."""
    seen = {}
    for mod in MODULES:
        for name in getattr(mod, "__all__", []):
            obj = getattr(mod, name)
            if inspect.ismodule(obj) or name.startswith("_"):
                continue
            seen.setdefault(id(obj), (f"{mod.__name__}.{name}", obj))
    return sorted(seen.values(), key=lambda t: t[0])


def members(cls):
    """Public methods and properties defined by the class itself."""
    for name, attr in vars(cls).items():
        if name.startswith("_") or name in getattr(cls, "__dataclass_fields__", {}):
            continue
        if isinstance(attr, (property, classmethod, staticmethod)) or inspect.isfunction(attr) or inspect.ismethoddescriptor(attr) \
                or inspect.isdatadescriptor(attr):
            yield name, attr


@pytest.mark.parametrize("qualname, obj", public_names(), ids=lambda v: v if isinstance(v, str) else "")
def test_every_public_name_is_documented(qualname, obj):
    doc = inspect.getdoc(obj)
    if typing.get_origin(obj) is typing.Literal or not (inspect.isclass(obj) or callable(obj)):
        return  # Literal aliases and constants are documented in the module (attribute docstrings)
    assert doc and doc.strip(), f"{qualname} has no docstring"
    if inspect.isclass(obj):
        for name, attr in members(obj):
            target = attr.__func__ if isinstance(attr, (classmethod, staticmethod)) else attr
            assert inspect.getdoc(target), f"{qualname}.{name} has no docstring"


def python_functions():
    for qualname, obj in public_names():
        if inspect.isfunction(obj):
            yield qualname, obj
        elif inspect.isclass(obj) and obj.__module__.startswith("tpkit.") and not obj.__module__.endswith("_tpkit"):
            for name, attr in members(obj):
                f = attr.__func__ if isinstance(attr, (classmethod, staticmethod)) else attr
                if inspect.isfunction(f) and len(inspect.signature(f).parameters) > 1:
                    yield f"{qualname}.{name}", f


@pytest.mark.parametrize("qualname, func", list(python_functions()), ids=lambda v: v if isinstance(v, str) else "")
def test_public_functions_have_numpydoc_sections(qualname, func):
    doc = FunctionDoc(func)
    params = [p for p in inspect.signature(func).parameters.values() if p.name not in ("self", "cls")]
    summary = " ".join(doc["Summary"])
    assert summary, f"{qualname}: no summary line"
    if params and not doc["Parameters"]:
        # A one-liner may defer to a fully documented sibling ("see :func:`hull`", "As in ...").
        assert "see " in summary.lower() or "as in" in inspect.getdoc(func).lower(), f"{qualname}: no Parameters section"
    if qualname in MAIN:
        for section in ("Parameters", "Returns", "Raises", "Examples"):
            assert doc[section], f"{qualname}: no {section} section"


def test_the_examples_in_the_docstrings_run():
    finder = doctest.DocTestFinder(exclude_empty=True)
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    ran = 0
    for mod in MODULES:
        for test in finder.find(mod, mod.__name__, globs={}):
            runner.run(test)
            ran += len(test.examples)
    result = runner.summarize(verbose=False)
    assert result.failed == 0, f"{result.failed} docstring examples failed"
    assert ran >= 15, f"only {ran} docstring examples found"


def test_the_readme_python_example_runs(tmp_path, monkeypatch):
    """The README's Python block, on a coarser grid (the 102^4 transform is the CLI's job)."""
    pytest.importorskip("matplotlib").use("Agg")
    from pathlib import Path

    text = (Path(__file__).resolve().parents[2] / "README.md").read_text()
    block = text.split("## Python", 1)[1].split("```python", 1)[1].split("```", 1)[0]
    assert "102)" in block
    monkeypatch.chdir(tmp_path)
    exec(compile(block.replace(", 102)", ", 22)"), "README.md", "exec"), {})
    assert isinstance(tpkit.load(tmp_path / "cno.json"), tpkit.TPModel)
    assert isinstance(tpkit.load(tmp_path / "design.json"), tpkit.Synthesis)
