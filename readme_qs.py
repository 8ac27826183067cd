import gymnasium as gym
import numpy as np
import hexapod_gym                                    # registers the ids
from hexapod_gym import Morphology, evaluate, paper_optimum

env = gym.make("Szabadka3-Uphill30-v0")
obs, info = env.reset(seed=0, options={"morphology": {"body_height": 0.10, "foot_damping": 300.0}})
ret, done = 0.0, False
while not done:                                       # the zero action is the built-in ripple gait
    obs, r, terminated, truncated, info = env.step(np.zeros(24, np.float32))
    ret, done = ret + r, terminated or truncated
print(ret, -info["fitness"], info["objectives"]["energy"])   # return == −fitness (Eq. 12)

res = evaluate(paper_optimum())                       # the paper's Eq. 13 set
print(res.multi_fitness, res.to_frame()[["scenario", "energy", "rotation", "torque", "fitness"]])

from optimizers import minimize
from optimizers.hexapod import HexapodProblem
result = minimize(HexapodProblem(), budget=40, optimizer="cmaes", n_workers=2, executor="processes", seed=1)
print(result.best_fitness, result.best_parameters)
result.history.head()                                 # one row per evaluation
