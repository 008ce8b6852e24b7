"""Keyword arguments match their documentation, and options are keyword-only."""
import inspect

import pytest
from numpydoc.docscrape import FunctionDoc

import tpkit
from test_docstrings import python_functions

# The options of the API (strings of tpkit.options and switches): keyword-only wherever they
# appear, so that a call reads as what it sets.
OPTIONS = {"objective", "observer_objective", "design", "method", "mask", "scheduling", "plant_sign", "pairs", "relaxation",
           "scaling", "exact", "clamp", "seed", "tol", "ranks", "initial_state_bound", "input_bound",
           "output_bound", "strict_margin", "settling_band", "max_rate", "observer_factor", "record_every"}  # `model=` of the designs too, but bind(model) takes it as data


# Where a name is data, not an option: the design a simulation runs.
DATA = {"tpkit.simulate": {"design"}, "tpkit.simulate_batch": {"design"}, "tpkit.stability_region": {"design"},
        "tpkit.hinf_observer_loop": {"design"}}


def documented(func):
    names = []
    for p in FunctionDoc(func)["Parameters"]:
        for name in p.name.split(","):
            names.append(name.strip().lstrip("*"))
    return names


@pytest.mark.parametrize("qualname, func", list(python_functions()), ids=lambda v: v if isinstance(v, str) else "")
def test_documented_parameters_are_the_signatures(qualname, func):
    sig = inspect.signature(func)
    actual = [p.name for p in sig.parameters.values() if p.name not in ("self", "cls")]
    docs = documented(func)
    if not docs:
        return  # a one-liner deferring to a sibling (checked in test_docstrings)
    assert not set(docs) - set(actual), f"{qualname} documents parameters it does not have: {set(docs) - set(actual)}"
    assert not set(actual) - set(docs), f"{qualname} has undocumented parameters: {set(actual) - set(docs)}"


@pytest.mark.parametrize("qualname, func", list(python_functions()), ids=lambda v: v if isinstance(v, str) else "")
def test_options_are_keyword_only(qualname, func):
    for p in inspect.signature(func).parameters.values():
        if p.name in OPTIONS and p.name not in DATA.get(qualname, ()):
            assert p.kind is inspect.Parameter.KEYWORD_ONLY, f"{qualname}: option `{p.name}` must be keyword-only"


def test_a_misspelt_keyword_is_a_type_error():
    with pytest.raises(TypeError, match="objectiv"):
        tpkit.state_feedback([[[-1.0]]], [[[1.0]]], 0.1, objectiv="min_input")
