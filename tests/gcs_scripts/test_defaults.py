"""gcs_scripts' own copy of the paper's scenario numbers cannot drift from the simulator's."""
import dataclasses

from coax_sim.scenarios import ScenarioParams
from gcs_scripts.defaults import PaperScenario


def test_the_scripts_defaults_are_the_simulators_scenario_params():
    ours, sim = PaperScenario(), ScenarioParams()
    for f in dataclasses.fields(PaperScenario):
        assert getattr(ours, f.name) == getattr(sim, f.name), f.name
    assert ours.helix_span_s == sim.t_end - sim.t_start == 45.0
