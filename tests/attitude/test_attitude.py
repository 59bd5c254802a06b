"""Rigid-body attitude laws of Junkins, Rahman & Bang (1991), Eqs 1-4, and the quaternion law."""

import math

import numpy as np
import pytest
import scipy.integrate
from scipy.spatial.transform import Rotation

from slewopt.attitude import (
    QuaternionLaw,
    RigidBody,
    RodriguesLaw,
    angular_acceleration,
    axis_angle_to_quaternion,
    axis_angle_to_rodrigues,
    closed_loop_lyapunov_rate,
    lyapunov,
    lyapunov_rate,
    principal_angle,
    quaternion_rates,
    quaternion_to_axis_angle,
    quaternion_to_rodrigues,
    rodrigues_rates,
    rodrigues_to_axis_angle,
    rodrigues_to_quaternion,
    rotation_matrix,
    simulate_attitude,
)

BODY = RigidBody((10.0, 15.0, 20.0))
A = 5.0
K = (7.0, 10.0, 14.0)
SKEW = np.array([1.0, 2.0, -1.5]) / math.sqrt(1.0 + 4.0 + 2.25)
TUMBLE = np.array([0.3, -0.2, 0.4])
DEG = math.pi / 180.0


def _integrate(rhs, y0, t_end, t_eval):
    sol = scipy.integrate.solve_ivp(rhs, (0.0, t_end), y0, method="DOP853", rtol=1e-12,
                                    atol=1e-13, t_eval=t_eval)
    assert sol.success
    return sol.y.T


def _random_quaternions(rng, n):
    beta = rng.normal(size=(n, 4))
    return beta / np.linalg.norm(beta, axis=1, keepdims=True)


# ---------------------------------------------------------------------------------------------
# kinematics and dynamics, independently of any law
# ---------------------------------------------------------------------------------------------


def test_rotation_matrix_matches_scipy_hamilton_convention():
    rng = np.random.default_rng(0)
    beta = _random_quaternions(rng, 20)
    expected = Rotation.from_quat(beta, scalar_first=True).as_matrix()
    np.testing.assert_allclose(rotation_matrix(beta), expected, atol=1e-14)
    q = quaternion_to_rodrigues(beta)
    np.testing.assert_allclose(rotation_matrix(q), expected, atol=1e-12)


def test_kinematics_sign_convention_constant_body_rate():
    """For a constant body rate the attitude is R(t) = R(0) exp([w t x]) (body-fixed axis)."""
    beta0 = axis_angle_to_quaternion(SKEW, 30.0 * DEG)
    w = np.array([0.4, -0.3, 0.2])
    t = np.linspace(0.0, 2.0, 9)  # |w| t <= 1.08 rad: stays below 180 deg for Rodrigues
    R_expected = (Rotation.from_quat(beta0, scalar_first=True)
                  * Rotation.from_rotvec(t[:, None] * w)).as_matrix()

    beta = _integrate(lambda _t, y: quaternion_rates(y, w), beta0, t[-1], t)
    np.testing.assert_allclose(rotation_matrix(beta), R_expected, atol=1e-10)
    np.testing.assert_allclose(np.linalg.norm(beta, axis=1), 1.0, atol=1e-12)

    q = _integrate(lambda _t, y: rodrigues_rates(y, w), quaternion_to_rodrigues(beta0), t[-1], t)
    np.testing.assert_allclose(rotation_matrix(q), R_expected, atol=1e-10)


def test_rodrigues_rates_component_form_of_eq2():
    rng = np.random.default_rng(1)
    q, w = rng.normal(size=(2, 50, 3))
    qw = np.sum(q * w, axis=1)
    expected = 0.5 * np.column_stack([
        w[:, 0] - w[:, 1] * q[:, 2] + w[:, 2] * q[:, 1] + q[:, 0] * qw,
        w[:, 1] - w[:, 2] * q[:, 0] + w[:, 0] * q[:, 2] + q[:, 1] * qw,
        w[:, 2] - w[:, 0] * q[:, 1] + w[:, 1] * q[:, 0] + q[:, 2] * qw,
    ])
    np.testing.assert_allclose(rodrigues_rates(q, w), expected, rtol=1e-14, atol=1e-14)


