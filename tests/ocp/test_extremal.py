"""The costate route to minimum time (:mod:`slewopt.ocp.extremal`) and its certificate.

Independent answers: the two-mass closed form (3 symmetric switches), the rigid-body time (a
lower bound of every truncation; equal to the optimum when the rigid bang-bang leaves the mode at
rest), the ordering of truncations (each one's modes are a subset of the next's), the exact
characteristic-equation frequencies against the finite elements as they are refined, and
deliberately wrong switch structures (a pair missing, a pair extra).
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from slewopt.cli.main import main
from slewopt.model import build_model, exact_modal_model, modal_model, truncate
from slewopt.model.exact import coupled_frequencies
from slewopt.ocp import solve_min_time
from slewopt.ocp.bangbang import BangBang, propagate
from slewopt.ocp.certificate import certify
from slewopt.ocp.extremal import extremal_min_time, switching_function, switching_zeros
from slewopt.ocp.solve import modal_continuation
from slewopt.problem import load_problem

PROBLEMS = "/work/main/problems"


@pytest.fixture(scope="module")
def tamu():
    return load_problem(f"{PROBLEMS}/tamu1991.toml")


@pytest.fixture(scope="module")
def chain(tamu):
    """The costate continuation of the 20-element model up to 4 flexible modes."""
    m = tamu.maneuver
    modal = truncate(build_model(tamu, 20), 4)
    return modal, modal_continuation(modal, m.start, m.angle, m.torque_limit)


def _sub(modal, k, angle):
    """The first k flexible modes of a modal model (the modes decouple): A, b, x0, xf."""
    idx = np.concatenate([np.arange(k + 1), modal.n_modes + np.arange(k + 1)])
    return (np.asarray(modal.A)[np.ix_(idx, idx)], np.asarray(modal.B[:, 0])[idx],
            modal.rest_state(0.0)[idx], modal.rest_state(angle)[idx])


def test_tf_nondecreasing_with_modes_and_bounded_by_rigid(tamu, chain):
    modal, steps = chain
    m = tamu.maneuver
    tf_rigid = 2 * math.sqrt(tamu.structure.total_inertia * m.angle / m.torque_limit)
    tfs = np.array([s[0].tf for s in steps])
    assert tfs[0] == pytest.approx(tf_rigid, rel=1e-12)
    assert np.all(np.diff(tfs) > 0)
    for k, (bang, lam, _) in enumerate(steps[1:], start=1):
        A, b, x0, xf = _sub(modal, k, m.angle)
        cert = certify(A, b, x0, xf, bang, costate=lam)
        assert cert.certified, (k, cert.reasons)
        # undamped: the optimum is symmetric about tf / 2
        ts = np.array(bang.switch_times)
        np.testing.assert_allclose(ts + ts[::-1], bang.tf, atol=1e-9 * bang.tf)


def two_mass_exact(d=1.0, u=1.0, m=2.0, w=2.0**0.5):
    """Symmetric 3-switch optimum of the two-mass benchmark: with tau the distance of the outer
    switches from tf / 2 = T, the mode returns to rest iff 1 - 2 cos(w tau) + cos(w T) = 0, and
    the rigid transfer needs T^2 = 2 tau^2 + m d / u."""
    from scipy.optimize import brentq

    def T(tau):
        return math.sqrt(2 * tau**2 + m * d / u)

    def f(tau):
        return 1 - 2 * math.cos(w * tau) + math.cos(w * T(tau))

    grid = np.linspace(1e-6, 3.0, 3001)
    vals = [f(x) for x in grid]
    i = next(k for k in range(len(grid) - 1) if vals[k] * vals[k + 1] < 0)
    tau = brentq(f, grid[i], grid[i + 1], xtol=1e-15)
    return 2 * T(tau), (T(tau) - tau, T(tau), T(tau) + tau)


def test_two_mass_closed_form_from_rigid_costate():
    """From the rigid body's costate, the search finds the 3-switch closed form by itself."""
    p = load_problem(f"{PROBLEMS}/two_mass.toml")
    modal = truncate(build_model(p), 1)
    steps = modal_continuation(modal, 0.0, 1.0, 1.0)
    tf, switches = two_mass_exact()
    bang = steps[-1][0]
    assert bang.tf == pytest.approx(tf, rel=1e-12)
    np.testing.assert_allclose(bang.switch_times, switches, rtol=1e-11)


