"""rail_dyn: the asymmetric vehicle/track model of Hou, Kalousek & Dong (J. Sound Vib. 2003).

Stable API (the ROS node and outside checks use these names):

- :func:`load_scenario` (name or YAML path, dotted overrides) -> :class:`Scenario`
- :class:`Simulation` (``run``, ``stream``, ``step``/``sample``) -> :class:`Result`
- :func:`static_equilibrium` -> contact forces and rail deflections under the four wheels
- :func:`receptance` -> track point receptance from the same FE matrices

SI units inside; wheel columns ``w1_left, w1_right, w2_left, w2_right`` (w1 leading);
displacements positive down. This package never imports ROS.
"""

from .model.errors import RailDynError, ScenarioError
from .stepping.outputs import Result
from .model.params import RAIL_NAMES, WHEEL_NAMES
from .model.receptance import receptance
from .model.scenario import Scenario, builtin_scenarios, default_dt, load_scenario
from .stepping.simulation import Simulation
from .model.statics import StaticState, solve_static
from .model.system import CoupledSystem

__all__ = ["load_scenario", "Simulation", "static_equilibrium", "receptance", "Scenario",
           "Result", "StaticState", "RailDynError", "ScenarioError", "WHEEL_NAMES",
           "RAIL_NAMES", "builtin_scenarios", "default_dt"]
__version__ = "0.3.2"


def static_equilibrium(scenario: Scenario) -> StaticState:
    """Static equilibrium of the coupled system at the start position, nonlinear contact
    included. ``contact_force`` (4,) N and ``rail_deflection`` (4,) m, positive down, under
    each wheel, columns ``w1_left, w1_right, w2_left, w2_right``."""
    return solve_static(CoupledSystem(scenario))