def test_rodrigues_and_quaternion_rates_agree_by_the_chain_rule():
    rng = np.random.default_rng(2)
    beta = _random_quaternions(rng, 50)
    w = rng.normal(size=(50, 3))
    db = quaternion_rates(beta, w)
    dq_chain = (db[:, 1:] * beta[:, :1] - beta[:, 1:] * db[:, :1]) / beta[:, :1] ** 2
    np.testing.assert_allclose(rodrigues_rates(quaternion_to_rodrigues(beta), w), dq_chain,
                               rtol=1e-9, atol=1e-9)


def test_euler_equations_component_form_of_eq1():
    rng = np.random.default_rng(3)
    w, u = rng.normal(size=(2, 40, 3))
    I1, I2, I3 = BODY.inertia
    expected = np.column_stack([
        ((I2 - I3) * w[:, 1] * w[:, 2] + u[:, 0]) / I1,
        ((I3 - I1) * w[:, 2] * w[:, 0] + u[:, 1]) / I2,
        ((I1 - I2) * w[:, 0] * w[:, 1] + u[:, 2]) / I3,
    ])
    np.testing.assert_allclose(angular_acceleration(BODY, w, u), expected, rtol=1e-14)


def test_torque_free_motion_conserves_energy_and_momentum():
    body = RigidBody((3.0, 5.0, 7.0))
    beta0 = axis_angle_to_quaternion(SKEW, 40.0 * DEG)
    w0 = np.array([0.2, 1.5, 0.3])  # near the unstable intermediate axis: a strong tumble
    t = np.linspace(0.0, 30.0, 301)

    def rhs(_t, y):
        return np.concatenate([quaternion_rates(y[:4], y[4:]), angular_acceleration(body, y[4:])])

    y = _integrate(rhs, np.concatenate([beta0, w0]), t[-1], t)
    beta, w = y[:, :4], y[:, 4:]
    assert np.ptp(w[:, 1]) > 1.0  # it really tumbles
    T = body.kinetic_energy(w)
    H = body.angular_momentum(w)
    np.testing.assert_allclose(T, T[0], rtol=1e-10)
    np.testing.assert_allclose(np.linalg.norm(H, axis=1), np.linalg.norm(H[0]), rtol=1e-10)
    # the inertial angular momentum vector is constant: pins the signs of Eq 1 and Eq 2 together
    H_N = np.einsum("nij,nj->ni", rotation_matrix(beta), H)
    np.testing.assert_allclose(H_N, np.broadcast_to(H_N[0], H_N.shape), atol=1e-9)


def test_axisymmetric_torque_free_body_rate_precesses_analytically():
    It, I3 = 4.0, 9.0
    body = RigidBody((It, It, I3))
    w0 = np.array([0.7, -0.2, 1.3])
    t = np.linspace(0.0, 10.0, 51)
    w = _integrate(lambda _t, y: angular_acceleration(body, y), w0, t[-1], t)
    lam = (It - I3) * w0[2] / It
    perp = (w0[0] + 1j * w0[1]) * np.exp(-1j * lam * t)
    np.testing.assert_allclose(w[:, 0], perp.real, atol=1e-10)
    np.testing.assert_allclose(w[:, 1], perp.imag, atol=1e-10)
    np.testing.assert_allclose(w[:, 2], w0[2], atol=1e-12)


# ---------------------------------------------------------------------------------------------
# Eq 3: dU/dt along arbitrary motions
# ---------------------------------------------------------------------------------------------


def _fd_rate(body, law, attitude, w, u, sign=None, h=1e-6):
    """Central difference of U along the motion direction (x', w') under the torque u."""
    rates = rodrigues_rates if attitude.shape[-1] == 3 else quaternion_rates
    dx, dw = rates(attitude, w), angular_acceleration(body, w, u)
    up = lyapunov(body, law, attitude + h * dx, w + h * dw, sign)
    dn = lyapunov(body, law, attitude - h * dx, w - h * dw, sign)
    return (up - dn) / (2.0 * h)