def test_certificate_rejects_missing_and_extra_switch_pair(tamu, chain):
    modal, steps = chain
    m = tamu.maneuver
    k = 3
    A, b, x0, xf = _sub(modal, k, m.angle)
    bang, lam, _ = steps[k]
    assert certify(A, b, x0, xf, bang, costate=lam).certified
    ts = list(bang.switch_times)
    # a pair missing (the middle switch and its neighbour): no costate can make it extremal
    missing = bang.with_times(ts[:3] + ts[5:], bang.tf)
    assert missing.first_sign == bang.first_sign
    cert = certify(A, b, x0, xf, missing)
    assert not cert.certified
    assert any("target is missed" in r for r in cert.reasons)
    cert = certify(A, b, x0, xf, missing, costate=lam)
    assert any("zeros without a switch" in r for r in cert.reasons)
    # a pair extra inside the first arc: the optimum's costate does not vanish there
    extra = bang.with_times([0.3, 0.31, *ts], bang.tf)
    cert = certify(A, b, x0, xf, extra, costate=lam)
    assert not cert.certified
    assert any("does not change sign" in r for r in cert.reasons)
    assert any("target is missed" in r for r in cert.reasons)
    # ... nor does a reconstructed one: sigma cannot vanish at 10 switches and H = 0 together
    cert = certify(A, b, x0, xf, extra)
    assert not cert.certified
    assert any("do" in r and "vanish" in r for r in cert.reasons)


def test_switching_zeros_sees_a_pair_between_grid_points():
    """sigma = cos(w tau) - c with c just below 1 has pairs of zeros 2 acos(c) / w apart,
    far closer than the grid spacing; all must be found, and no others."""
    w = 2 * np.pi
    A = np.array([[0.0, 1.0, 0.0], [-w**2, 0.0, 0.0], [0.0, 0.0, 0.0]])
    b = np.array([1.0, 0.0, 1.0])  # expm(A tau) b = (cos w tau, -w sin w tau, 1)
    c = 1 - 1e-9
    lam = np.array([1.0, 0.0, -c])
    tf = 3.2
    _, z, slopes = switching_zeros(A, b, lam, tf, 397)  # spacing 8e-3, pairs 1.4e-5 apart
    half = math.acos(c) / w
    expect = np.sort(np.concatenate([[half]] + [[k - half, k + half] for k in (1, 2, 3)]))
    tau = np.sort(tf - expect)
    np.testing.assert_allclose(np.sort(z), tau, atol=1e-12)
    assert np.all(np.abs(slopes) > 0)
    _, s, _ = switching_function(A, b, lam, tf, 397)
    assert np.all(s[:-1] < 0)  # the grid itself never sees the positive bumps


