"""Minimum-time rigid-body reorientation (slewopt.ocp.rigid_body, slewopt.min_time on a
rigid-body problem): the Betts and Bilimoria-Wie benchmarks, an exact single-axis limit, an
independent re-simulation and the result protocol."""

import json
import math
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import slewopt
from slewopt.cli.main import main
from slewopt.jobs.rigid_body import RigidMinTime
from slewopt.ocp.rigid_body import (
    RigidBodySlew,
    eigenaxis_time,
    quaternion_error,
    solve_rigid_min_time,
)

ROOT = Path(__file__).resolve().parents[2]
BETTS = ROOT / "problems" / "betts_reorientation.toml"
BW = ROOT / "problems" / "bilimoria_wie.toml"
BETTS_TF = 28.6304077  # Betts (2010), after Fleming, Sekhavat & Ross (2008)


def _radau_resimulation(inertia, umax, start, durations, signs):
    """Terminal state of the arcs flown by SciPy's Radau (not the code's DOP853), restarted
    at every switch; written here from Euler's equations and the quaternion kinematics."""
    J = np.asarray(inertia, float)
    x = np.concatenate([start, np.zeros(3)])

    def rhs(_t, x, u):
        b, w = x[:4], x[4:]
        bd = 0.5 * np.array([-b[1:] @ w, *(b[0] * w + np.cross(b[1:], w))])
        return np.concatenate([bd, np.linalg.solve(J, u - np.cross(w, J @ w))])

    t = 0.0
    for d, s in zip(durations, signs, strict=True):
        x = solve_ivp(rhs, (t, t + d), x, method="Radau", rtol=1e-12, atol=1e-14,
                      args=(s * umax,)).y[:, -1]
        t += d
    return x


@pytest.fixture(scope="module")
def betts():
    return slewopt.min_time(BETTS)


def test_betts_benchmark_matches_the_published_minimum_time(betts):
    d = betts.to_dict()
    assert isinstance(betts, RigidMinTime)
    assert d["verified"], d["reasons"]
    # within 1e-6 relative of the published value (the bar); it is 4.1e-8 below it,
    # so a drift of five times that fails too
    assert abs(d["tf"] / BETTS_TF - 1) < 2e-7
    assert d["tf_error_estimate"] < 1e-8
    assert d["terminal_angle_error"] < 1e-8 and d["terminal_rate_error"] < 1e-8
    assert d["sign_agreement"] and d["hamiltonian"] < 1e-6
    # the eigenaxis bang-bang slew about x (a principal axis): 2 sqrt(theta I1 / u)
    assert d["tf_eigenaxis"] == pytest.approx(2 * math.sqrt(math.radians(150) * 5621 / 50),
                                              rel=1e-12)
    # the best of several starts; the other starts' optima are reported, worse
    assert d["local_optima"][0] == pytest.approx(d["tf"], rel=1e-9)
    assert all(t >= d["tf"] * (1 - 1e-9) for t in d["local_optima"])
    assert [len(s) for s in d["switch_times"]] == [1, 2, 2]


def test_betts_solution_reaches_the_target_in_an_independent_resimulation(betts):
    p = slewopt.load_problem(BETTS)
    x = _radau_resimulation(p.inertia, p.torque_limit, p.start, betts.arrays["durations"],
                            betts.arrays["signs"])
    assert quaternion_error(p.target, x[:4]) < 1e-8
    assert np.max(np.abs(x[4:])) < 1e-8
    # the torques stay on their bounds: bang-bang on every axis
    assert np.allclose(np.abs(betts.arrays["u"]), 50.0)


def test_betts_result_protocol(betts, tmp_path):
    text = betts.summary()
    assert "verified" in text and "28.63040" in text and "eigenaxis" in text
    betts.save(tmp_path / "betts")
    back = slewopt.load_result(tmp_path / "betts")
    assert back.to_dict() == betts.to_dict() and back.summary() == text
    assert set(betts.table()) == {"t", "u1", "u2", "u3"}


def test_bilimoria_wie_benchmark_through_the_command_line(capsys):
    code = main(["mintime", str(BW), "--starts", "2", "--json"])
    out = capsys.readouterr().out
    assert code == 0
    d = json.loads(out)
    eig = 2 * math.sqrt(math.pi)  # unit inertia and torque, 180 deg: the eigenaxis slew
    assert d["tf_eigenaxis"] == pytest.approx(eig, rel=1e-12)
    assert d["verified"], d["reasons"]
    assert d["tf"] < 0.92 * eig  # at least 8 % shorter (Bilimoria & Wie 1993: not eigenaxis)
    # the published optimum is about 3.243 (about 8.5 % below the eigenaxis time)
    assert d["tf"] == pytest.approx(3.243, abs=1e-3)
    assert d["terminal_angle_error"] < 1e-8 and d["terminal_rate_error"] < 1e-8
    # the symmetric body's solution is symmetric in time: axis 1 switches at tf / 2
    assert d["switch_times"][0] == pytest.approx([d["tf"] / 2], rel=1e-9)


