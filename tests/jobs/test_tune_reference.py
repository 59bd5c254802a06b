"""tune / validate --reference SPEC: gains (and the family's knob) for any reference (#19)."""

from pathlib import Path

import numpy as np
import pytest

import slewopt
from slewopt.loop.experiment import plant_problem
from slewopt.problem import load_problem
from slewopt.references.versine import VersineProfile

TAMU = Path(__file__).resolve().parents[2] / "problems" / "tamu1991.toml"
KW = {"modes": 2, "elements": 6, "duration": 9.0, "draws": 4, "popsize": 2, "generations": 1}
VAL = {"modes": 2, "elements": 6, "duration": 9.0, "draws": 4}


def test_torque_shaped_spec_is_the_default():
    a = slewopt.tune(TAMU, "II", **KW)
    b = slewopt.tune(TAMU, "II", reference="torque-shaped", **KW)
    assert a.data["gains"] == b.data["gains"] and a.data["validation"] == b.data["validation"]
    c = slewopt.tune(TAMU, "II", reference="torque-shaped:alpha=0.1", gains="3000,800,0", **KW)
    d = slewopt.tune(TAMU, "II", alpha=0.1, gains="3000,800,0", **KW)
    assert c.data["validation"] == d.data["validation"] and c.data["alpha"] == 0.1


def test_versine_keeps_its_alpha_knob():
    res = slewopt.tune(TAMU, "II", reference="versine", tune_alpha=True, **KW)
    a, u = res.data["alpha"], res.data["u_max"]
    assert 0 <= a <= 0.24 and res.data["reference_family"] == "versine"
    m = load_problem(TAMU).maneuver
    p = plant_problem(load_problem(TAMU))
    tf = VersineProfile(m.angle, m.torque_limit, p.design_inertia, a, m.start).tf
    assert res.data["metrics"]["maneuver_time_s"] == pytest.approx(tf, rel=1e-12)
    assert u == pytest.approx(400.0)
    # the validation flew the winning versine, not a torque-shaped profile of the same alpha
    val = slewopt.validate(TAMU, res, **VAL)
    assert val.data["validation"] == res.data["validation"]
    ts = slewopt.validate(TAMU, res.data["gains"], alpha=a, **VAL)
    assert ts.data["validation"] != res.data["validation"]


def test_other_references_tune_the_gains_only():
    res = slewopt.tune(TAMU, "II", reference="zv", **KW)
    assert res.data["reference"] == "zv" and res.data["alpha"] is None
    assert res.data["reference_tf_s"] == pytest.approx(3.9745, abs=1e-3)
    assert res.data["metrics"]["mu_max_deg_s"] > 0
    assert "zv, t_f 3.97" in res.summary()
    again = slewopt.validate(TAMU, res, **VAL)
    given = slewopt.validate(TAMU, res.data["gains"], reference="zv", **VAL)
    assert again.data["validation"] == res.data["validation"] == given.data["validation"]
    plain = slewopt.validate(TAMU, res.data["gains"], **VAL)
    assert not np.array_equal(plain.arrays["validation_settling_time"],
                              given.arrays["validation_settling_time"])


@pytest.mark.parametrize("kw, match", [
    ({"law": "I", "reference": "zv"}, "law I regulates to a fixed point"),
    ({"reference": "zv", "tune_alpha": True}, "--tune-alpha: only for the torque-shaped"),
    ({"reference": "zv", "alpha": 0.1}, "--alpha: shape the torque-shaped"),
    ({"reference": "versine:alpha=0.1", "alpha": 0.2}, "give the reference's shape once"),
    ({"reference": "zv:alpha=1"}, "reference 'zv:alpha=1'"),
])
def test_bad_reference_options(kw, match):
    law = kw.pop("law", "II")
    with pytest.raises(ValueError, match=match) as err:
        slewopt.tune(TAMU, law, **kw, **KW)
    assert "\n" not in str(err.value)