def test_eq3_rodrigues_identity_for_arbitrary_torque():
    rng = np.random.default_rng(10)
    n = 40
    law = RodriguesLaw(A=rng.uniform(0.5, 5.0), k=(1.0, 2.0, 3.0))
    for _ in range(3):
        body = RigidBody(rng.uniform(1.0, 20.0, size=3))
        q = 1.5 * rng.normal(size=(n, 3))
        w = rng.normal(size=(n, 3))
        u = 10.0 * rng.normal(size=(n, 3))  # unrelated to the law
        qq = np.sum(q * q, axis=1)
        eq3 = np.sum(w * (u + law.A * q * (1.0 + qq)[:, None]), axis=1)
        fd = _fd_rate(body, law, q, w, u)
        np.testing.assert_allclose(fd, eq3, rtol=1e-6, atol=1e-6)
        np.testing.assert_allclose(lyapunov_rate(body, law, q, w, u), eq3, rtol=1e-13)


@pytest.mark.parametrize("normalize", [True, False])
def test_quaternion_lyapunov_rate_for_arbitrary_torque(normalize):
    rng = np.random.default_rng(11)
    n = 40
    law = QuaternionLaw(A=2.5, k=K, shortest=False)
    body = RigidBody(rng.uniform(1.0, 20.0, size=3))
    beta = rng.normal(size=(n, 4))  # the identity does not need |beta| = 1
    if normalize:
        beta /= np.linalg.norm(beta, axis=1, keepdims=True)
    w = rng.normal(size=(n, 3))
    u = 10.0 * rng.normal(size=(n, 3))
    expected = np.sum(w * (u + law.A * beta[:, 1:]), axis=1)
    np.testing.assert_allclose(_fd_rate(body, law, beta, w, u), expected, rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(lyapunov_rate(body, law, beta, w, u), expected, rtol=1e-13)


def test_shortest_quaternion_lyapunov_rate_with_switching_sign():
    rng = np.random.default_rng(12)
    n = 40
    law = QuaternionLaw(A=2.5, k=K)
    beta = _random_quaternions(rng, n)
    beta = beta[np.abs(beta[:, 0]) > 1e-3]
    w = rng.normal(size=(beta.shape[0], 3))
    u = rng.normal(size=w.shape)
    s = np.sign(beta[:, 0])
    np.testing.assert_array_equal(law.sign(beta), s)
    expected = np.sum(w * (u + law.A * s[:, None] * beta[:, 1:]), axis=1)
    np.testing.assert_allclose(_fd_rate(BODY, law, beta, w, u), expected, rtol=1e-6, atol=1e-6)
    # on the unit sphere U = 0.5 w^T I w + 2 A (1 - |beta0|)
    np.testing.assert_allclose(lyapunov(BODY, law, beta, w),
                               BODY.kinetic_energy(w) + 2 * law.A * (1 - np.abs(beta[:, 0])),
                               rtol=1e-12)


@pytest.mark.parametrize("law", [RodriguesLaw(A, K), QuaternionLaw(A, K)])
def test_eq4_closed_loop_rate_is_minus_sum_k_w2(law):
    rng = np.random.default_rng(13)
    w = rng.normal(size=(30, 3))
    att = rng.normal(size=(30, 3)) if isinstance(law, RodriguesLaw) else _random_quaternions(
        rng, 30)
    u = law.torque(att, w)
    expected = -(K[0] * w[:, 0] ** 2 + K[1] * w[:, 1] ** 2 + K[2] * w[:, 2] ** 2)
    np.testing.assert_allclose(lyapunov_rate(BODY, law, att, w, u), expected, rtol=1e-12)
    np.testing.assert_allclose(closed_loop_lyapunov_rate(law, w), expected, rtol=1e-14)
    np.testing.assert_allclose(_fd_rate(BODY, law, att, w, u), expected, rtol=1e-6, atol=1e-6)


# ---------------------------------------------------------------------------------------------
# closed-loop simulations
# ---------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def rodrigues_run():
    """150 deg about a skew axis with an initial tumble, Rodrigues law."""
    return simulate_attitude(BODY, RodriguesLaw(A, K), axis_angle_to_rodrigues(SKEW, 150 * DEG),
                             TUMBLE, 40.0, n_points=4001)


@pytest.mark.parametrize("kind", ["rodrigues", "quaternion"])
def test_closed_loop_energy_balance_to_integration_accuracy(kind, rodrigues_run):
    if kind == "rodrigues":
        run = rodrigues_run
    else:
        run = simulate_attitude(BODY, QuaternionLaw(A, K),
                                axis_angle_to_quaternion(SKEW, 150 * DEG), TUMBLE, 40.0,
                                n_points=4001)
    scale = np.max(np.abs(run.dUdt_analytic))
    np.testing.assert_allclose(run.dUdt, run.dUdt_analytic, rtol=0, atol=1e-12 * scale)
    # U(t) - U(0) = -int_0^t sum k w^2 dt, with U from the integrated state; the quadrature is
    # Simpson on h and 2h, Richardson-extrapolated, at every fourth sample
    fine = scipy.integrate.cumulative_simpson(run.dUdt_analytic, x=run.t, initial=0.0)[::4]
    coarse = scipy.integrate.cumulative_simpson(run.dUdt_analytic[::2], x=run.t[::2],
                                                initial=0.0)[::2]
    dissipated = fine + (fine - coarse) / 15.0
    np.testing.assert_allclose(run.U[::4] - run.U[0], dissipated, rtol=0, atol=2e-8 * run.U[0])


def test_rodrigues_large_maneuver_u_never_increases_and_comes_to_rest(rodrigues_run):
    run = rodrigues_run
    assert run.representation == "rodrigues"
    assert np.degrees(run.angle[0]) == pytest.approx(150.0)
    assert np.all(np.diff(run.U) <= 1e-12 * run.U[0])
    assert run.U[-1] < 1e-10 * run.U[0]
    assert run.error_angle[-1] < 1e-4
    assert np.max(np.abs(run.w[-1])) < 1e-5
    assert np.max(np.abs(run.u[-1])) < 1e-3
    # |q|^2 <= U(0)/A: the motion stays away from the 180 deg singularity
    assert np.max(np.sum(run.attitude**2, axis=1)) <= run.U[0] / A * (1 + 1e-12)


def test_rodrigues_law_brakes_before_180_deg():
    """Tumbling towards 180 deg, the Rodrigues law stops the body short, with a huge torque."""
    beta0 = axis_angle_to_quaternion(SKEW, 170 * DEG)
    run = simulate_attitude(BODY, RodriguesLaw(A, K), beta0, 1.0 * SKEW, 20.0, n_points=2001)
    assert np.max(run.angle) < math.pi
    assert np.max(np.abs(run.u)) > 1000.0
    assert np.all(np.diff(run.U) <= 1e-12 * run.U[0])


@pytest.mark.parametrize(
    ("angle_deg", "w0", "crosses"),
    [(179.0, np.zeros(3), False), (190.0, np.zeros(3), False), (190.0, TUMBLE, False),
     (170.0, 1.0 * SKEW, True)],
    ids=["179deg", "190deg", "190deg-tumble", "170deg-through-180"],
)
def test_quaternion_law_large_maneuver_to_rest(angle_deg, w0, crosses):
    law = QuaternionLaw(A, K)
    run = simulate_attitude(BODY, law, axis_angle_to_quaternion(SKEW, angle_deg * DEG), w0, 60.0,
                            n_points=1201)
    assert run.representation == "quaternion"
    assert np.degrees(run.angle[0]) == pytest.approx(angle_deg)
    assert np.all(np.diff(run.U) <= 1e-12 * run.U[0])
    assert run.U[-1] < 1e-10 * run.U[0]
    assert run.error_angle[-1] < 1e-5
    assert np.max(np.abs(run.w[-1])) < 1e-6
    assert run.norm_drift < 1e-9
    np.testing.assert_allclose(np.linalg.norm(run.quaternion, axis=1), 1.0, atol=1e-15)
    np.testing.assert_allclose(run.dUdt, run.dUdt_analytic, atol=1e-12 * run.U[0])
    # shortest path: the body ends at beta = +1 if it stays below 180 deg, else at beta = -1
    ends_at = -1.0 if (angle_deg > 180.0 or crosses) else 1.0
    assert run.quaternion[-1, 0] == pytest.approx(ends_at, abs=1e-10)
    assert bool(run.switch_times) == crosses
    if crosses:  # went through the Rodrigues singularity without trouble
        assert np.max(run.angle) > math.pi
        assert np.max(np.abs(run.u)) < 20.0


def test_smooth_quaternion_law_unwinds():
    beta0 = axis_angle_to_quaternion(SKEW, 190 * DEG)
    runs = {shortest: simulate_attitude(BODY, QuaternionLaw(A, K, shortest=shortest), beta0,
                                        np.zeros(3), 60.0, n_points=601)
            for shortest in (False, True)}
    unwound, short = runs[False], runs[True]
    assert np.all(np.diff(unwound.U) <= 1e-12 * unwound.U[0])
    assert unwound.quaternion[-1, 0] == pytest.approx(1.0, abs=1e-10)  # rotated back by 190 deg
    assert short.quaternion[-1, 0] == pytest.approx(-1.0, abs=1e-10)  # onward by 170 deg
    assert np.max(unwound.error_angle) == pytest.approx(math.pi, abs=0.03)  # passed 180 deg
    assert np.all(np.diff(short.error_angle) <= 1e-12)
    assert unwound.U[0] > short.U[0]


def test_hysteresis_switches_late_and_u_still_decreases():
    h = 0.1
    law = QuaternionLaw(A, K, hysteresis=h)
    run = simulate_attitude(BODY, law, axis_angle_to_quaternion(SKEW, 170 * DEG), 1.5 * SKEW,
                            60.0, n_points=3001)
    assert len(run.switch_times) == 1
    before = run.t < run.switch_times[0]
    assert np.min(run.sign[before] * run.quaternion[before, 0]) < -0.5 * h  # kept the old sign
    assert np.min(run.sign * run.quaternion[:, 0]) >= -h - 1e-9
    assert np.all(np.diff(run.U) <= 1e-12 * run.U[0])
    j = np.searchsorted(run.t, run.switch_times[0])
    assert run.U[j - 1] - run.U[j] > 4 * A * h  # the jump of the hybrid U at the switch
    assert run.quaternion[-1, 0] == pytest.approx(-1.0, abs=1e-10)


def test_rodrigues_and_quaternion_kinematics_agree_along_a_trajectory(rodrigues_run):
    """Re-integrate the Rodrigues-law closed loop in Euler parameters and convert back."""
    law = rodrigues_run.law
    idx = slice(None, None, 200)
    t = rodrigues_run.t[idx]
    q0 = rodrigues_run.attitude[0]

    def rhs(_t, y):
        beta, w = y[:4], y[4:]
        u = law.torque(quaternion_to_rodrigues(beta), w)
        return np.concatenate([quaternion_rates(beta, w), angular_acceleration(BODY, w, u)])

    y = _integrate(rhs, np.concatenate([rodrigues_to_quaternion(q0), TUMBLE]), t[-1], t)
    np.testing.assert_allclose(quaternion_to_rodrigues(y[:, :4]), rodrigues_run.attitude[idx],
                               atol=1e-8)
    np.testing.assert_allclose(y[:, 4:], rodrigues_run.w[idx], atol=1e-8)
    np.testing.assert_allclose(rodrigues_run.quaternion, rodrigues_to_quaternion(
        rodrigues_run.attitude), rtol=1e-15)
    np.testing.assert_allclose(principal_angle(rodrigues_run.quaternion), rodrigues_run.angle,
                               atol=1e-12)


# ---------------------------------------------------------------------------------------------
# conversions
# ---------------------------------------------------------------------------------------------


def test_conversions_round_trip():
    rng = np.random.default_rng(20)
    axis = rng.normal(size=(25, 3))
    angle = rng.uniform(0.0, 0.99 * math.pi, size=25)
    e = axis / np.linalg.norm(axis, axis=1, keepdims=True)
    beta = axis_angle_to_quaternion(axis, angle)
    q = axis_angle_to_rodrigues(axis, angle)
    np.testing.assert_allclose(q, e * np.tan(angle / 2)[:, None], rtol=1e-12)
    np.testing.assert_allclose(rodrigues_to_quaternion(q), beta, atol=1e-14)
    np.testing.assert_allclose(quaternion_to_rodrigues(-beta), q, rtol=1e-12)  # sign-invariant
    for ax, ang in (quaternion_to_axis_angle(beta), rodrigues_to_axis_angle(q)):
        np.testing.assert_allclose(ax, e, atol=1e-12)
        np.testing.assert_allclose(ang, angle, atol=1e-12)
    np.testing.assert_allclose(principal_angle(q), angle, atol=1e-12)
    np.testing.assert_allclose(principal_angle(-beta), 2 * math.pi - angle, atol=1e-12)
    ax0, ang0 = quaternion_to_axis_angle(np.array([1.0, 0.0, 0.0, 0.0]))
    np.testing.assert_array_equal(ax0, [1.0, 0.0, 0.0])
    assert ang0 == 0.0
    with pytest.raises(ValueError, match="singular"):
        quaternion_to_rodrigues([0.0, 1.0, 0.0, 0.0])


# ---------------------------------------------------------------------------------------------
# validation
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("make", "match"),
    [
        (lambda: RigidBody((1.0, -2.0, 3.0)), r"RigidBody\.inertia = \(1\.0, -2\.0, 3\.0\).*> 0"),
        (lambda: RigidBody((1.0, 2.0)), r"RigidBody\.inertia"),
        (lambda: RigidBody((1.0, math.nan, 3.0)), r"RigidBody\.inertia.*finite"),
        (lambda: RodriguesLaw(0.0, K), r"RodriguesLaw\.A = 0\.0: must be .*> 0"),
        (lambda: RodriguesLaw(-1.0, K), r"RodriguesLaw\.A = -1\.0"),
        (lambda: RodriguesLaw(A, (1.0, 0.0, 1.0)), r"RodriguesLaw\.k = \(1\.0, 0\.0, 1\.0\)"),
        (lambda: RodriguesLaw(True, K), r"RodriguesLaw\.A = True"),
        (lambda: QuaternionLaw(math.inf, K), r"QuaternionLaw\.A = inf"),
        (lambda: QuaternionLaw(A, -3.0), r"QuaternionLaw\.k = -3\.0"),
        (lambda: QuaternionLaw(A, K, hysteresis=1.0),
         r"QuaternionLaw\.hysteresis = 1\.0.*\[0, 1\)"),
        (lambda: QuaternionLaw(A, K, shortest="yes"), r"QuaternionLaw\.shortest = 'yes'"),
        (lambda: simulate_attitude(BODY, RodriguesLaw(A, K), [0.1, 0, 0], np.zeros(3), 0.0),
         r"t_end = 0\.0"),
        (lambda: simulate_attitude(BODY, QuaternionLaw(A, K), [1.0, 0.1, 0, 0], np.zeros(3), 1.0),
         r"attitude0 .*unit norm"),
        (lambda: simulate_attitude(BODY, RodriguesLaw(A, K), [0.0, 1.0, 0, 0], np.zeros(3), 1.0),
         r"attitude0 .*180 deg"),
        (lambda: simulate_attitude(BODY, RodriguesLaw(A, K), [0.1, 0.2], np.zeros(3), 1.0),
         r"attitude0"),
        (lambda: simulate_attitude(BODY, RodriguesLaw(A, K), [0.1, 0, 0], np.zeros(2), 1.0),
         r"w0"),
        (lambda: simulate_attitude(BODY, RodriguesLaw(A, K), [0.1, 0, 0], np.zeros(3), 1.0,
                                   t_eval=[0.0, 2.0]), r"t_eval"),
        (lambda: lyapunov(BODY, QuaternionLaw(A, K), [0.1, 0, 0], np.zeros(3)), r"last dim"),
        (lambda: QuaternionLaw(A, K).torque([1.0, 0, 0, 0], np.zeros(3), sign=0.0), r"sign"),
    ],
)
def test_validation_errors(make, match):
    with pytest.raises(ValueError, match=match):
        make()


def test_scalar_gains_broadcast_and_laws_are_hashable():
    law = RodriguesLaw(2, 3)
    assert law.k == (3.0, 3.0, 3.0) and law.A == 2.0
    assert RigidBody(4.0).inertia == (4.0, 4.0, 4.0)
    assert hash(QuaternionLaw(A, K)) == hash(QuaternionLaw(A, list(K)))
