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
