import numpy as np
import pytest

import tpkit
from tpkit import exceptions as ex


class Boom(Exception):
    pass


def test_exception_in_callback_propagates_as_itself():
    def f(p):
        if p[0] > 0.5:
            raise Boom("from the model")
        return np.array([[p[0]]])

    with pytest.raises(Boom, match="from the model"):
        tpkit.transform(f, [(0, 1)], 11, shape=(1, 1), mask="none")


def test_nan_and_inf_name_the_point():
    with pytest.raises(ex.ModelEvaluationError, match="NaN"):
        tpkit.transform(lambda p: np.array([[np.nan]]), [(0, 1)], 5, shape=(1, 1))
    with pytest.raises(ArithmeticError, match=r"p = \[0.5\]"):
        tpkit.transform(lambda p: 1.0 / (p[0] - 0.5), [(0, 1)], 5, mask="none", shape=(1, 1))


def test_wrong_shapes_and_dtypes():
    with pytest.raises(ex.ShapeError, match="expected"):
        tpkit.transform(lambda p: np.ones(3), [(0, 1)], 5, shape=(1, 1))
    with pytest.raises(ValueError):
        tpkit.transform(lambda p: np.array([["a"]]), [(0, 1)], 5, shape=(1, 1))
    with pytest.raises(ex.ShapeError):
        tpkit.transform(lambda P: np.ones((2, 1, 1)), [(0, 1)], 5, vectorized=True, shape=(1, 1))
    with pytest.raises(TypeError):
        tpkit.transform(42, [(0, 1)], 5)
    with pytest.raises(ex.ShapeError):
        tpkit.hull_weights(np.ones(5), "cno")
    with pytest.raises(ex.ShapeError):
        tpkit.output_feedback(np.ones((2, 3, 3)), np.ones((3, 3, 1)), np.ones((2, 1, 3)), 0.1)


def test_bad_domains_and_settings():
    for dom in ([(1, 0)], [(0, 0)], [(0, np.inf)], []):
        with pytest.raises((ex.DomainError, ex.ShapeError)):
            tpkit.transform(lambda p: 1.0, dom, 5)
    with pytest.raises(ex.DomainError):
        tpkit.transform(lambda p: 1.0, [(0, 1)], 1)
    with pytest.raises(ex.DomainError):
        tpkit.transform(lambda p: 1.0, [(0, 1)], [[0.0, 0.5, 0.4]])
    tp = tpkit.transform(lambda p: np.array([[p[0], 1.0]]), [(0, 1)], 5)
    with pytest.raises(ex.DomainError):
        tp.evaluate([2.0])
    with pytest.raises(ex.InvalidInputError):
        tpkit.hull(tp, "round")
    with pytest.raises(ex.InvalidInputError):
        tpkit.transform(lambda p: 1.0, [(0, 1)], 5, mask="sometimes")
    with pytest.raises(ex.InvalidInputError):
        tpkit.models.aeroelastic_wing(no_such_parameter=1.0)
    with pytest.raises(ex.InvalidInputError, match="grid"):
        tpkit.transform(lambda p: np.exp(3 * p[0] * p[1]), [(0, 1), (0, 1)], [3, 30])


def test_infeasible_lmis_are_a_status_not_an_exception():
    A = np.array([[[1.0, 0.0], [0.0, -1.0]]])
    B = np.array([[[0.0], [1.0]]])
    C = np.array([[[1.0, 0.0]]])
    s = tpkit.state_feedback(A, B, 0.0)
    assert not s.success and s.status == "Infeasible" and s.controller_gains is None
    with pytest.raises(ex.SolverError):
        s.ensure_success()


def test_every_error_is_a_tpkit_error_or_the_users_own():
    assert issubclass(ex.ShapeError, ex.TpkitError) and issubclass(ex.ShapeError, ValueError)
    assert issubclass(ex.ModelEvaluationError, ArithmeticError)


def test_a_callable_error_keeps_its_type_and_gains_a_note_with_the_point():
    def f(P):
        if (P[:, 0] > 0.75).any():
            raise ValueError("no data beyond 0.75")
        return P[:, :1, None] * np.ones((1, 1, 1))

    with pytest.raises(ValueError, match="no data beyond 0.75") as e:
        tpkit.transform(f, [(0.0, 1.0)], 11, vectorized=True, shape=(1, 1), mask="none")
    notes = getattr(e.value, "__notes__", [])
    assert any(n.startswith("tpkit: raised by the model at p = [") for n in notes), notes
    # The point named is one that fails on its own, not the first point of a batch.
    p = float(notes[-1].split("[")[1].split("]")[0])
    assert p > 0.75, notes
