"""Any reference in the loop (issue #19): slewopt.reference, simulate --reference, the export."""

import contextlib
import io
import math
import re
from pathlib import Path

import numpy as np
import pytest

import slewopt
from slewopt.cli.main import main
from slewopt.design.sweeps import mu_max_batch
from slewopt.loop.laws import Gains
from slewopt.problem.units import to_display
from slewopt.references.response import final_states, open_loop_response
from slewopt.sweep.errors import SweepSpecError
from slewopt.sweep.jobs import check_options

TAMU = Path(__file__).resolve().parents[2] / "problems" / "tamu1991.toml"


@pytest.fixture(scope="module")
def problem():
    return slewopt.load_problem(TAMU)


def _cli(*args) -> str:
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        assert main([str(a) for a in args]) == 0
    return out.getvalue()


def test_simulate_reference_torque_shaped_is_todays_law_ii(problem):
    # the default (make_reference's own torque-shaped profile) against the spec's, built by
    # slewopt.reference and flown as a given profile: the same numbers to the last digit
    text = _cli("simulate", TAMU, "--law", "II", "--reference", "torque-shaped")
    default = slewopt.simulate(problem, "II")
    assert text.strip() == default.summary()
    assert re.search(r"overshoot \[deg\] +1\.027\n", text)  # today's law II (README)
    ideal = slewopt.simulate(problem, "exact", ideal=True, modes=3, duration=8)
    given = slewopt.simulate(problem, "exact", ideal=True, modes=3, duration=8,
                             reference="torque-shaped")
    assert given.to_dict() == ideal.to_dict()
    np.testing.assert_array_equal(given.arrays["theta"], ideal.arrays["theta"])


def test_every_designed_reference_ends_at_rest_on_the_target(problem):
    m = problem.maneuver
    for spec in ("torque-shaped:alpha=0.1", "bang-bang", "versine", "zv", "zvd", "zvdd", "ei"):
        ref = slewopt.reference(problem, spec, modes=3, elements=8)
        # law II's rigid reference: the design inertia, at rest on the target
        assert ref.rigid.inertia == problem.design_inertia
        assert ref.rigid.states(ref.tf + 1.0) == pytest.approx((m.final, 0.0, 0.0))
        # Eq 20's: the design model's rigid mode brought to rest on the target by its torque
        modal = ref.modal
        x = final_states(modal, [ref.flexible])[0]
        rigid_angle = x[0] * float(modal.Phi[:, 0] @ modal.model.slewed)
        assert rigid_angle == pytest.approx(m.final, rel=1e-9), spec
        assert abs(x[modal.n_modes]) < 1e-9  # its rigid rate
        assert ref.peak_torque == pytest.approx(to_display(m.torque_limit, "ozf*in"))
    assert math.isinf(ref.peak_rate)  # a shaped bang-bang jumps
    assert slewopt.reference(problem, "zvd", modes=3, elements=8).name == "bang-bang+ZVD"


def test_frontier_reference_keeps_its_rate_and_mu_is_fig_7s(problem):
    ref = slewopt.reference(problem, "frontier:rate=2000", modes=3, elements=8)
    assert ref.data["certified"] is True and ref.spec == "frontier:rate=2000"
    assert ref.peak_rate == pytest.approx(2000.0, rel=1e-9)
    # the rate-limited optimum is slower than the plain one
    assert ref.tf > slewopt.reference(problem, "mintime", modes=3, elements=8).tf
    k = 1.0 / to_display(1.0, problem.units.torque)
    g = np.array([3000 * k, 800 * k, 0.0])
    _, mu, top = ref.mu(g)
    # independently: Fig 7's closed-form batch on the same model and profile
    other = mu_max_batch(ref.modal, [ref.rigid], g, problem.beam_inertia)[0]
    assert top == pytest.approx(other, rel=1e-6) and top == mu.max()


def test_a_1khz_csv_of_the_torque_flies_as_law_ii_does(problem, tmp_path):
    ref = slewopt.reference(problem, "torque-shaped", modes=2, elements=8)
    path = ref.save_csv(tmp_path / "ts.csv", rate=1000.0)
    kw = {"ideal": True, "modes": 2, "elements": 8, "duration": 9.0}
    base = slewopt.simulate(problem, "II", **kw)
    flown = slewopt.simulate(problem, "II", reference=path, **kw)
    assert flown.data["reference"] == str(path)
    assert abs(flown.data["overshoot_deg"] - base.data["overshoot_deg"]) < 1e-3
    assert abs(flown.data["settling_time_s"] - base.data["settling_time_s"]) < 0.01
    assert abs(flown.data["mu_max_deg_s"] - base.data["mu_max_deg_s"]) < 1e-3