def test_single_axis_limit_is_the_rigid_bang_bang():
    """Only axis 1 actuated: (w2, w3) = 0 is invariant under Euler's equations
    (I2 w2' = (I3 - I1) w3 w1 = 0 when w3 = 0, and likewise w3), so the slew about x is the
    double integrator I1 theta'' = u1, |u1| <= u, whose minimum time is 2 sqrt(theta I1 / u)
    with one switch at half time; the other way round (2 pi - theta) is the other local
    optimum, 2 sqrt((2 pi - theta) I1 / u)."""
    th = math.radians(100)
    slew = RigidBodySlew([5621.0, 4547.0, 2364.0], [50.0, 0.0, 0.0], [1, 0, 0, 0],
                         [math.cos(th / 2), math.sin(th / 2), 0, 0])
    exact = 2 * math.sqrt(th * 5621 / 50)
    assert eigenaxis_time(slew) == pytest.approx(exact, rel=1e-14)
    r = solve_rigid_min_time(slew, mesh=20, starts=2)
    assert r.verified, r.reasons
    assert r.tf == pytest.approx(exact, rel=1e-10)
    assert r.switch_times[0] == pytest.approx([exact / 2], rel=1e-9)
    assert r.switch_times[1].size == r.switch_times[2].size == 0
    assert r.local_optima[1] == pytest.approx(2 * math.sqrt((2 * math.pi - th) * 5621 / 50),
                                              rel=1e-9)


def test_quaternion_error_treats_q_and_minus_q_alike():
    q = np.array([math.cos(0.3), math.sin(0.3), 0.0, 0.0])
    assert quaternion_error(q, -q) == pytest.approx(0.0, abs=1e-15)
    assert quaternion_error([1, 0, 0, 0], q) == pytest.approx(0.6, rel=1e-14)


@pytest.mark.parametrize("kwargs, message", [
    ({"modes": 2}, "--modes: not for a rigid-body problem"),
    ({"rate_limit": 10.0}, "--rate-limit: not for a rigid-body problem"),
    ({"mesh": 5}, "--mesh = 5: must be an integer in [10, 2000]"),
    ({"starts": 0}, "--starts = 0: must be an integer in [1, 50]"),
])
def test_min_time_refuses_bad_arguments_for_a_rigid_body(kwargs, message):
    with pytest.raises(ValueError) as exc:
        slewopt.min_time(BW, **kwargs)
    assert message in str(exc.value)


def test_other_commands_refuse_a_rigid_body_problem(capsys):
    assert main(["compare", str(BW)]) == 2
    assert "a rigid-body problem (kind = 'rigid-body'); only mintime takes one" in \
        capsys.readouterr().err
    with pytest.raises(ValueError, match="only mintime takes one"):
        slewopt.compare(BW)
    with pytest.raises(ValueError, match="--starts: only for a rigid-body problem"):
        slewopt.min_time(ROOT / "problems" / "tamu1991.toml", starts=2)


def test_simulate_flies_eq4_on_the_betts_problem(capsys):
    """Eq 4 regulates the attitude error target^* beta to the identity; the default A puts
    the initial attitude torque A |q| (1 + q.q) at the 50 N m limit (q = tan 75 deg)."""
    code = main(["simulate", str(BETTS), "--law", "eq4", "--json"])
    d = json.loads(capsys.readouterr().out)
    assert code == 0
    q = math.tan(math.radians(75))
    assert d["A"] == pytest.approx(50 / (q * (1 + q * q)), rel=1e-12)
    assert d["lyapunov_non_increasing"] and d["lyapunov_rate_error"] < 1e-8
    assert d["final_error_deg"] < 1e-6 and d["settling_time"] is not None
    assert max(d["peak_torque"]) <= 50 * (1 + 1e-9)


def test_simulate_on_a_rigid_body_refuses_what_it_cannot_fly(capsys):
    assert main(["simulate", str(BW), "--law", "eq4"]) == 2
    assert "Rodrigues parameters of Eq 4 are infinite" in capsys.readouterr().err
    assert main(["simulate", str(BW), "--law", "II"]) == 2
    assert "a rigid-body problem flies one of eq4, quaternion" in capsys.readouterr().err
    assert main(["simulate", str(ROOT / "problems" / "two_mass.toml"), "--law", "eq4"]) == 2
    assert "only for a rigid-body problem" in capsys.readouterr().err
    assert main(["simulate", str(BW), "--law", "quaternion", "--gains", "1,-2"]) == 2
    assert "--gains = '1,-2': must be A,k or A,k1,k2,k3" in capsys.readouterr().err
    assert main(["simulate", str(BW), "--law", "quaternion", "--ideal"]) == 2
    assert "--ideal: not for a rigid-body problem" in capsys.readouterr().err
