"""The airframe's optional ``[wind]``: the air the simulator flies it in when no wind flag is
given (``sitl.cli.wind_flags``); a flag replaces it; a bad value is one line naming the key."""
import argparse

import pytest

from coax_model.airframe import AirframeError, load_airframe
from coax_sim.cli import fly_setup
from coax_sim.sweep_spec import fly_parser
from sitl.cli import add_wind_flags, build_core
from sitl.wind import SteadyWind, Turbulence, WindConfig
from tests.airframe_checks import BASE, assert_names_key_and_file

WINDY = BASE + '\n[wind]\nsteady_ned = [3.0, -1.0, 0.0]\nturbulence = "light"\n'


def test_the_files_wind_is_flown_unless_a_wind_flag_replaces_it(tmp_path):
    f = tmp_path / "windy.toml"
    f.write_text(WINDY)
    assert load_airframe(None).wind.still
    expected = WindConfig(steady=SteadyWind((3.0, -1.0, 0.0)), turbulence=Turbulence("light"))
    assert fly_setup(fly_parser().parse_args(["hover", "--airframe", str(f)])).wind == expected
    flagged = fly_setup(fly_parser().parse_args(["hover", "--airframe", str(f), "--wind", "0,2,0"])).wind
    assert flagged == WindConfig(steady=SteadyWind((0.0, 2.0, 0.0)))  # the flags' wind, whole
    p = argparse.ArgumentParser()
    add_wind_flags(p)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--sensor-preset", default="paper")
    assert build_core(load_airframe(f), p.parse_args([]), ()).wind == expected  # coax-sitl serve's core


@pytest.mark.parametrize("table, key, why", [
    ("steady_ned = [50.0, 0.0, 0.0]", "wind.steady_ned[0]", "must lie in [-40, 40] m/s"),
    ('turbulence = "gale"', "wind.turbulence", "choose from light, moderate, severe"),
    ("gust = 3.0", "wind.gust", "unknown key"),
])
def test_a_bad_wind_table_is_refused_in_one_line_naming_the_key(tmp_path, table, key, why):
    text = BASE + f"\n[wind]\n{table}\n"
    assert_names_key_and_file(tmp_path, text, key)
    with pytest.raises(AirframeError) as e:
        load_airframe(tmp_path / "broken.toml")
    assert why in str(e.value) and "\n" not in str(e.value)