def test_degenerate_two_mass_certified_by_its_bound():
    """Displacement pi^2: the rigid half-period is one period of the mode, so the rigid
    bang-bang leaves it at rest; tf equals the rigid-body bound, which proves it optimal."""
    p = load_problem(f"{PROBLEMS}/two_mass.toml")
    d = math.pi**2
    modal = truncate(build_model(p), 1)
    res = solve_min_time(modal, 0.0, d, 1.0)
    tf_rigid = 2 * math.sqrt(2.0 * d)
    assert res.certified, res.reasons
    assert res.tf == pytest.approx(tf_rigid, rel=1e-12)
    assert res.switch_times == pytest.approx((tf_rigid / 2,), rel=1e-12)
    assert res.certificate.argument == "rigid-body lower bound"
    # the costate is not unique (1 switch for 4 states), but one of the family is extremal:
    # Pontryagin certifies it too, without the bound
    bang = BangBang(1.0, 1, (tf_rigid / 2,), tf_rigid)
    x0, xf = modal.rest_state(0.0), modal.rest_state(d)
    assert np.allclose(propagate(modal.A, modal.B, x0, bang), xf, atol=1e-12)
    cert = certify(modal.A, modal.B, x0, xf, bang)
    assert cert.certified, cert.reasons
    assert cert.costate_rank < 4 and cert.argument == "Pontryagin"
    # a displacement a little off: the bound no longer holds and the answer is slower
    off = solve_min_time(modal, 0.0, 1.05 * d, 1.0)
    assert off.certified and off.tf > 2 * math.sqrt(2.0 * 1.05 * d) * (1 + 1e-6)


def test_exact_and_fine_fe_models_agree(tamu):
    """Exact frequencies and hub participations; the FE minimum time converges to the exact
    model's as the elements are refined (frequencies converge as h^4)."""
    m = tamu.maneuver
    n = 2
    ex = exact_modal_model(tamu.structure, n)
    np.testing.assert_allclose(ex.omega[1:], coupled_frequencies(tamu.structure, n),
                               rtol=1e-14)
    tf_ex = solve_min_time(ex, m.start, m.angle, m.torque_limit, method="costate").tf
    errs = []
    for ne in (3, 6, 12):
        fe = truncate(build_model(tamu, ne), n)
        np.testing.assert_allclose(fe.B[:, 0], ex.B[:, 0], rtol=5e-2 if ne == 3 else 5e-3)
        errs.append(abs(solve_min_time(fe, m.start, m.angle, m.torque_limit,
                                       method="costate").tf - tf_ex))
    assert errs[0] > 12 * errs[1] > 144 * errs[2]  # about h^4, like the frequencies
    assert errs[-1] < 1e-7 * tf_ex


def test_modal_model_helper_and_errors(tamu):
    assert modal_model(tamu, 2, "exact").model.info["exact_modes"] == 2
    fe = modal_model(tamu, 2, "fe", 8)
    assert "exact_modes" not in fe.model.info and fe.model.info["n_elements"] == 8
    with pytest.raises(ValueError, match="--model = 'fem'"):
        modal_model(tamu, 2, "fem")
    lumped = load_problem(f"{PROBLEMS}/two_mass.toml")
    assert modal_model(lumped, 1, "exact").n_modes == 2


def test_cli_json_names_model_and_switch_count(capsys):
    code = main(["mintime", f"{PROBLEMS}/tamu1991.toml", "--modes", "1", "--model", "exact",
                 "--json"])
    assert code == 0
    d = json.loads(capsys.readouterr().out)
    for key in ("tf", "tf_rigid", "switch_times", "terminal_error", "certified",
                "solve_seconds", "model", "n_switches"):
        assert key in d
    assert d["model"] == "exact" and d["n_switches"] == len(d["switch_times"]) == 3
    assert d["certified"] is True


def test_extremal_from_an_lp_costate(tamu):
    """Without a continuation: a fixed-grid LP dual seeds the search (no structure given)."""
    from slewopt.ocp.gridlp import lp_costate

    m = tamu.maneuver
    modal = truncate(build_model(tamu, 20), 2)
    A, b = modal.A, modal.B[:, 0]
    x0, xf = modal.rest_state(0.0), modal.rest_state(m.angle)
    _, lam0 = lp_costate(A, b, x0, xf, m.torque_limit, 3.894, 2000)
    bang, lam, _ = extremal_min_time(A, b, x0, xf, m.torque_limit, lam0, 3.894)
    ref = solve_min_time(modal, 0.0, m.angle, m.torque_limit)
    assert bang.tf == pytest.approx(ref.tf, rel=1e-11)
    assert bang.n_switches == 5 and certify(A, b, x0, xf, bang, costate=lam).certified

