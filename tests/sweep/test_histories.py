"""``histories = true``: each task's time histories as NPZ beside its part, keyed by the task,
written atomically, resumable like the parts; refused for jobs without histories."""

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import slewopt
from slewopt.cli.main import main
from slewopt.design.robust import perturbed_problem
from slewopt.loop.experiment import plant_problem, run_problem
from slewopt.loop.laws import Gains
from slewopt.model import build_model, truncate
from slewopt.problem.load import load_problem
from slewopt.problem.units import to_display
from slewopt.sweep.errors import SweepSpecError
from slewopt.sweep.spec import load_sweep

TAMU = Path(__file__).resolve().parents[2] / "problems" / "tamu1991.toml"

MC = """histories = true
[options]
law = "II"
modes = 2
elements = 4
duration = 3.0
[draws]
count = 4
seed = 7
chunk = 2
"""


def sweep(capsys, *argv):
    assert main(["sweep", *map(str, argv), "--json"]) == 0
    return json.loads(capsys.readouterr().out)


def test_validate_histories_are_keyed_by_task_and_resume(write_spec, tmp_path, capsys):
    spec_path = write_spec(MC, "mc.toml", job="validate")
    spec = load_sweep(spec_path)
    out = tmp_path / "run"
    d = sweep(capsys, spec_path, "--out", out)
    assert d["done"] == 2 and d["histories"] == str(out / "histories")
    files = sorted(p.name for p in (out / "histories").iterdir())
    assert files == sorted(f"{t.key}.npz" for t in spec.tasks())  # no temporaries, one a task
    table = pd.read_parquet(d["table"]).set_index("draw")
    task = spec.tasks()[1]  # draws 2 and 3
    with np.load(out / "histories" / f"{task.key}.npz") as z:
        h = {k: z[k] for k in z.files}
    assert list(h["draw"]) == [2, 3] and h["theta"].shape == (2, h["t"].size)
    # the rows are the table's draws: the final angle gives the residual the table holds
    m = plant_problem(load_problem(TAMU)).maneuver
    for row, draw in enumerate(h["draw"]):
        assert np.degrees(abs(h["theta"][row, -1] - m.final)) == pytest.approx(
            table.loc[draw, "abs_residual_angle_deg"], rel=1e-12)
    # and draw 3's history is a one-member run of its plant with its noise seed
    base = plant_problem(load_problem(TAMU))
    f = table.loc[3, ["factor_stiffness", "factor_tip_mass", "factor_hub_inertia",
                      "factor_friction"]].to_numpy(float)
    p = perturbed_problem(base, f)
    k = 1.0 / to_display(1.0, "ozf*in")
    run = run_problem(p, truncate(build_model(p, 4), 2), "II", Gains(3000 * k, 800 * k, 0.0),
                      seed=int(table.loc[3, "noise_seed"]), duration=3.0)
    np.testing.assert_allclose(h["theta"][1], run.history.theta[0], rtol=0, atol=1e-10)
    np.testing.assert_array_equal(h["t"], run.history.t)
    # a lost NPZ makes its task incomplete: a rerun computes it alone, bit for bit the same
    lost = out / "histories" / f"{task.key}.npz"
    lost.unlink()
    d2 = sweep(capsys, spec_path, "--out", out)
    assert (d2["skipped"], d2["done"]) == (1, 1)
    with np.load(lost) as z:
        for key, v in h.items():
            np.testing.assert_array_equal(z[key], v)
    pd.testing.assert_frame_equal(pd.read_parquet(d2["table"]).drop(columns="task_seconds"),
                                  pd.read_parquet(d["table"]).drop(columns="task_seconds"))


def test_simulate_histories_are_the_commands_arrays(write_spec, tmp_path, capsys):
    body = ('histories = true\n[options]\nlaw = "I"\nmodes = 2\nelements = 4\nduration = 2.0\n'
            "seed = 3\n")
    spec_path = write_spec(body, "sim.toml", job="simulate")
    d = sweep(capsys, spec_path, "--out", tmp_path / "sim")
    key = load_sweep(spec_path).tasks()[0].key
    ref = slewopt.simulate(TAMU, "I", modes=2, elements=4, duration=2.0, seed=3)
    with np.load(tmp_path / "sim" / "histories" / f"{key}.npz") as z:
        assert sorted(z.files) == sorted(ref.arrays)
        for name, v in ref.arrays.items():
            np.testing.assert_array_equal(z[name], v)
    assert d["done"] == 1


@pytest.mark.parametrize(("job", "value", "says"), [
    ("modes", "true", "job = 'modes' has no time histories"),
    ("simulate", '"yes"', "must be true or false")])
def test_histories_spec_errors_name_the_key(write_spec, job, value, says):
    opts = '[options]\nlaw = "II"\n' if job == "simulate" else ""
    with pytest.raises(SweepSpecError, match="histories") as err:
        load_sweep(write_spec(f"histories = {value}\n{opts}", f"{job}.toml", job=job))
    assert says in str(err.value)
