"""The main job on each executor: wall time, resident memory of the whole process tree, and the history.

Each run is ``python -m hexapod_gym optimize --budget B --no-figures --quiet --executor E --out …`` in a fresh
process; while it runs, the resident memory (``VmRSS``) of the process and of every process below it (the
worker processes of ``processes``) is summed every 0.5 s.  The executors alternate (``batched, processes,
processes, batched, …`` with ``--repeats 2``), so that a machine that slows down over the runs charges both.

Writes to ``--out``:

- ``runs.csv``: one row per run: executor, wall time, peak / median / first- and last-quarter median of the
  summed resident memory, best fitness, the SHA-256 of the history without its two time columns;
- ``samples.csv``: the memory samples of every run, one every 10 s (run, t_s, rss_mb);
- ``report.md``: the table, whether all the runs gave the same history, and whether it is the reference history
  (``--reference``, the shipped main job's) on the columns both have: a history recorded before a column existed
  (the physics steps, the constraint values) is compared on the others, and the report names the new columns.

Memory is in MB of 10⁶ bytes (``batch_probes``' VmHWM figures, ``speed_batch.csv``'s, are in MiB).

``--quick``: budget 12 on flat ground with one measured cycle (with ``--paired``: a history of that problem; its
test runs both).  Linux only (``/proc``).

Runs minutes apart on a shared machine differ by more than the executors do, so the speed of the two is
compared paired: ``--paired HISTORY --generations 5,15,28,29`` evaluates those generations of a main job's
history (0-based, in the order the run made them) on ``batched`` and ``processes`` (2 workers each, started and
warmed up once) in turn, ``batched, processes, processes, batched`` per generation, and writes ``paired.csv``
(generation, executor, seconds) and the ratio per generation to ``paired.md``.
"""

from __future__ import annotations

import argparse
import hashlib
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pandas as pd

from optimizers import TIMING_COLUMNS

RESULTS = Path(__file__).parent / "results" / "main_job_memory"
REFERENCE = Path(__file__).parent / "reference" / "main-job" / "history.csv"
SAMPLE_S = 0.5


def _tree(pid: int) -> list[int]:
    """``pid`` and every process below it (from ``/proc/<pid>/task/*/children``)."""
    out, todo = [], [pid]
    while todo:
        p = todo.pop()
        out.append(p)
        for task in Path(f"/proc/{p}/task").glob("*"):
            try:
                todo.extend(int(c) for c in (task / "children").read_text().split())
            except OSError:
                pass
    return out


def _rss_mb(pid: int) -> float:
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return float(line.split()[1]) * 1024 / 1e6  # kB (KiB) → MB
    except OSError:
        pass
    return 0.0


