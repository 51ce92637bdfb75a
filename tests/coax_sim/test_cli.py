"""``coax-sim fly``: flags it cannot carry to the flight are refused in one line, exit 2."""
import pytest

from coax_sim.cli import main as coax_sim


def test_coax_sim_via_mavsdk_refuses_controller_flags_it_cannot_pass(capsys, tmp_path):
    code = coax_sim(["fly", "hover", "--mode", "split", "--via", "mavsdk", "--no-integral", "--out", str(tmp_path)])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "COAX_INT_EN" in err


@pytest.mark.parametrize("flag, value, why", [
    ("--speed", "nan", "scenario parameter speed = nan: must be > 0"),
    ("--height", "-1", "scenario parameter height = -1.0: must be > 0"),
    ("--hover-time", "-2", "scenario parameter hover_time = -2.0: must be >= 0"),
    ("--yaw", "inf", "scenario parameter yaw = inf: must be a finite number"),
])
def test_a_bad_scenario_value_is_one_line_and_exit_2(capsys, flag, value, why):
    from coax_sim.cli import main

    assert main(["fly", "hover", flag, value]) == 2
    assert capsys.readouterr().err.strip() == f"coax-sim: error: {why}"


def test_fly_with_the_paper_controller_logs_its_parameters(tmp_path, capsys):
    """--controller paper flies the paper's weights: the flight's ULog holds them."""
    from pyulog import ULog

    from autopilot.flight.control.design import CONTROLLER_PRESETS

    assert coax_sim(["fly", "takeoff", "--controller", "paper", "--out", str(tmp_path)]) == 0
    logged = ULog(str(tmp_path / "flight.ulg")).initial_parameters
    assert {k: logged[k] for k in CONTROLLER_PRESETS["paper"]} == CONTROLLER_PRESETS["paper"]
    assert coax_sim(["fly", "takeoff", "--out", str(tmp_path)]) == 0
    assert ULog(str(tmp_path / "flight.ulg")).initial_parameters["COAX_XY_BW"] == pytest.approx(0.7)


@pytest.mark.slow  # starts coax-sitl and coax-autopilot
def test_a_split_flight_with_the_paper_controller_passes_it_to_the_autopilot(tmp_path):
    """`coax-sim fly --mode split --controller paper` once raised TypeError: fly_split did not
    take the preset. The autopilot's log holds the preset's parameters."""
    from pyulog import ULog

    from autopilot.flight.control.design import CONTROLLER_PRESETS

    assert coax_sim(["fly", "takeoff", "--mode", "split", "--controller", "paper", "--instance", "56",
                     "--out", str(tmp_path)]) == 0
    logged = ULog(str(tmp_path / "autopilot.ulg")).initial_parameters
    assert {k: logged[k] for k in CONTROLLER_PRESETS["paper"]} == CONTROLLER_PRESETS["paper"]
