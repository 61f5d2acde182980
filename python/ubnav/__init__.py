"""ubnav: UAV navigation under uncertainty with on-line POMDP planning.

The Rust core (``ubnav._core``) holds the models, beliefs and solvers; this package adds the
command line, scenario handling, reports and the Python API: :class:`Planner` (plan step by
step), :func:`run_episode` (whole episodes with their history), numpy arrays in and out.
``docs/python.md`` is the tutorial.
"""

from ubnav._core import (
    BenchmarkModel,
    Error,
    ModelError,
    ParticleBelief,
    Rng,
    Scenario,
    ScenarioError,
    UavModel,
    UavObservation,
    UavState,
    VehicleError,
    __version__,
    builtin_scenarios,
    defaults_toml,
)
from ubnav.planning import UAV_STATE_FIELDS, Episode, Planner, run_episode
from ubnav.scenarios import load_scenario

__all__ = [
    "BenchmarkModel",
    "Episode",
    "Error",
    "ModelError",
    "Planner",
    "UAV_STATE_FIELDS",
    "ParticleBelief",
    "Rng",
    "Scenario",
    "ScenarioError",
    "UavModel",
    "UavObservation",
    "UavState",
    "VehicleError",
    "__version__",
    "builtin_scenarios",
    "defaults_toml",
    "load_scenario",
    "run_episode",
]