def run_one(executor: str, budget: int, out: Path, quick: bool) -> tuple[dict, list[tuple[float, float]], pd.DataFrame]:
    cmd = [sys.executable, "-m", "hexapod_gym", "optimize", "--budget", str(budget), "--no-figures", "--quiet",
           "--executor", executor, "--out", str(out)]
    if quick:
        cmd += ["--scenario", "flat", "--cycles", "1", "--population", "4"]
    start = time.perf_counter()
    errors = (out.parent / f"{out.name}.stderr").open("w")
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=errors)
    samples = []
    while proc.poll() is None:
        samples.append((time.perf_counter() - start, sum(_rss_mb(p) for p in _tree(proc.pid))))
        time.sleep(SAMPLE_S)
    wall = time.perf_counter() - start
    errors.close()
    if proc.returncode != 0:
        tail = (out.parent / f"{out.name}.stderr").read_text()[-2000:]
        raise RuntimeError(f"{' '.join(cmd)} exited with {proc.returncode}:\n{tail}")
    history = pd.read_csv(out / "history.csv")
    rss = [r for _, r in samples] or [0.0]
    quarter = max(1, len(rss) // 4)
    row = dict(executor=executor, budget=budget, wall_s=wall, peak_mb=max(rss), median_mb=statistics.median(rss),
               first_quarter_median_mb=statistics.median(rss[:quarter]),
               last_quarter_median_mb=statistics.median(rss[-quarter:]),
               best_fitness=float(history.fitness.min()),
               history_sha256=history_digest(history))
    return row, samples, history


def history_digest(history: pd.DataFrame, columns=None) -> str:
    """SHA-256 of a history without its time columns (of only ``columns``, if given), every float to 17 digits."""
    bare = history.drop(columns=list(TIMING_COLUMNS))
    if columns is not None:
        bare = bare[[c for c in bare.columns if c in columns]]
    bare = bare.to_csv(index=False, float_format="%.17g")
    return hashlib.sha256(bare.encode()).hexdigest()


def paired(history_csv: Path, generations: list[int], out: Path, quick: bool = False) -> pd.DataFrame:
    """Each chosen generation of ``history_csv`` timed on batched and processes (2 workers), b, p, p, b."""
    from hexapod_gym.app.problem import HexapodProblem
    from hexapod_gym.morphology import PARAMETER_NAMES
    from optimizers.executors import make_backend

    history = pd.read_csv(history_csv)
    groups = [g for _, g in history.groupby(["phase", "generation"], sort=False)]
    if quick:  # the quick main job's problem
        from hexapod_gym.fitness import EvaluationSettings

        problem = HexapodProblem(["flat"], EvaluationSettings(measured_cycles=1))
    else:
        problem = HexapodProblem()
    kinds = (("batched", 2), ("processes", 2))
    backends = {k: make_backend(*k, problem) for k in kinds}
    rows = []
    try:
        for b in backends.values():  # worker start-up and warm-up, outside the timings
            b.__enter__()
            list(b.run_batches(list(enumerate([problem.space.x0] * 2))))
        for g in generations:
            group = groups[g]
            items = list(enumerate(group[list(PARAMETER_NAMES)].to_numpy(float)))
            for kind in (kinds[0], kinds[1], kinds[1], kinds[0]):
                start = time.perf_counter()
                outcomes = list(backends[kind].run_batches(items))
                seconds = time.perf_counter() - start
                fitness = [o.evaluation.fitness for o in sorted(outcomes, key=lambda o: o.index)]
                same = fitness == group.fitness.tolist()
                rows.append(dict(generation=g, phase=group.phase.iloc[0], points=len(items), executor=kind[0],
                                 seconds=seconds, same_fitness_as_history=same))
                print(f"generation {g}: {kind[0]} {seconds:.2f} s", file=sys.stderr)
    finally:
        for b in backends.values():
            b.close()
    table = pd.DataFrame(rows)
    table.to_csv(out / "paired.csv", index=False)
    per = table.groupby(["generation", "executor"]).seconds.sum().unstack()
    per["batched/processes"] = per["batched"] / per["processes"]
    (out / "paired.md").write_text(
        f"# batched x2 against processes x2 on generations of `{history_csv.name}`, paired (b, p, p, b)\n\n"
        f"{per.round(3).to_markdown()}\n\nmedian batched/processes: {per['batched/processes'].median():.3f}; "
        f"every evaluation gave the history's fitness: {'yes' if table.same_fitness_as_history.all() else 'NO'}\n")
    print((out / "paired.md").read_text())
    return table


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--budget", type=int, default=1200, help="evaluations per run (default 1200: the main job)")
    ap.add_argument("--executors", nargs="+", default=["batched", "processes"])
    ap.add_argument("--repeats", type=int, default=1, help="runs per executor, alternating (default 1)")
    ap.add_argument("--out", type=Path, default=RESULTS)
    ap.add_argument("--reference", type=Path, default=REFERENCE,
                    help="a history.csv the runs' histories are compared with (default: the shipped main job's, "
                         "for the default budget; 'none': no comparison)")
    ap.add_argument("--quick", action="store_true", help="budget 12, flat ground, 1 measured cycle")
    ap.add_argument("--paired", type=Path, metavar="HISTORY", help="time generations of this history instead")
    ap.add_argument("--report-from", type=Path, metavar="DIR", help="re-make report.md from DIR's runs.csv (the "
                    "histories compared by their recorded SHA-256, so against a reference with the same columns)")
    ap.add_argument("--generations", default="5,15,28,29", help="with --paired: 0-based generations (default "
                    "5,15,28,29: one of the pilot, of step 1 and the last two of step 2 of the main job)")
    args = ap.parse_args(argv)
    if args.paired is not None:
        args.out.mkdir(parents=True, exist_ok=True)
        table = paired(args.paired, [int(g) for g in args.generations.split(",")], args.out, args.quick)
        return 0 if table.same_fitness_as_history.all() else 1
    if not Path("/proc/self/status").exists():
        ap.error("needs Linux's /proc")
    budget = 12 if args.quick else args.budget
    if args.report_from is not None:
        table = pd.read_csv(args.report_from / "runs.csv")
        args.out.mkdir(parents=True, exist_ok=True)
        return report(table, None, int(table.budget.iloc[0]), args)
    order = []
    for r in range(args.repeats):
        order += args.executors if r % 2 == 0 else args.executors[::-1]
    args.out.mkdir(parents=True, exist_ok=True)
    rows, samples, first = [], [], None
    with tempfile.TemporaryDirectory() as tmp:
        for i, executor in enumerate(order):
            row, trace, history = run_one(executor, budget, Path(tmp) / f"run{i}", args.quick)
            first = history if first is None else first
            rows.append(dict(run=i, **row))
            next_t = 0.0
            for t, rss in trace:
                if t >= next_t:
                    samples.append(dict(run=i, executor=executor, t_s=round(t, 1), rss_mb=round(rss, 1)))
                    next_t += 10.0
            print(f"{executor}: {row['wall_s']:.1f} s, peak {row['peak_mb']:.0f} MB, median {row['median_mb']:.0f} MB",
                  file=sys.stderr)
    table = pd.DataFrame(rows)
    table.to_csv(args.out / "runs.csv", index=False)
    pd.DataFrame(samples).to_csv(args.out / "samples.csv", index=False)
    return report(table, first, budget, args)


def report(table: pd.DataFrame, first: pd.DataFrame | None, budget: int, args) -> int:
    """Write report.md (module docstring); ``first``: the first run's history (``None``: compare the recorded
    SHA-256 with the reference's whole history)."""
    same = table.history_sha256.nunique() == 1
    compare, new_columns = None, []
    if str(args.reference) != "none" and not args.quick and args.reference.exists() and (
            args.reference != REFERENCE or budget == 1200):
        reference = pd.read_csv(args.reference)
        if first is None:
            compare = history_digest(reference) == table.history_sha256.iloc[0]
        else:
            new_columns = [c for c in first.columns if c not in reference.columns]
            shared = [c for c in first.columns if c in reference.columns]
            compare = bool(history_digest(reference, shared) == history_digest(first, shared)
                           and len(reference) == len(first))
    shown = table.drop(columns=["history_sha256"]).round(1)
    import mujoco

    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from provenance import header, shown_path

    made = ([] if first is not None else
            ["- the runs: `python benchmarks/main_job_memory.py --out DIR` (their `runs.csv`), this report re-made "
             "from them", ""])
    lines = [f"# The main job on each executor ({budget} evaluations)", "", header(), *made, "",
             f"Resident memory: the summed VmRSS of the run's process tree, every {SAMPLE_S} s.  MuJoCo "
             f"{mujoco.__version__}, Python {sys.version.split()[0]}.", "", shown.to_markdown(index=False), "",
             f"All runs gave the same history (without its time columns): {'yes' if same else 'NO'} "
             f"(SHA-256 {table.history_sha256.iloc[0][:16]}…)."]
    if compare is not None:
        lines.append(f"The same as `{shown_path(str(args.reference.resolve()))}` on the columns both have: "
                     f"{'yes' if compare else 'NO'}"
                     + (f" (the reference has no {', '.join(f'`{c}`' for c in new_columns)}: recorded before they "
                        "existed)." if new_columns else "."))
    (args.out / "report.md").write_text("\n".join(lines) + "\n")
    print((args.out / "report.md").read_text())
    return 0 if same and compare is not False else 1


if __name__ == "__main__":
    sys.exit(main())
