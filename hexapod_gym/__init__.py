"""hexapod-gym: the Szabad(ka)-III structural optimisation of Burkus et al. (Machines 2022) on MuJoCo.

Importing the package registers the Gymnasium ids (``gym.make("Szabadka3-Uphill30-v0")``); they are also
reachable without an import as ``gym.make("hexapod_gym:Szabadka3-Flat-v0")``.
"""

from .batch import BatchSimulation, simulate_batch
from .constants import DEFAULT_CONSTANTS, PhysicalConstants
from .envs import ENV_IDS, SzabadkaEnv, register_envs
from .evaluate import ScenarioSetResult, evaluate
from .fitness import EvaluationSettings
from .morphology import PARAMETER_NAMES, PARAMETERS, Morphology, paper_optimum
from .mujoco_warnings import MujocoWarning
from .objectives import Objectives
from .rollout import rollout
from .scenario import Scenario
from .scenarios import CATALOGUE, PAPER_SET, VALIDATION_GRID, WeightedScenario
from .simulation import Simulation, simulate
from .trace import Trace

__version__ = "0.2.0"

__all__ = [
    "DEFAULT_CONSTANTS", "PhysicalConstants", "ENV_IDS", "SzabadkaEnv", "ScenarioSetResult",
    "evaluate", "EvaluationSettings",
    "PARAMETER_NAMES", "PARAMETERS", "Morphology", "paper_optimum", "Objectives", "rollout", "Scenario",
    "CATALOGUE", "PAPER_SET", "VALIDATION_GRID", "WeightedScenario", "Simulation", "simulate", "Trace",
    "BatchSimulation", "simulate_batch", "MujocoWarning", "__version__",
]

register_envs()
