"""The reference vocabulary (issue #19): spec texts and piecewise-linear torque tables."""

import itertools

import numpy as np
import pytest

from slewopt.references.spec import (
    CLOSED_LOOP_REFERENCES,
    REFERENCE_NAMES,
    ReferenceSpec,
    parse_reference_spec,
)
from slewopt.references.tabulated import (
    PiecewiseLinearProfile,
    at_rest,
    read_torque_table,
    rest_errors,
)
from slewopt.references.torque_shaped import BangBangProfile


@pytest.mark.parametrize("text, name, params, canonical", [
    ("torque-shaped", "torque-shaped", {}, "torque-shaped"),
    (" Torque-Shaped : umax=300, alpha=0.1 ", "torque-shaped", {"alpha": 0.1, "umax": 300.0},
     "torque-shaped:alpha=0.1,umax=300"),
    ("versine:alpha=0", "versine", {"alpha": 0.0}, "versine:alpha=0"),
    ("zvdd", "zvdd", {}, "zvdd"),
    ("mintime:model=exact,modes=3", "mintime", {"modes": 3, "model": "exact"},
     "mintime:modes=3,model=exact"),
    ("frontier:rate=4000", "frontier", {"rate": 4000.0}, "frontier:rate=4000"),
    ("robust-models:uncertainty,modes=2", "robust-models", {"modes": 2},
     "robust-models:uncertainty,modes=2"),
])
def test_specs_parse_to_their_canonical_text(text, name, params, canonical):
    s = parse_reference_spec(text)
    assert s.name == name
    assert dict(s.params) == params
    assert s.text == canonical
    assert parse_reference_spec(s.text) == s  # the canonical text parses back


def test_files_and_the_catalogue():
    s = parse_reference_spec("runs/measured torque.CSV")
    assert s.is_file and s.path == "runs/measured torque.CSV" and s.text == s.path
    assert parse_reference_spec("file:a.npz").path == "a.npz"
    assert parse_reference_spec(s) is s
    assert len(CLOSED_LOOP_REFERENCES) == 8
    assert all(parse_reference_spec(n).name in REFERENCE_NAMES for n in CLOSED_LOOP_REFERENCES)
    assert ReferenceSpec("mintime", (("modes", 2),)).get("modes") == 2


@pytest.mark.parametrize("text, words", [
    ("bangbang", ["unknown reference 'bangbang'", "torque-shaped[:alpha=A,umax=U]"]),
    ("torque-shaped:beta=1", ["unknown parameter 'beta'", "alpha, umax"]),
    ("torque-shaped:alpha=0.3", ["alpha = '0.3'", "[0, 0.25]"]),
    ("torque-shaped:alpha=nan", ["alpha = 'nan'", "[0, 0.25]"]),
    ("torque-shaped:umax=-4", ["umax = '-4'", "> 0", "torque unit"]),
    ("torque-shaped:alpha", ["'alpha' is not key=value"]),
    ("mintime:modes=1.5", ["modes = '1.5'", "integer >= 0"]),
    ("mintime:model=lumpy", ["model = 'lumpy'", "fe, exact"]),
    ("robust:modes=0", ["modes = '0'", "integer >= 1"]),
    ("zv:alpha=0.1", ["unknown parameter 'alpha'", "no parameters"]),
    ("frontier", ["frontier needs rate="]),
    ("frontier:rate=1,rate=2", ["rate given twice"]),
    ("robust-models", ["needs where its plants come from", "uncertainty"]),
    ("file:torque.txt", [".csv or .npz"]),
    ("", ["empty"]),
])
def test_bad_specs_are_one_line_errors_naming_the_spec(text, words):
    with pytest.raises(ValueError) as e:
        parse_reference_spec(text)
    msg = str(e.value)
    assert "\n" not in msg and f"reference {text!r}" in msg
    for w in words:
        assert w in msg


