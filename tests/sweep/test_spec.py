"""Sweep specs: bad specs are clear errors naming the key; tasks and keys are what the spec
says."""

import math
from pathlib import Path

import numpy as np
import pytest

from slewopt.sweep.errors import SweepSpecError
from slewopt.sweep.spec import load_sweep


def error(write_spec, body, job="modes"):
    with pytest.raises(SweepSpecError) as exc:
        load_sweep(write_spec(body, job=job))
    return str(exc.value)


def test_unknown_problem_field_is_named(write_spec):
    msg = error(write_spec, '[axes]\n"hub.inertiax" = ["4 ozf*in*s^2"]\n')
    assert "axes.'hub.inertiax'" in msg and "unknown field 'hub.inertiax'" in msg
    assert "did you mean 'inertia'" in msg
    msg = error(write_spec, '[axes]\n"rotor.inertia" = ["4 ozf*in*s^2"]\n')
    assert "unknown field 'rotor'" in msg


def test_unit_mismatch_is_the_loaders_message_with_the_key(write_spec):
    msg = error(write_spec, '[axes]\nhub.inertia = ["4 in"]\n')
    assert "axes.'hub.inertia' = '4 in'" in msg
    assert "must be an inertia" in msg
    msg = error(write_spec, '[axes]\nhub.inertia = ["4 oz*in*s^2"]\n')
    assert "ozf" in msg  # the loader's ounce-force hint comes through
    msg = error(write_spec, '[axes]\nhub.inertia = ["4 ozf*in*s^2", "1 kg*m^2"]\n')
    assert "one unit" in msg
    msg = error(write_spec, '[axes]\n"hub.inertia" = { linspace = ["4 ozf*in*s^2", '
                '"1 kg*m^2"], num = 3 }\n')
    assert "same unit" in msg
    # a value out of the loader's range, with the loader's rule
    msg = error(write_spec, '[axes]\n"hub.inertia" = ["-1 ozf*in*s^2"]\n')
    assert "axes.'hub.inertia' = '-1 ozf*in*s^2'" in msg and ">= 0" in msg


def test_empty_axis_and_zero_draws(write_spec):
    assert "empty axis" in error(write_spec, '[axes]\n"hub.inertia" = []\n')
    msg = error(write_spec, '[axes]\n"hub.inertia" = { linspace = ["1 ozf*in*s^2", '
                '"2 ozf*in*s^2"], num = 0 }\n')
    assert "axes.'hub.inertia'.num = 0" in msg and "empty axis" in msg
    body = '[options]\nlaw = "II"\n[draws]\ncount = 0\n'
    assert "draws.count = 0: must be an integer >= 1" in error(write_spec, body, "validate")
    assert "missing table [draws]" in error(write_spec, '[options]\nlaw = "II"\n', "validate")
    assert "draws.chunk = 0" in error(write_spec, '[options]\nlaw = "II"\n[draws]\ncount = 5\n'
                                      'chunk = 0\n', "validate")
    assert "only for job = 'validate'" in error(write_spec, "[draws]\ncount = 5\n")


def test_bad_top_keys_jobs_and_options(write_spec):
    assert "unknown key; allowed" in error(write_spec, "axis = 3\n")
    assert "did you mean 'axes'" in error(write_spec, "axis = 3\n")
    msg = error(write_spec, "", job="tune")
    assert "job = 'tune'" in msg and "'mintime'" in msg and "'frontier'" in msg
    msg = error(write_spec, "[options]\nmodez = 3\n")
    assert "options.modez" in msg and "allowed: modes, elements" in msg
    assert "options.modes = 0: must be >= 1" in error(write_spec, "[options]\nmodes = 0\n")
    assert "options.modes = 'two'" in error(write_spec, '[options]\nmodes = "two"\n')
    body = '[options]\nlaw = "II"\ngains = [1, 2]\n[draws]\ncount = 2\n'
    msg = error(write_spec, body, "validate")
    assert "options.gains = [1, 2]" in msg
    assert "missing required option" in error(write_spec, "[draws]\ncount = 2\n", "validate")


def test_tasks_are_the_product_of_the_axes(write_spec):
    spec = load_sweep(write_spec(
        '[axes]\nhub.inertia = { logspace = ["1 ozf*in*s^2", "100 ozf*in*s^2"], num = 3 }\n'
        '"beams.tip_mass" = { linspace = ["0.1 ozf*s^2/in", "0.2 ozf*s^2/in"], num = 5 }\n'))
    tasks = spec.tasks()
    assert spec.n_tasks == len(tasks) == 15
    assert spec.axes[0].numbers == (1.0, 10.0, 100.0)
    np.testing.assert_allclose(spec.axes[1].numbers, np.linspace(0.1, 0.2, 5), rtol=1e-12)
    # first axis slowest; each task's problem carries its values
    assert [t.point["hub.inertia"] for t in tasks[:6]] == [1.0] * 5 + [10.0]
    assert tasks[6].problem["beams"]["tip_mass"] == "0.125 ozf*s^2/in"
    assert tasks[6].problem["hub"]["inertia"] == "10 ozf*in*s^2"
    assert len({t.key for t in tasks}) == 15
    assert spec.tasks(4) == tasks[:4]
    # keys depend on the inputs only: the same spec again gives the same keys
    assert [t.key for t in load_sweep(spec.path).tasks()] == [t.key for t in tasks]


def test_digest_follows_the_inputs_not_the_comments(write_spec):
    a = load_sweep(write_spec('[axes]\nhub.inertia = ["4 ozf*in*s^2"]\n', "a.toml"))
    b = load_sweep(write_spec('# a comment\n[axes]\n"hub.inertia" = ["4 ozf*in*s^2"]\n',
                              "b.toml"))
    c = load_sweep(write_spec('[axes]\nhub.inertia = ["5 ozf*in*s^2"]\n', "c.toml"))
    assert a.digest == b.digest != c.digest
    assert a.tasks()[0].key == b.tasks()[0].key != c.tasks()[0].key


def test_draws_are_chunked(write_spec):
    spec = load_sweep(write_spec('[options]\nlaw = "II"\n[draws]\ncount = 1001\nseed = 4\n'
                                 'chunk = 250\n', job="validate"))
    tasks = spec.tasks()
    assert len(tasks) == spec.n_tasks == math.ceil(1001 / 250)
    assert [t.draws for t in tasks] == [(0, 250, 4), (250, 500, 4), (500, 750, 4),
                                        (750, 1000, 4), (1000, 1001, 4)]
    # validate's defaults: 12 elements; modes unset, fitted in the task (6, or fewer if the
    # model has fewer)
    assert spec.options["modes"] is None and spec.options["elements"] == 12


def test_the_shipped_specs_load():
    """Every spec in problems/sweeps is valid, with the tasks its comments promise."""
    folder = Path(__file__).resolve().parents[2] / "problems" / "sweeps"
    n = {p.name: load_sweep(p).n_tasks for p in sorted(folder.glob("*.toml"))}
    assert n == {"design_study.toml": 100, "frontier_study.toml": 3,
                 "law2_validation.toml": 400}
