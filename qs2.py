import time, sys
T0 = time.perf_counter()
def log(m): print(f"[{__name__} {time.perf_counter()-T0:6.2f}] {m}", file=sys.stderr, flush=True)
log("start")
from optimizers import QuadraticProblem, minimize
import optimizers.executors as ex
orig = ex.ProcessBackend._check_workers_started
def chk(self):
    log(f"check started={self._started.value}"); return orig(self)
ex.ProcessBackend._check_workers_started = chk
origc = ex.ProcessBackend.close
def close(self, cancel=False):
    log("close start"); origc(self, cancel); log("close end")
ex.ProcessBackend.close = close
log("imported")
result = minimize(QuadraticProblem(4), budget=8, optimizer="cmaes", n_workers=2, executor="processes",
                  seed=1, progress=False)
