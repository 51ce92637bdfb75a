"""``coax-autopilot run``'s controller flags: they set a --scenario flight's controller; the
MAVLink vehicle follows its parameters, so there the flags are refused, not silently ignored."""
import pytest

from autopilot.app.cli import main


@pytest.mark.parametrize("flag", ["--no-feedforward", "--no-integral"])
def test_controller_flags_without_a_scenario_are_refused_in_one_line(flag, capsys, tmp_path):
    code = main(["run", flag, "--params-file", str(tmp_path / "p.json"), "--sim", "tcp:127.0.0.1:1"])
    err = capsys.readouterr().err
    assert code == 2
    assert err.count("\n") == 1 and flag in err and "COAX_FF_EN" in err
    assert not (tmp_path / "p.json").exists()  # nothing stored

