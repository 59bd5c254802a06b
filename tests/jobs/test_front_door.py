"""The front door gives the numbers the command prints, and applies the problem file's
[experiment], [tuning] and torque-rate limit as the command does."""

import json

import numpy as np
import pytest

import slewopt
from slewopt.cli.main import main
from slewopt.design.search import Constraints
from slewopt.design.validate import NO_CONSTRAINTS, validate_design
from slewopt.jobs.mintime_variants import RateLimitedMinTime, RobustMinTime
from slewopt.loop.experiment import run_problem
from slewopt.loop.laws import Gains
from slewopt.model import build_model, truncate
from tests.jobs.conftest import TAMU, TWO_MASS

TIMING = ("seconds", "solve_seconds")


def _cli_json(capsys, *argv):
    assert main([str(a) for a in argv]) == 0
    return json.loads(capsys.readouterr().out)


def _cli_text(capsys, *argv):
    assert main([str(a) for a in argv]) == 0
    return capsys.readouterr().out.rstrip("\n")


def _drop_timing(d):
    if isinstance(d, dict):
        return {k: _drop_timing(v) for k, v in d.items() if k not in TIMING}
    if isinstance(d, list):
        return [_drop_timing(v) for v in d]
    return d


def test_simulate_is_the_command_and_flies_the_hardware_damping(capsys, results):
    """Law II on the default problem: the front door applies [experiment]'s damping as the
    command does; run_problem on the file's undamped model (what a user got before) differs."""
    res, argv = results["simulation"]
    cli = _cli_json(capsys, *argv, "--json")
    assert res.to_dict() == cli
    problem = slewopt.load_problem(TAMU)
    assert cli["damping_ratio"] == problem.experiment.damping_ratio == 0.05
    modal = truncate(build_model(problem, 8), 3)
    oz = 1.0 / slewopt.jobs.inputs.torque_scale(problem)
    raw = run_problem(problem, modal, "II", Gains(3000 / oz, 800 / oz, 0.0))
    assert raw.metrics.member(0)["residual_energy"] != pytest.approx(
        res.run.metrics.member(0)["residual_energy"], rel=1e-3)
    ideal = slewopt.simulate(TAMU, law="I", modes=2, elements=6, ideal=True)
    assert ideal.to_dict() == _cli_json(capsys, "simulate", TAMU, "--law", "I", "--modes", "2",
                                        "--elements", "6", "--ideal", "--json")
    assert ideal.data["damping_ratio"] == 0.0  # the paper's undamped model


def test_tune_and_validate_are_the_command(capsys, tm, results):
    res, argv = results["tuning"]
    cli = _cli_json(capsys, *argv, "--json")
    assert _drop_timing(res.to_dict()) == _drop_timing(cli)
    # the command's defaults live in the library: [tuning]'s bound and objective, the gain
    # box of 10x and 5x the torque limit, the [experiment] damping for search and validation
    problem = slewopt.load_problem(tm)
    u = problem.maneuver.torque_limit
    assert res.search.options["box"] == [(0.0, 10 * u), (0.0, 5 * u)]
    assert res.data["plant_damping_ratio"] == res.data["validation_damping_ratio"] == 0.02
    assert res.data["validation_constraints"] == {"max_overshoot_m": 0.5}
    assert res.data["objective"]["name"] == problem.tuning.objective
    # validate() is the validation tune runs on its winner
    val, _ = results["validation"]
    assert val.data["validation"] == res.data["validation"]
    assert val.data["gains"] == pytest.approx(res.data["gains"], rel=1e-12)
    # given gains, as `tune --gains` evaluates them
    given = slewopt.validate(tm, "0.4,1.2,0", law="I", draws=4, modes=1, elements=4)
    cli_given = _cli_json(capsys, "tune", tm, "--law", "I", "--gains", "0.4,1.2,0", "--draws",
                          "4", "--modes", "1", "--elements", "4", "--json")
    assert given.data["validation"] == cli_given["validation"]


def test_a_validation_with_nothing_to_check_is_not_a_pass(tm):
    problem = slewopt.load_problem(tm)
    assert Constraints().empty and not Constraints(max_settling=3.0).empty
    v = validate_design(problem, "I", np.array([0.4, 1.2, 0.0]), draws=3, n_flexible=1,
                        n_elements=4, duration=10.0)
    assert v.verdict == NO_CONSTRAINTS and v.fraction_meeting == {}
    rep = slewopt.validate(problem, (0.4, 1.2, 0.0), law="I", draws=3, modes=1, elements=4,
                           no_constraints=True, duration=10.0)
    assert rep.verdict == NO_CONSTRAINTS
    assert "constraints    none given" in rep.summary()