def test_piecewise_linear_states_are_the_exact_integrals():
    # a trapezoid: ramp up over 1 s to 2 N m, hold 1 s, ramp down to -2 over 2 s, ... rest
    t = np.array([0.5, 1.5, 2.5, 4.5, 5.5, 6.5])
    u = np.array([0.0, 2.0, 2.0, -2.0, -2.0, 0.0])
    j = 4.0
    p = PiecewiseLinearProfile(t, u, j, start=0.3)
    assert p.tf == 6.5 and p.u_max == 2.0
    assert p.net_impulse == pytest.approx(0.0, abs=1e-15)
    # momentum at 2.5 s: 1 (ramp) + 2 (hold) = 3 N m s; angle: integral of the momentum
    # independently, by a fine trapezoid rule on the interpolated torque
    tt = np.linspace(0.0, 6.5, 650_001)
    uu = np.interp(tt, t, u, left=0.0, right=0.0)
    h = np.concatenate([[0.0], np.cumsum(0.5 * (uu[1:] + uu[:-1]) * np.diff(tt))])
    th = np.concatenate([[0.0], np.cumsum(0.5 * (h[1:] + h[:-1]) * np.diff(tt))])
    pick = np.searchsorted(tt, [1.0, 2.5, 3.7, 6.0])
    ang, rate, acc = p.states(tt[pick])
    np.testing.assert_allclose(rate, h[pick] / j, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(ang - 0.3, th[pick] / j, rtol=1e-8)
    np.testing.assert_allclose(acc, uu[pick] / j, rtol=1e-12)
    assert p.angle == pytest.approx(th[-1] / j, rel=1e-8)
    assert p.states(10.0) == (0.3 + p.angle, 0.0, 0.0)
    assert p.states(0.2) == (0.3, 0.0, 0.0) and p.torque(0.2) == 0.0
    # the segments start at 0 (a zero lead) and tile [0, tf]; they are the torque
    segs = p.segments()
    assert segs[0].t0 == 0.0 and segs[-1].t1 == p.tf
    assert all(a.t1 == b.t0 for a, b in itertools.pairwise(segs))
    s = next(x for x in segs if x.t0 <= 3.7 < x.t1)
    assert float(s(3.7)) == pytest.approx(float(p.torque(3.7)), rel=1e-12)


def test_a_sampled_bang_bang_reads_back_and_is_judged_by_its_rest_errors(tmp_path):
    bang = BangBangProfile(1.0, 2.0, 3.0)
    t = np.linspace(0.0, bang.tf, 4001)
    u = bang.torque(t)
    f = tmp_path / "b.csv"
    rows = [f"{float(a) * 1000!r},{float(b)!r},7\n" for a, b in zip(t, u, strict=True)]
    f.write_text("time [ms],torque [N*m],other\n" + "".join(rows))
    tr, ur = read_torque_table(f, "ozf*in")
    np.testing.assert_allclose(tr, t, rtol=1e-12)
    np.testing.assert_array_equal(ur, u)  # the header's unit, not the default one
    p = PiecewiseLinearProfile(tr, ur, 3.0)
    e_rate, e_angle = rest_errors(p, 1.0)
    # independently: the interpolated torque integrated twice on a fine grid
    tt = np.linspace(0.0, bang.tf, 400_001)
    uu = np.interp(tt, t, u)
    h = np.concatenate([[0.0], np.cumsum(0.5 * (uu[1:] + uu[:-1]) * np.diff(tt))])
    th = np.concatenate([[0.0], np.cumsum(0.5 * (h[1:] + h[:-1]) * np.diff(tt))])
    assert e_rate == pytest.approx(abs(h[-1]) / np.max(np.abs(h)), rel=1e-6)
    assert e_angle == pytest.approx(th[-1] / 3.0 - 1.0, rel=1e-4)
    assert e_rate > 1e-4  # a bang-bang's jumps, sampled, do not end at rest
    np.savez(tmp_path / "b.npz", t=t, u=u)
    _, un = read_torque_table(tmp_path / "b.npz", "N*m")
    np.testing.assert_array_equal(un, u)


@pytest.mark.parametrize("text, words", [
    ("tau,torque\n0,1\n1,0\n", ["no time column", "'tau', 'torque'"]),
    ("t,thrust\n0,1\n1,0\n", ["no torque column"]),
    ("t,u\n0,1\n2,0\n1,0\n", ["not strictly increasing", "row 4", "t = 1 s after 2 s"]),
    ("t,u\n0,1\nnan,0\n", ["time nan at row 3"]),
    ("t,u\n0,1\n1,nan\n", ["torque nan at row 3"]),
    ("t,u\n0,1\n1,x\n", ["row 3", "must be numbers"]),
    ("t [furlong],u\n0,1\n1,0\n", ["time column"]),
    ("t,u\n0,1\n", ["1 sample(s)"]),
])
def test_bad_tables_are_one_line_errors(tmp_path, text, words):
    f = tmp_path / "x.csv"
    f.write_text(text)
    with pytest.raises(ValueError) as e:
        read_torque_table(f, "N*m")
    msg = str(e.value)
    assert "\n" not in msg and f"reference {str(f)!r}" in msg
    for w in words:
        assert w in msg
    with pytest.raises(ValueError, match="no such file"):
        read_torque_table(tmp_path / "none.csv", "N*m")


def test_at_rest_removes_a_small_residual_exactly_and_leaves_the_ends():
    t = np.linspace(0.0, 2.0, 41)
    u = np.sin(np.pi * t) * (1.0 + 1e-4 * t)  # a sine slew, slightly off rest
    p = PiecewiseLinearProfile(t, u, 0.5)
    target = 2.0 / np.pi / 0.5 * (1 - 1e-5)  # int int sin(pi t) = 2 / pi
    fixed, peak = at_rest(p, target)
    assert rest_errors(p, target)[0] > 1e-6
    assert fixed.net_impulse == pytest.approx(0.0, abs=1e-14)
    assert fixed.angle == pytest.approx(target, rel=1e-13)
    assert fixed.torques[0] == u[0] and fixed.torques[-1] == u[-1]
    assert peak == pytest.approx(np.max(np.abs(fixed.torques - u)))
    assert 0 < peak < 5e-3  # the size of the residual it removes