def test_mintime_flown_open_loop_on_its_model_ends_at_rest(problem):
    ref = slewopt.reference(problem, "mintime", modes=2)
    eps = ref.data["terminal_error"]
    assert ref.data["certified"] and 0 < eps < 1e-8
    sim = slewopt.simulate(problem, "II", reference="mintime", modes=2, open_loop=True,
                           ideal=True, duration=5.0)
    assert abs(sim.data["residual_angle_deg"]) < 1e-6
    # the energy of a state error of eps relative to the target state, in modal coordinates:
    # 0.5 (dv^2 + w^2 dq^2) <= 0.5 (1 + w_max^2) (eps |x_f|)^2
    modal = sim.run.modal
    xf = modal.rest_state(problem.maneuver.final)
    bound = 0.5 * (1 + float(np.max(modal.omega)) ** 2) * (eps * np.linalg.norm(xf)) ** 2
    energy = sim.data["residual_energy"] / to_display(1.0, sim.units["residual_energy"])
    assert energy <= bound
    # against what a reference designed for another inertia would leave
    bang = slewopt.reference(problem, "bang-bang", modes=2)
    assert modal.energy(final_states(modal, [bang.rigid])[0]) > 1e6 * bound


def test_the_export_reads_back_as_a_file_reference(problem, tmp_path):
    pd = pytest.importorskip("pandas")
    ref = slewopt.reference(problem, "torque-shaped", modes=3, elements=8)
    path = ref.save_csv(tmp_path / "ref.csv")  # the loop's 75 Hz
    table = pd.read_csv(path)
    assert list(table.columns[:6]) == ["time [s]", "torque [ozf*in]", "torque_rate [ozf*in/s]",
                                       "theta_rigid [deg]", "rate_rigid [deg/s]",
                                       "torque_flexible [ozf*in]"]
    assert "tip_deflection_flexible [in]" in table.columns
    t = table["time [s]"].to_numpy()
    np.testing.assert_allclose(np.diff(t), 1 / 75.0, rtol=1e-9)
    assert t[-1] >= ref.data["tf_flexible"] > t[-2]
    k = to_display(1.0, "ozf*in")
    np.testing.assert_allclose(table["torque [ozf*in]"], ref.rigid.torque(t) * k, rtol=1e-13)
    np.testing.assert_allclose(table["theta_rigid [deg]"],
                               np.degrees(ref.rigid.states(t)[0]), rtol=1e-12)
    # the flexible columns are Eq 20's reference: the model's response to the flexible torque
    r = open_loop_response(ref.modal, ref.flexible, times=t)
    np.testing.assert_allclose(table["theta_flexible [deg]"], np.degrees(r.output("theta")),
                               rtol=1e-12)
    back = slewopt.reference(problem, path, modes=3, elements=8)
    fix = back.data["rest"]["correction_peak"] / k  # SI
    np.testing.assert_allclose(back.rigid.torque(t[:-1]), ref.rigid.torque(t[:-1]), rtol=1e-12,
                               atol=1.0001 * fix)
    assert back.data["rest"]["rate"] < 1e-7 and abs(back.data["rest"]["angle"]) < 1e-6
    # the sampling's residual is removed: exactly at rest on the target, by a tiny correction
    assert back.data["rest"]["correction_peak"] < 1e-6 * 400
    assert back.rigid.net_impulse == pytest.approx(0.0, abs=1e-12)
    assert back.rigid.angle == pytest.approx(problem.maneuver.angle, rel=1e-12)
    assert back.rigid.torque(0.0) == 0.0 and back.rigid.torques[-1] == 0.0
    assert [p.name for p in tmp_path.iterdir()] == ["ref.csv"]  # no temporary left over


def test_files_not_at_rest_or_over_the_limit_are_refused_with_the_numbers(problem, tmp_path):
    bang = slewopt.reference(problem, "bang-bang", modes=3, elements=8)
    coarse = bang.save_csv(tmp_path / "bang.csv")  # 75 Hz: the jumps smeared over a sample
    with pytest.raises(ValueError) as e:
        slewopt.reference(problem, coarse, modes=3, elements=8)
    msg = str(e.value)
    assert "\n" not in msg and "net impulse" in msg and "at most 1e-05" in msg
    ts = slewopt.reference(problem, "torque-shaped", modes=3, elements=8)
    t = np.linspace(0.0, ts.tf, 5001)
    u = ts.rigid.torque(t) * to_display(1.0, "ozf*in")
    (tmp_path / "short.csv").write_text("t,torque\n" + "".join(
        f"{a!r},{0.99 * b!r}\n" for a, b in zip(t.tolist(), u.tolist(), strict=True)))
    with pytest.raises(ValueError, match=r"angle reached 39\.6.* against the target 40 deg "
                                         r"\(-1\.00e-02 of the slew"):
        slewopt.reference(problem, tmp_path / "short.csv", modes=3, elements=8)
    (tmp_path / "big.csv").write_text("t,torque\n0,0\n1,500\n2,0\n")
    with pytest.raises(ValueError, match=r"peak torque 500 ozf\*in exceeds the torque limit 400"):
        slewopt.reference(problem, tmp_path / "big.csv", modes=3, elements=8)