def test_min_time_is_the_command_and_honours_the_files_rate_limit(capsys, tmp_path, results):
    res, argv = results["min_time"]
    cli = _cli_json(capsys, *argv, "--json")
    assert _drop_timing(res.to_dict()) == _drop_timing(cli)
    # the classic two-mass benchmark: certified, above the rigid time 2 sqrt(2 m x / F)
    assert res.certified and res.tf > 2 * np.sqrt(2 * 1.0 / 1.0)
    limited = tmp_path / "rate.toml"
    limited.write_text(TWO_MASS.read_text().replace('force_limit = "1 N"',
                                                    'force_limit = "1 N"\n'
                                                    'force_rate_limit = "2 N/s"'))
    from_file = slewopt.min_time(limited, modes=1)
    given = results["min_time_rate_limited"][0]
    assert isinstance(from_file, RateLimitedMinTime) and from_file.certified
    assert from_file.data["rate_limit_display"] == 2.0 and from_file.data["rate_unit"] == "N/s"
    assert _drop_timing(from_file.to_dict()) == _drop_timing(given.to_dict())
    # the file's limit is the one the command solves too (the certified solver, exact switches)
    assert _drop_timing(_cli_json(capsys, "mintime", limited, "--modes", "1", "--json")) == \
        _drop_timing(from_file.to_dict())
    # the limit binds: bang-bang with ramps of 0.5 s is slower than the unlimited optimum
    assert from_file.tf > res.tf + 0.1
    du = np.diff(from_file.arrays["u"]) / np.diff(from_file.arrays["t"])
    assert np.max(np.abs(du)) <= 2.0 * (1 + 1e-6)
    # the jobs that fly references that ignore it refuse the file, naming the key
    for job in (slewopt.compare, slewopt.simulate, slewopt.tune):
        with pytest.raises(ValueError, match=r"maneuver.force_rate_limit = 2 N/s"):
            job(limited)


def test_rate_limited_and_robust_min_time_are_the_command(capsys, tmp_path, results):
    """The certified rate-limited and robust solvers behind the front door: the command prints
    exactly its JSON and its text (solve wall times apart)."""
    for kind, cls in (("min_time_rate_limited", RateLimitedMinTime),
                      ("min_time_robust", RobustMinTime)):
        res, argv = results[kind]
        assert isinstance(res, cls) and res.certified
        assert _drop_timing(res.to_dict()) == _drop_timing(_cli_json(capsys, *argv, "--json"))
        text = _cli_text(capsys, *argv).splitlines()
        assert text[:-1] == res.summary().splitlines()[:-1]
        assert text[-1].startswith("  solved in ")
    rl = results["min_time_rate_limited"][0]
    # rate-limited: bang-bang on the torque rate, the torque within its bounds, the slew
    # slower than the rigid body's closed-form rate-limited time
    du = np.diff(rl.arrays["u"]) / np.diff(rl.arrays["t"])
    assert np.all(np.isclose(np.abs(du), 2.0, rtol=1e-9) | (np.abs(du) < 1e-12))
    assert np.max(np.abs(rl.arrays["u"])) <= 1.0 + 1e-9 and rl.arrays["u"][-1] == \
        pytest.approx(0.0, abs=1e-9)
    assert rl.tf > rl.data["tf_rigid"] and rl.tf > results["min_time"][0].tf
    # robust: slower than the nominal minimum time, with a wider robustness band
    rb = results["min_time_robust"][0].data
    assert rb["tf"] > rb["tf_nominal"] == pytest.approx(results["min_time"][0].tf, rel=1e-9)
    assert rb["band"][1] - rb["band"][0] > rb["band_nominal"][1] - rb["band_nominal"][0]


