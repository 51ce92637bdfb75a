"""``coax-autopilot gains`` designs for the airframe it is given and refuses one its actuators
cannot hold (one line, exit 2), instead of calling the design "stable"."""
import pytest

from autopilot.app.cli import main
from autopilot.flight.control.design import ControllerConfig, design
from coax_model.airframe import DEFAULT_AIRFRAME, load_airframe


def test_gains_refuses_an_airframe_that_cannot_hover(tmp_path, capsys):
    af = tmp_path / "weak.toml"
    af.write_text(DEFAULT_AIRFRAME.read_text().replace("w_max = 90.0", "w_max = 30.0"))
    assert main(["gains", "--airframe", str(af)]) == 2
    out, err = capsys.readouterr()
    assert "stable" not in out and err.count("\n") == 1
    assert "rotor.w_max = 30 rad/s cannot hover: hover needs 53.2 rad/s" in err and str(af) in err


def test_gains_reports_the_hover_margin_of_a_good_airframe(capsys):
    assert main(["gains"]) == 0
    out = capsys.readouterr().out
    assert "hover at 53.2 rad/s of w_max 90: thrust-to-weight 2.86" in out and "-> stable" in out


@pytest.mark.parametrize("rate", ["0", "-250", "nan"])
def test_gains_refuses_a_rate_that_is_no_rate(capsys, rate):
    assert main(["gains", "--rate", rate]) == 2  # --rate 0 divided by zero
    err = capsys.readouterr().err
    assert "controller rate must be a positive number of Hz" in err and err.count("\n") == 1


def test_design_checks_an_airframe_built_in_code():
    """scaled() never meets the loader: three times the mass needs 92 rad/s, above w_max."""
    heavy = load_airframe().scaled(mass=3.0)
    with pytest.raises(ValueError, match="rotor.w_max = 90 rad/s cannot hover: hover needs 92.1 rad/s"):
        design(heavy, ControllerConfig())


def test_gains_designs_the_paper_preset_on_request(capsys):
    """--controller paper: the paper's weights (the earlier default gain), not the default's."""
    from autopilot.flight.control.design import preset
    assert main(["gains", "--controller", "paper"]) == 0
    out = capsys.readouterr().out
    assert "-> stable" in out and "COAX_XY_BW 0 Hz -> weights x, y 200, their rates 1, roll/pitch 5" in out
    assert design(load_airframe(), preset("paper")).K[0, 0] != pytest.approx(design(load_airframe()).K[0, 0], rel=0.05)
    with pytest.raises(SystemExit) as stop:
        main(["gains", "--controller", "sloppy"])
    assert stop.value.code == 2 and "invalid choice: 'sloppy'" in capsys.readouterr().err