def test_simulate_reference_flags_are_checked(problem, tmp_path):
    with pytest.raises(ValueError, match="--reference zvd: law I flies no reference"):
        slewopt.simulate(problem, "I", reference="zvd")
    with pytest.raises(ValueError, match=r"--alpha = 0\.1: shapes the torque-shaped and versine"):
        slewopt.simulate(problem, "II", reference="bang-bang", alpha=0.1)
    with pytest.raises(ValueError, match="give alpha once"):
        slewopt.simulate(problem, "II", reference="versine:alpha=0.1", alpha=0.1)
    with pytest.raises(ValueError, match="--save-reference: law I"):
        slewopt.simulate(problem, "I", save_reference=tmp_path / "x.csv")
    with pytest.raises(ValueError, match="--save-reference"):
        slewopt.simulate(problem, "II", save_reference=tmp_path / "x.png")
    with pytest.raises(ValueError, match="reference 'nope': unknown reference"):
        slewopt.simulate(problem, "II", reference="nope")
    with pytest.raises(ValueError, match="no such file"):
        slewopt.simulate(problem, "exact", reference=tmp_path / "none.npz")
    # law I accepts the default (it has no reference to change)
    assert "reference" not in slewopt.simulate(problem, "I", reference="torque-shaped",
                                               modes=1, elements=4, duration=2.0).data


def test_the_sweep_simulate_job_takes_a_checked_reference():
    opts = check_options("simulate", {"law": "II", "reference": "Mintime:modes=1"})
    assert opts["reference"] == "mintime:modes=1"
    assert "reference" not in check_options("simulate", {"law": "II"})  # keys unchanged
    for bad, words in (({"law": "II", "reference": "zz"}, "unknown reference"),
                       ({"law": "I", "reference": "zvd"}, "law I flies no reference"),
                       ({"law": "II", "reference": "a.csv"}, "not allowed in a sweep"),
                       ({"law": "II", "reference": 1}, "must be a reference spec")):
        with pytest.raises(SweepSpecError, match=words):
            check_options("simulate", bad)


def test_the_reference_result_follows_the_protocol(problem, tmp_path):
    ref = slewopt.reference(problem, "versine:alpha=0.15", modes=3, elements=8)
    assert ref.spec == "versine:alpha=0.15" and ref.data["parameters"] == {"alpha": 0.15}
    assert "versine" in ref.summary() and ref.to_pandas().shape == (2001, 4)
    ref.save(tmp_path / "r")
    back = slewopt.load_result(tmp_path / "r")
    assert back.to_dict() == ref.to_dict() and back.summary() == ref.summary()
    with pytest.raises(ValueError, match="loaded from a file"):
        _ = back.rigid
    assert ref.plot(tmp_path / "r.png") is not None
    g = Gains(10.0, 2.0, 0.0)
    assert ref.mu(g)[2] > 0


def test_references_the_problem_cannot_have_are_refused():
    two = Path(TAMU).with_name("two_mass.toml")
    with pytest.raises(ValueError, match=r"robust-models:uncertainty'.*stiffness is 0"):
        slewopt.reference(two, "robust-models:uncertainty", modes=1)
    with pytest.raises(ValueError, match=r"'mintime:modes=99': modes = 99: must be an integer"):
        slewopt.reference(TAMU, "mintime:modes=99", modes=2, elements=8)
    ref = slewopt.reference(two, "zv", modes=1)  # a translation problem: force, position
    assert ref.name == "bang-bang+ZV" and ref.units["peak_torque"] == "N"


def test_a_torque_shaped_umax_beyond_the_limit_is_refused():
    with pytest.raises(ValueError, match=r"umax = 500 ozf\*in exceeds the torque limit 400"):
        slewopt.reference("problems/tamu1991.toml", "torque-shaped:umax=500", modes=1,
                          elements=4)
    ok = slewopt.reference("problems/tamu1991.toml", "torque-shaped:umax=300", modes=1,
                           elements=4)
    assert ok.peak_torque == pytest.approx(300.0, rel=1e-9)
