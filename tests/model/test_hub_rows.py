"""The hub rows of a modal model against its own outputs."""

import numpy as np
import pytest

from slewopt.model.fem import build_hub_beam_model
from slewopt.model.lumped import build_lumped_model
from slewopt.model.modal import hub_rows, truncate
from slewopt.problem.spec import LumpedStructure


def _output(modal, name, x, u):
    i = modal.output_index(name)
    return x @ modal.C[i] + modal.D[i, 0] * u


def _check(modal, angle_name, has_rq):
    rng = np.random.default_rng(3)
    x, u = rng.standard_normal(modal.n_states), float(rng.standard_normal())
    rows = hub_rows(modal)
    for r in (rows.theta, rows.rate, rows.rq):
        assert r.shape == (modal.n_states,)
        assert not r.flags.writeable
    scale = np.max(np.abs(x))
    np.testing.assert_allclose(rows.theta @ x, _output(modal, angle_name, x, u), rtol=1e-12,
                               atol=1e-12 * scale)
    np.testing.assert_allclose(rows.rate @ x, _output(modal, "rate", x, u), rtol=1e-12,
                               atol=1e-12 * scale)
    q, qd = modal.physical(x)
    np.testing.assert_allclose(rows.theta @ x, q @ modal.model.slewed, rtol=1e-12)
    np.testing.assert_allclose(rows.rate @ x, qd @ modal.model.slewed, rtol=1e-12)
    if has_rq:
        np.testing.assert_allclose(rows.rq @ x + rows.d_rq * u,
                                   _output(modal, "root_quantity", x, u), rtol=1e-12)
        assert rows.d_rq != 0.0
    else:
        assert "root_quantity" not in modal.output_names
        assert not np.any(rows.rq) and rows.d_rq == 0.0


def test_hub_beam_rows_match_outputs(tamu):
    modal = truncate(build_hub_beam_model(tamu, 6), 3)
    _check(modal, "theta", has_rq=True)


@pytest.mark.parametrize("n_flexible", [0, 2])
def test_lumped_rows_match_outputs(n_flexible):
    K = np.array([[1.0, -1.0, 0.0], [-1.0, 2.0, -1.0], [0.0, -1.0, 1.0]])
    s = LumpedStructure(np.diag([1.0, 0.5, 2.0]), K, [1.0, 0.0, 0.0], [1.0, 0.0, 0.0])
    modal = truncate(build_lumped_model(s), n_flexible)
    _check(modal, "position", has_rq=False)
