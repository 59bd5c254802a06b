"""Robust minimum time: the two-mass robust slew against its own derivation, several plants."""

import json
import math
from pathlib import Path

import numpy as np
import pytest
import scipy.optimize

from slewopt.cli.main import main
from slewopt.model import build_model, truncate
from slewopt.model.modal import scale_frequencies
from slewopt.ocp.result import MinTimeProfile
from slewopt.ocp.robust import solve_robust
from slewopt.problem import load_problem
from slewopt.references.response import final_states

TWO_MASS = Path("problems/two_mass.toml")
W = math.sqrt(2.0)  # the two-mass flexible frequency (unit masses, unit spring)


@pytest.fixture(scope="module")
def two_mass():
    p = load_problem(TWO_MASS)
    return p, truncate(build_model(p, 20), 1)


def derived_robust_two_mass():
    """Antisymmetric 5-switch control about T/2, first half +1 on (0, t1), -1 on (t1, t2),
    +1 on (t2, T/2). In tau = t - T/2 the second half is -1 on (0, a), +1 on (a, c), -1 on
    (c, T/2), a = T/2 - t2, c = T/2 - t1. The mode's residual U(w) = int u e^{i w t} dt =
    2 i e^{i w T/2} S(w) with S(w) = int_0^{T/2} u(tau) sin(w tau) dtau; the residual and its
    w-derivative vanish iff S = S' = 0, S' = int_0^{T/2} tau u cos(w tau). Rigid: M d =
    int_0^{T/2} (T - 2 t) u(t) dt with M = 2, d = 1."""

    def pieces(z):
        t1, t2, T = z
        a, c, h = T / 2 - t2, T / 2 - t1, T / 2
        return T, [(-1.0, 0.0, a), (1.0, a, c), (-1.0, c, h)], [(1.0, 0.0, t1), (-1.0, t1, t2),
                                                                 (1.0, t2, h)]

    def eqs(z):
        T, second, first = pieces(z)
        S = sum(s * (math.cos(W * x) - math.cos(W * y)) / W for s, x, y in second)

        def xcos(x):
            return x * math.sin(W * x) / W + math.cos(W * x) / W**2

        dS = sum(s * (xcos(y) - xcos(x)) for s, x, y in second)
        rig = sum(s * (T * (y - x) - (y * y - x * x)) for s, x, y in first)
        return [S, dS, rig - 2.0]

    sol, _info, ier, msg = scipy.optimize.fsolve(eqs, [0.7, 1.7, 5.9], full_output=True,
                                                xtol=1e-13)
    assert ier == 1, msg
    return sol


def test_robust_two_mass_matches_its_derivation(two_mass):
    _p, modal = two_mass
    res = solve_robust(modal, 0.0, 1.0, 1.0)
    assert res.certified, res.reasons
    t1, t2, T = derived_robust_two_mass()
    assert res.tf == pytest.approx(T, rel=1e-9)
    sw = np.array(res.switch_times)
    assert sw.size == 5
    assert sw == pytest.approx([t1, t2, T / 2, T - t2, T - t1], abs=1e-8)
    assert sw + sw[::-1] == pytest.approx(np.full(5, res.tf), abs=1e-9)  # symmetric
    assert res.tf > res.tf_nominal > res.tf_rigid


def test_robust_residual_is_second_order_in_frequency_error(two_mass):
    _p, modal = two_mass
    inertia = 2.0
    rob = solve_robust(modal, 0.0, 1.0, 1.0)
    from slewopt.ocp.bangbang import BangBang

    def energy(sw, tf, f):
        prof = MinTimeProfile(BangBang(1.0, 1, tuple(sw), tf), inertia)
        plant = scale_frequencies(modal, f)
        return float(plant.energy(final_states(plant, [prof])[0]))

    e1 = energy(rob.switch_times, rob.tf, 1.002)
    e2 = energy(rob.switch_times, rob.tf, 1.004)
    assert e2 / e1 == pytest.approx(16.0, rel=0.05)  # residual ~ df^2: energy ~ df^4
    assert energy(rob.switch_times, rob.tf, 1.0) < 1e-20
    # the robust band is wider than the plain minimum-time slew's
    assert rob.band[0] < rob.band_nominal[0] and rob.band[1] > rob.band_nominal[1]


def test_several_plants_all_reach_rest(two_mass):
    _p, modal = two_mass
    res = solve_robust(modal, 0.0, 1.0, 1.0, derivative=False, factors=(0.9, 1.1))
    assert res.certified, res.reasons
    from slewopt.ocp.bangbang import BangBang

    prof = MinTimeProfile(BangBang(1.0, res.first_sign, res.switch_times, res.tf), 2.0)
    for f in (0.9, 1.0, 1.1):
        plant = scale_frequencies(modal, f)
        assert float(plant.energy(final_states(plant, [prof])[0])) < 1e-18
    assert res.tf > res.tf_nominal


def test_mintime_robust_command(capsys):
    assert main(["mintime", str(TWO_MASS), "--modes", "1", "--robust", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["certified"] and out["n_switches"] == 5
    assert out["model"] == "lumped"
    _t1, _t2, T = derived_robust_two_mass()
    assert out["tf"] == pytest.approx(T, rel=1e-9)
    assert main(["mintime", str(TWO_MASS), "--modes", "1", "--robust-models", "1,2"]) == 2
    assert "--robust-models" in capsys.readouterr().err