def test_robust_with_a_rate_limit_is_refused(tmp_path):
    with pytest.raises(ValueError, match=r"--robust/--robust-models with --rate-limit"):
        slewopt.min_time(TWO_MASS, modes=1, rate_limit=2.0, robust=True)
    limited = tmp_path / "rate.toml"
    limited.write_text(TWO_MASS.read_text().replace('force_limit = "1 N"',
                                                    'force_limit = "1 N"\n'
                                                    'force_rate_limit = "2 N/s"'))
    with pytest.raises(ValueError, match=r"with maneuver.torque_rate_limit"):
        slewopt.min_time(limited, modes=1, robust_models="0.9,1.1")
    with pytest.raises(ValueError, match=r"\[uncertainty\] stiffness is 0"):
        slewopt.min_time(TWO_MASS, modes=1, robust_models="uncertainty")
    with pytest.raises(ValueError, match=r"--robust-models = 'a,b'"):
        slewopt.min_time(TWO_MASS, modes=1, robust_models="a,b")
    assert main(["mintime", str(TWO_MASS), "--rate-limit", "2", "--robust"]) == 2


def test_compare_and_surfaces_are_the_command(capsys, results, monkeypatch):
    """compare (the costliest job) is checked without a second computation: the command
    calls the front door with the options the flags say and prints exactly its result."""
    import slewopt.cli.compare as cli_compare

    res, argv = results["comparison"]
    calls = []

    def spy(problem, **kwargs):
        calls.append(kwargs)
        out = slewopt.jobs.comparison.ProfileComparison(res.data, res.arrays, res.live)
        calls.append(out)
        return out

    monkeypatch.setattr(cli_compare, "compare", spy)
    assert _cli_json(capsys, *argv, "--json") == res.to_dict()
    assert callable(calls[0].pop("progress"))  # stages go to stderr
    assert calls[0] == {"modes": 1, "elements": 20, "model": "fe", "alpha": None, "level": None,
                        "mintime_modes": -1, "robustness_points": 201}  # as results[] has
    assert _cli_text(capsys, *argv) == res.summary()
    monkeypatch.undo()
    # bang-bang's rigid time 2 sqrt(x I / F) with the two masses' inertia 2 kg
    assert res.data["profiles"][0]["tf"] == pytest.approx(2 * np.sqrt(1.0 * 2.0 / 1.0))
    s, argv = results["surfaces"]
    assert s.to_dict() == _cli_json(capsys, *argv, "--json")


def test_bad_front_door_input_names_the_option(tm):
    with pytest.raises(ValueError, match=r"--law = 'IV'"):
        slewopt.simulate(tm, law="IV")
    with pytest.raises(ValueError, match=r"--gains = '1,2': must be three numbers"):
        slewopt.simulate(tm, law="I", gains="1,2")
    with pytest.raises(TypeError, match="must be a Problem or the path"):
        slewopt.simulate(42)
    with pytest.raises(ValueError, match=r"--modes = -1: must be an integer >= 0"):
        slewopt.min_time(tm, modes=-1)


def test_validate_of_a_fleet_tuning_uses_its_quantile():
    """``slewopt.validate`` of a fleet-tuned design reports the quantile it was tuned for, and
    on the same seed the same out-of-sample statistic as the tuning's own validation."""
    tuned = slewopt.tune(TAMU, "II", fleet=3, quantile=0.5, modes=2, draws=8,
                         gains=[3000, 800, 0])
    again = slewopt.validate(TAMU, tuned, draws=8, modes=2)
    a = tuned.data["validation"]["out_of_sample"]
    b = again.data["validation"]["out_of_sample"]
    assert a["quantile"] == b["quantile"] == 0.5
    assert a["settling_time_s"] == b["settling_time_s"]


def test_a_design_only_objective_is_not_called_a_fleet_quantile():
    """t_f of the reference is the same on every draw: the summary does not call it a p95."""
    t = slewopt.tune(TAMU, "II", fleet=2, objective="maneuver_time", tune_umax=True, modes=2,
                     popsize=2, generations=1, draws=2)
    head = t.summary().splitlines()[0]
    assert "tuned for maneuver_time (a property of the design" in head and "p95" not in head


def test_jobs_package_names_are_the_functions_even_after_their_modules_load():
    import importlib
    import types

    import slewopt.jobs

    importlib.import_module("slewopt.jobs.frontier")  # a submodule of the same name as its job
    importlib.import_module("slewopt.jobs.reference")
    for name in ("frontier", "reference", "simulate", "min_time", "compare", "tune"):
        job = getattr(slewopt.jobs, name)
        assert callable(job) and not isinstance(job, types.ModuleType), name
