"""CPU-time ratios of the one-thread batch paths, for comparing two versions of the code on a loaded machine.

``python benchmarks/batch_paired_cpu.py POINTS REPEATS`` (from outside the repository, the version to measure
first on ``PYTHONPATH``, as ``batch_paired.py``) measures ``time.process_time`` per physics step — CPU time,
which waiting for a core on a shared machine does not inflate — of ``serial`` and ``batched x1`` on ``POINTS``
random points of the 3-scenario problem, of MuJoCo's raw rollout (calling thread) of the same models with the
recorded controls, and of one zero-action episode of the native vector env N = 8 on one thread with the raw
rollout of its own models and controls.  Prints each repeat on stderr and one JSON line at the end.  (A
two-thread ratio cannot be measured this way: CPU time does not see parallelism.)
"""
import json
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import batch_probes as bp
import numpy as np
from batch_paired import setup

import hexapod_gym


def raw_cpu(models, controls, initial):
    import mujoco
    from mujoco import rollout as mj_rollout
    nbatch, nstep = controls.shape[:2]
    datas = [mujoco.MjData(models[0])]
    sensordata = np.zeros((nbatch, nstep, models[0].nsensordata))
    state = np.zeros((nbatch, nstep, initial.shape[1]))
    with mj_rollout.Rollout(nthread=0) as pool:
        t = time.process_time()
        pool.rollout(models, datas, initial, controls, nstep=nstep, skip_checks=True, sensordata=sensordata,
                     state=state)
        return time.process_time() - t


def main():
    import gymnasium as gym

    from hexapod_gym.morphology import Morphology
    points, repeats = int(sys.argv[1]), int(sys.argv[2])
    xs, backends, steps, (models, controls, initial) = setup(points, (("serial", 1), ("batched", 1)))
    lo, hi = bp._box()
    rng = np.random.default_rng(0)
    bodies = [Morphology.from_vector(lo + rng.random(len(lo)) * (hi - lo)) for _ in range(8)]
    venv = gym.make_vec(bp.ENV_ID, num_envs=8, vectorization_mode="vector_entry_point", threads=1, trace_in_info=True)
    out = {"version": hexapod_gym.__file__, "reps": []}
    for _ in range(repeats):
        rec = {}
        for (e, n), b in backends.items():
            run = b.run if e == "serial" else b.run_batches
            t = time.process_time()
            list(run(list(enumerate(xs))))
            rec[f"{e}x{n}_cpu_per_step"] = (time.process_time() - t) / steps
        rec["raw1_cpu_per_step"] = raw_cpu(models, controls, initial) / steps
        venv.reset(seed=0, options={"morphology": bodies})
        zero = np.zeros(venv.action_space.shape, venv.action_space.dtype)
        count = 0
        t = time.process_time()
        while True:
            _, _, term, trunc, _ = venv.step(zero)
            count += 1
            if (term | trunc).all():
                break
        vsteps = 8 * count * venv.envs[0].simulation.substeps
        rec["vec8x1_cpu_per_step"] = (time.process_time() - t) / vsteps
        vm, vc, vi = bp._recorded([e.simulation for e in venv.envs])
        rec["vec8_raw1_cpu_per_step"] = raw_cpu(vm, vc, vi) / (vc.shape[0] * vc.shape[1])
        out["reps"].append(rec)
        print(time.strftime("%H:%M:%S"), rec, file=sys.stderr, flush=True)
    print(json.dumps(out))


if __name__ == "__main__":
    main()
