"""coax-sim sweep: the SPEC's cases, a failing case's row, and tiny sweeps on an embedded and on
an external two-worker Dask cluster whose rows equal single in-process flights."""
from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from coax_sim.cli import fly_case, main
from coax_sim.sweep import CASES_FILE, run_case
from coax_sim.sweep_report import summary
from coax_sim.sweep_spec import cases, parse_case, parse_spec

REPO = Path(__file__).resolve().parents[2]
SCHEDULER_PORT = 18786  # this file's external cluster (loopback)
VARYING = ("wall_time_s", "rtf", "worker")  # differ run to run: everything else is the flight's
TINY = """scenarios = ["takeoff"]
estimator = "truth"
seeds = [0, 1]
[grid]
plant_mass_scale = [1.0, 1.1]
"""


def test_cases_are_scenarios_x_grid_x_seeds_with_the_seed_fastest():
    spec = parse_spec({"scenarios": ["hover", "takeoff"], "seeds": [3, 4, 5], "hover_time": 2.0,
                       "grid": {"plant_mass_scale": [1.0, 1.1], "estimator": ["truth", "ekf"]}})
    cs = cases(spec)
    assert len(cs) == 2 * 2 * 2 * 3
    assert [c.seed for c in cs[:4]] == [3, 4, 5, 3]
    assert cs[3].varied == {"plant_mass_scale": 1.0, "estimator": "ekf"}
    assert cs[-1].scenario == "takeoff" and cs[-1].options["hover_time"] == 2.0
    assert cs[1].command() == ("coax-sim fly hover --seed 4 --hover-time 2.0 --plant-mass-scale 1.0 "
                               "--estimator truth")
    args = parse_case(cs[1])  # coax-sim fly's own parser reads the case
    assert (args.seed, args.hover_time, args.plant_mass_scale, args.estimator) == (4, 2.0, 1.0, "truth")
    negative = cases(parse_spec({"scenarios": ["hover"], "push": "-0.2,2", "no_integral": True}))[0]
    assert negative.argv() == ["hover", "--seed", "0", "--push=-0.2,2", "--no-integral"]
    assert parse_case(negative).push == "-0.2,2"


def test_the_summary_puts_the_worst_cases_first_with_their_command_and_rates_each_dispersion():
    spec = parse_spec({"scenarios": ["hover"], "grid": {"plant_mass_scale": [1.0, 1.2]}, "seeds": [0, 1]})
    rows = [{"case": c.index, "scenario": "hover", "plant_mass_scale": c.varied["plant_mass_scale"],
             "goal_error_m": 0.01 * (c.index + 1), "status": "ok" if c.index != 2 else "crashed",
             "command": c.command()} for c in cases(spec)]
    text = summary(spec, rows)
    worst = [line for line in text.splitlines() if line.startswith("- case")]
    assert [w.split(":")[0] for w in worst] == ["- case 2", "- case 3", "- case 1", "- case 0"]
    assert "`coax-sim fly hover --seed 0 --plant-mass-scale 1.2`" in text  # case 2 flies alone
    assert "| 1.0 | 2 | 100 % |" in text and "| 1.2 | 2 | 50 % |" in text
    assert "| goal_error_m | 4 |" in text and "- 1 x crashed" in text


def _random(seed: int, lhs: bool) -> dict:
    return {"scenarios": ["takeoff"], "random": {"samples": 20, "seed": seed, "lhs": lhs,
                                                 "plant_mass_scale": {"uniform": [0.85, 1.15]},
                                                 "plant_inertia_scale": {"normal": [1.0, 0.05]},
                                                 "estimator": {"choice": ["truth", "ekf"]}}}


def test_random_draws_are_reproducible_within_their_distributions_and_lhs_fills_each_stratum():
    draws = [c.varied for c in cases(parse_spec(_random(7, False)))]
    assert draws == [c.varied for c in cases(parse_spec(_random(7, False)))]
    assert draws != [c.varied for c in cases(parse_spec(_random(8, False)))]
    assert all(0.85 <= d["plant_mass_scale"] <= 1.15 and d["estimator"] in ("truth", "ekf") for d in draws)
    lhs = [c.varied["plant_mass_scale"] for c in cases(parse_spec(_random(7, True)))]
    strata = sorted(int((m - 0.85) / 0.3 * 20) for m in lhs)
    assert strata == list(range(20))  # one sample in each twentieth of the range


