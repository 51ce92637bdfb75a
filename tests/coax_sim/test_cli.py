"""``coax-sim fly``: flags it cannot carry to the flight are refused in one line, exit 2."""
from coax_sim.cli import main as coax_sim


def test_coax_sim_via_mavsdk_refuses_controller_flags_it_cannot_pass(capsys, tmp_path):
    code = coax_sim(["fly", "hover", "--mode", "split", "--via", "mavsdk", "--no-integral", "--out", str(tmp_path)])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "COAX_INT_EN" in err
