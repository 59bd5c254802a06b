"""One sweep on every backend (serial, a 2-process pool, a 2-worker Dask LocalCluster) gives
bit-identical results; Monte Carlo draws do not depend on the chunking; a failing task is
recorded with its reason."""

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from slewopt.design.robust import perturbed_problem
from slewopt.loop.experiment import plant_problem, run_problem
from slewopt.loop.laws import Gains
from slewopt.model import build_model, truncate
from slewopt.problem.load import load_problem
from slewopt.problem.units import to_display
from slewopt.sweep.engine import run_task, run_tasks
from slewopt.sweep.jobs import draw_factors, noise_seed
from slewopt.sweep.spec import load_sweep

TAMU = Path(__file__).resolve().parents[2] / "problems" / "tamu1991.toml"

GRID = """[options]
modes = 2
elements = 4
[axes]
hub.inertia = ["4 ozf*in*s^2", "40 ozf*in*s^2"]
"beams.tip_mass" = { linspace = ["0.1 ozf*s^2/in", "0.2 ozf*s^2/in"], num = 2 }
"""
MC = """[options]
law = "II"
modes = 2
elements = 4
duration = 3.0
[draws]
count = 4
seed = 7
chunk = {chunk}
"""


def frame(records):
    """The records as one table, without the timing column."""
    rows = []
    for r in sorted(records, key=lambda r: (r["key"])):
        cols = {k: np.broadcast_to(np.asarray(v), (r["rows"],)) for k, v in r["columns"].items()}
        rows.append(pd.DataFrame({"key": r["key"], "status": r["status"], **cols}))
    return pd.concat(rows, ignore_index=True)


def test_serial_processes_and_dask_agree_bit_for_bit(write_spec):
    grid = load_sweep(write_spec(GRID, "grid.toml"))
    mc = load_sweep(write_spec(MC.format(chunk=2), "mc.toml", job="validate"))
    tasks = grid.tasks() + mc.tasks()
    assert len(tasks) == 4 + 2
    results = {}
    for backend in ("serial", "processes", "dask"):
        got = []
        run_tasks(tasks, got.append, backend=backend, workers=2)
        assert sorted(r["key"] for r in got) == sorted(t.key for t in tasks)
        results[backend] = frame(got)
    s = results["serial"]
    assert (s["status"] == "ok").all()
    pd.testing.assert_frame_equal(s, results["processes"], check_exact=True)
    pd.testing.assert_frame_equal(s, results["dask"], check_exact=True)
    # the values are the job's: a heavier hub lowers the first coupled frequency
    g = s[s["f1_hz"].notna()].set_index(["hub.inertia", "beams.tip_mass"])["f1_hz"]
    assert g[(40.0, 0.1)] < g[(4.0, 0.1)] and g[(4.0, 0.2)] < g[(4.0, 0.1)]


def test_draws_do_not_depend_on_chunking_and_rerun_alone(write_spec):
    by_chunk = {}
    for chunk in (1, 2, 4):
        spec = load_sweep(write_spec(MC.format(chunk=chunk), f"mc{chunk}.toml", job="validate"))
        recs = [run_task(t) for t in spec.tasks()]
        assert all(r["status"] == "ok" for r in recs)
        f = frame(recs).drop(columns=["key"]).sort_values("draw").reset_index(drop=True)
        by_chunk[chunk] = f
    # tasks of several draws fly one plant per member: a draw's bits do not depend on its batch
    pd.testing.assert_frame_equal(by_chunk[2], by_chunk[4], check_exact=True)
    # one draw per task flies a single plant (the shared-plant products): equal to rounding
    pd.testing.assert_frame_equal(by_chunk[1], by_chunk[4], check_exact=False, rtol=1e-9,
                                  atol=1e-12)
    # draw 2 is a one-member `simulate` run of its plant with its noise seed
    base = plant_problem(load_problem(TAMU))
    f = draw_factors(base, 7, range(2, 3))[0]
    row = by_chunk[4].iloc[2]
    assert row["draw"] == 2 and row["noise_seed"] == noise_seed(7, 2)
    np.testing.assert_array_equal(
        f, row[["factor_stiffness", "factor_tip_mass", "factor_hub_inertia",
                "factor_friction"]].to_numpy(float))
    p = perturbed_problem(base, f)
    modal = truncate(build_model(p, 4), 2)
    k = 1.0 / to_display(1.0, "ozf*in")  # N*m per ozf*in
    gains = Gains(3000 * k, 800 * k, 0.0)
    run = run_problem(p, modal, "II", gains, seed=int(row["noise_seed"]), duration=3.0)
    met = run.metrics.member(0)
    assert row["settling_time_s"] == pytest.approx(met["settling_time"], rel=1e-9)
    assert row["overshoot_deg"] == pytest.approx(np.degrees(met["overshoot"]), rel=1e-9)
    assert row["residual_energy_ozf_in"] == pytest.approx(
        met["residual_energy"] / k, rel=1e-6)
    # and a different draw is a different plant and noise
    assert by_chunk[4].iloc[1]["factor_hub_inertia"] != row["factor_hub_inertia"]


def test_a_failing_task_is_recorded_with_its_reason(write_spec):
    # each value is valid alone; the pair (root 50 in, tip 40 in) is not a beam
    spec = load_sweep(write_spec('[options]\nmodes = 1\nelements = 2\n[axes]\n'
                                 'beams.root_radius = ["5 in", "50 in"]\n'
                                 'beams.tip_radius = ["51.07 in", "40 in"]\n', "bad.toml"))
    recs = {tuple(r["columns"][k] for k in ("beams.root_radius", "beams.tip_radius")): r
            for r in (run_task(t) for t in spec.tasks())}
    bad = recs[(50.0, 40.0)]
    assert bad["status"] == "failed"
    assert "beams.tip_radius" in bad["reason"] and "greater than" in bad["reason"]
    assert all(r["status"] == "ok" for k, r in recs.items() if k != (50.0, 40.0))
    # a job that raises (gains outside the Lyapunov-stable region) is recorded, not raised
    sim = load_sweep(write_spec('[options]\nlaw = "I"\ngains = [-5, 800, 0]\nmodes = 1\n'
                                'elements = 2\nduration = 1.0\n', "sim.toml", job="simulate"))
    rec = run_task(sim.tasks()[0])
    assert rec["status"] == "failed" and rec["reason"].startswith("ValueError")
    assert "g1" in rec["reason"]
