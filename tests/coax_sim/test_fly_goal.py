"""``coax-sim fly`` exits by the scenario's goal: 0 reached, 1 flown but missed (metrics.json
says which part), 2 refused before flying (an airframe that cannot hover)."""
import json

import pytest

from coax_model.airframe import DEFAULT_AIRFRAME
from coax_sim.cli import main as coax_sim


def test_an_airframe_that_cannot_hover_is_refused_before_flying(tmp_path, capsys):
    """The issue's reproduction: w_max = 30 rad/s where hover needs 53.2; `fly takeoff` exited 0
    with a 2 m error and landed_and_disarmed true."""
    af = tmp_path / "weak.toml"
    af.write_text(DEFAULT_AIRFRAME.read_text().replace("w_max = 90.0", "w_max = 30.0"))
    for flag in ("--airframe", "--autopilot-airframe"):
        code = coax_sim(["fly", "takeoff", flag, str(af), "--out", str(tmp_path / "run")])
        err = capsys.readouterr().err
        assert code == 2 and err.count("\n") == 1, err
        assert f"{af}: key 'rotor.w_max': rotor.w_max = 30 rad/s cannot hover: hover needs 53.2 rad/s" in err
        assert not (tmp_path / "run" / "metrics.json").exists()


@pytest.mark.slow  # flies whole scenarios
def test_a_flight_that_misses_its_goal_exits_1_and_says_which(tmp_path, capsys):
    """A plant 10 % heavier than the autopilot's model, without integral action, hovers 0.76 m
    low: the flight runs and lands, but misses its hold goal."""
    out = tmp_path / "heavy"
    code = coax_sim(["fly", "hover", "--plant-mass-scale", "1.1", "--plant-inertia-scale", "1.1", "--no-integral",
                     "--out", str(out)])
    captured = capsys.readouterr()
    m = json.loads((out / "metrics.json").read_text())
    assert code == 1 and not m["goal_reached"] and m["goal_failures"] == ["hold"]
    assert m["goal_error_m"] == pytest.approx(0.76, abs=0.02) and m["landed_and_disarmed"]
    assert "coax-sim: hover did not reach its goal: hold: error 0.749 m > 0.25 m" in captured.err
    assert captured.err.count("\n") == 1


@pytest.mark.slow  # flies a whole scenario
def test_a_flight_that_reaches_its_goal_exits_0(tmp_path, capsys):
    code = coax_sim(["fly", "takeoff", "--out", str(tmp_path)])
    m = json.loads((tmp_path / "metrics.json").read_text())
    assert code == 0 and m["goal_reached"] and m["goal"] == "altitude" and m["goal_error_m"] < 0.01
    assert not capsys.readouterr().err