@pytest.mark.parametrize("spec, key", [
    ('scenarios = ["takeoff"]\n[grid]\nplant_mas_scale = [1.0]\n', "grid.plant_mas_scale"),
    ('scenarios = ["takeoff"]\n[grid]\nplant_mass_scale = ["heavy"]\n', "grid.plant_mass_scale"),
    ('scenarios = ["takeoff"]\nmode = "split"\n', "mode"),
    ('scenarios = ["takeoff"]\nseed = 1\n', "seed: use seeds"),
    ('scenarios = ["takeoff"]\n[random]\nsamples = 3\nplant_mass_scale = {gauss = [1, 0.1]}\n',
     "random.plant_mass_scale"),
    ('scenarios = ["takeoff"]\nseeds = [0.5]\n', "seeds"),
    ('scenarios = ["loop"]\n', "scenarios"),
])
def test_a_bad_spec_is_one_line_naming_the_key_and_exit_2(tmp_path, capsys, spec, key):
    path = tmp_path / "spec.toml"
    path.write_text(spec)
    assert main(["sweep", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"error: {key}" in err
    assert not (tmp_path / "out").exists()


def test_a_case_whose_flight_raises_is_a_row_with_its_reason():
    case = cases(parse_spec({"scenarios": ["takeoff"], "push": "500,1"}))[0]
    row = run_case(case)
    assert row["status"].startswith("failed: --push '500,1'") and "100 N" in row["status"]
    assert row["case"] == 0 and row["command"] == "coax-sim fly takeoff --seed 0 --push 500,1"
    assert "goal_reached" not in row


def _check_table(out: Path) -> list[dict]:
    """The results table's rows equal the single in-process flights of the same options."""
    rows = pq.read_table(out / "results.parquet").to_pylist()
    spec_cases = cases(parse_spec({"scenarios": ["takeoff"], "estimator": "truth", "seeds": [0, 1],
                                   "grid": {"plant_mass_scale": [1.0, 1.1]}}))
    assert [r["case"] for r in rows] == [0, 1, 2, 3]
    for row, case in zip(rows, spec_cases, strict=True):
        single = fly_case(parse_case(case)).metrics
        expected = {k: json.dumps(v) if isinstance(v, list | dict) else v for k, v in single.items()}
        assert {k: row[k] for k in expected if k not in VARYING} == {k: v for k, v in expected.items()
                                                                     if k not in VARYING}
        assert row["plant_mass_scale"] == case.varied["plant_mass_scale"] and row["status"] == "ok"
        assert row["worker"].startswith("tcp://127.0.0.1:")
    assert (out / "summary.md").read_text().count("coax-sim fly takeoff") == 4
    return rows


@pytest.mark.slow
def test_a_tiny_sweep_on_an_embedded_two_worker_cluster_equals_single_flights(tmp_path):
    (tmp_path / "spec.toml").write_text(TINY)
    assert main(["sweep", str(tmp_path / "spec.toml"), "--out", str(tmp_path / "out"), "--workers", "2"]) == 0
    _check_table(tmp_path / "out")


@pytest.fixture
def cluster():
    """`dask scheduler` and two `dask worker` processes on loopback: the scheduler's address."""
    dask = str(Path(sys.executable).with_name("dask"))
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    address = f"tcp://127.0.0.1:{SCHEDULER_PORT}"
    procs = [subprocess.Popen([dask, "scheduler", "--host", "127.0.0.1", "--port", str(SCHEDULER_PORT),
                               "--no-dashboard"], env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    time.sleep(1.0)
    # --no-nanny: the workers keep this environment (the BLAS threads of a single flight: docs/sweeps.md)
    procs += [subprocess.Popen([dask, "worker", address, "--nthreads", "1", "--no-dashboard", "--no-nanny",
                                "--host", "127.0.0.1"], env=env,
                               stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL) for _ in range(2)]
    try:
        yield address
    finally:
        for p in procs[::-1]:  # the workers, then the scheduler
            p.terminate()
        for p in procs:
            try:
                p.wait(timeout=10)
            except subprocess.TimeoutExpired:  # a worker closing gracefully can linger: it has done its part
                p.kill()
                p.wait()


@pytest.mark.slow
def test_a_tiny_sweep_on_an_external_cluster_equals_single_flights_and_resume_flies_only_the_rest(
        tmp_path, cluster):
    (tmp_path / "spec.toml").write_text(TINY)
    argv = ["sweep", str(tmp_path / "spec.toml"), "--out", str(tmp_path / "out"), "--scheduler", cluster,
            "--workers", "2"]
    assert main(argv) == 0
    _check_table(tmp_path / "out")
    jsonl = tmp_path / "out" / CASES_FILE
    kept = sorted(jsonl.read_text().splitlines(), key=lambda line: json.loads(line)["case"])[:2]
    jsonl.write_text("".join(line + "\n" for line in kept))  # as if stopped after cases 0 and 1
    assert main(argv) == 2  # the folder has a sweep: --resume or another --out
    assert main([*argv, "--resume"]) == 0
    lines = jsonl.read_text().splitlines()
    assert lines[:2] == kept and sorted(json.loads(line)["case"] for line in lines[2:]) == [2, 3]
    _check_table(tmp_path / "out")
