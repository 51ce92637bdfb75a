"""``coax-sim fly --plant-com-offset-x/-y M``: the simulated body's CoM moves, the autopilot's
model does not; a bad value or split mode is one line and exit 2."""
import pytest

from coax_sim.cli import fly_setup
from coax_sim.cli import main as coax_sim
from coax_sim.sweep_spec import fly_parser


def test_the_offset_moves_the_plants_body_only_and_keeps_the_mass_scale():
    args = fly_parser().parse_args(["hover", "--plant-com-offset-x", "0.004", "--plant-com-offset-y=-0.002",
                                    "--plant-mass-scale", "1.1"])
    s = fly_setup(args)
    assert s.plant_airframe.body.com_offset == (0.004, -0.002, 0.0)
    assert s.plant_airframe.body.mass == pytest.approx(1.1 * s.autopilot_airframe.body.mass)
    assert s.autopilot_airframe.body.com_offset == (0.0, 0.0, 0.0)
    plain = fly_setup(fly_parser().parse_args(["hover"]))
    assert plain.plant_airframe is plain.autopilot_airframe  # no option: the file's airframe itself


@pytest.mark.parametrize(("argv", "says"), [
    (["--plant-com-offset-x", "0.06"], "--plant-com-offset-x/-y 0.06,0: a body CoM offset is finite and at most 0.05"),
    (["--plant-com-offset-y=-0.051"], "at most 0.05 m per axis"),
    (["--plant-com-offset-y", "nan"], "is finite"),
    (["--plant-com-offset-x", "0.005", "--mode", "split"], "give the simulator an --airframe file in split mode"),
])
def test_a_bad_offset_is_one_line_and_exit_2(argv, says, capsys):
    assert coax_sim(["fly", "hover", *argv]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and says in err, err
