"""One line of JSON about the MuJoCo this interpreter imports: its version, the raw ``mj_step`` rate, the time of
one 3-scenario evaluation of the initial and the paper's final structure, and their fitness to the last bit.

Run it with two interpreters in turn (A, B, B, A) to compare two MuJoCo versions paired, on the same model::

    for py in .venv-a/bin/python .venv-b/bin/python .venv-b/bin/python .venv-a/bin/python; do
        $py benchmarks/mujoco_version_probe.py; done
"""

from __future__ import annotations

import json
import time

import mujoco

from hexapod_gym.evaluate import evaluate
from hexapod_gym.morphology import Morphology, paper_optimum

from provenance import raw_step_rate


def main() -> dict:
    out = {"mujoco": mujoco.__version__, "raw_steps_per_s": raw_step_rate()}
    for label, m in (("initial", Morphology()), ("final", paper_optimum())):
        evaluate(m)  # the normalisation and warm-up
        t = time.perf_counter()
        r = evaluate(m)
        out[f"{label}_eval_s"] = time.perf_counter() - t
        out[f"{label}_fitness"] = r.multi_fitness.hex()
    print(json.dumps(out))
    return out


if __name__ == "__main__":
    main()
