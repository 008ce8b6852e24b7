import numpy as np
import pytest

import tpkit


@pytest.fixture(scope="session")
def wing_cno():
    """The wing's CNO TP model on a coarse grid (even size: no node at v = 0)."""
    tp = tpkit.transform(tpkit.models.aeroelastic_wing(), [(14, 25), (-0.1, 0.1), (-2.5, 2.5), (-2.5, 2.5)], 22)
    return tp.hull("cno")


@pytest.fixture(scope="session")
def wing_design(wing_cno):
    A, B, C = tpkit.vertex_systems(wing_cno, 4, 1, C=np.eye(2, 4))
    s = tpkit.output_feedback(A, B, C, 1.5, 4.5, initial_state_bound=float(np.hypot(0.01, 0.1)))
    assert s.success
    return A, B, C, s
