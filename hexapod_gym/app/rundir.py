"""The run directory shared by ``optimize`` and ``pareto``: its config.json, its store, its default name, and the
JSON of its summary.

Both commands write ``config.json`` (what was asked, read back by ``--resume``) and ``store.sqlite`` (every
evaluation, the optimiser's checkpoints) into one directory; what else they write is their own.
"""

from __future__ import annotations

import datetime as _dt
import json
import sqlite3
from pathlib import Path

import numpy as np

from optimizers.executors import check_executor
from optimizers.minimize import versions as versions_of

from ..units import load_json

__all__ = ["CONFIG_KEYS", "STORE_NAME", "read_config", "write_config", "default_run_dir", "stored_evaluations",
           "remove_failed_start", "versions", "json_default", "RESUME_MAY_CHANGE", "resume_config", "config_writer"]

#: config.json's keys common to every run and their JSON types (``--resume`` reads them back).
CONFIG_KEYS = {"optimizer": str, "options": dict, "budget": int, "seed": int, "workers": int, "executor": str,
               "scenarios": list}
#: The run store's file name in a run directory.
STORE_NAME = "store.sqlite"
#: The distributions whose versions a summary records.
_VERSIONED = ("hexapod-gym", "mujoco", "gymnasium", "numpy", "cma", "nevergrad", "pymoo", "dask", "pandas")


def read_config(run_dir: Path) -> dict:
    """A run directory's ``config.json``, checked: a one-line ``ValueError`` naming the file and the key."""
    cfg_path = Path(run_dir) / "config.json"
    if not cfg_path.exists():
        raise FileNotFoundError(f"{str(run_dir)!r} is not a run directory (no config.json)")
    try:
        config = load_json(cfg_path.read_text(encoding="utf-8"))
    except (ValueError, UnicodeDecodeError) as exc:
        raise ValueError(f"{cfg_path}: not valid JSON ({str(exc).splitlines()[0]})") from None
    if not isinstance(config, dict):
        raise ValueError(f"{cfg_path}: must hold a JSON object of the run's settings")
    for key, kind in CONFIG_KEYS.items():
        if key not in config:
            raise ValueError(f"{cfg_path}: missing key {key!r} (a run's config.json has {', '.join(CONFIG_KEYS)})")
        value = config[key]
        if isinstance(value, bool) or not isinstance(value, kind):
            raise ValueError(f"{cfg_path}: {key!r} must be a JSON {kind.__name__}, got {value!r}")
    cycles = config.get("measured_cycles")
    if cycles is not None and (isinstance(cycles, bool) or not isinstance(cycles, int)):
        raise ValueError(f"{cfg_path}: 'measured_cycles' must be an integer or null, got {cycles!r}")
    if not isinstance(config.get("fidelity", ""), str):
        raise ValueError(f"{cfg_path}: 'fidelity' must be a fidelity level's name, got {config['fidelity']!r}")
    if not all(isinstance(s, str) for s in config["scenarios"]):
        raise ValueError(f"{cfg_path}: 'scenarios' must be a list of scenario words, got {config['scenarios']!r}")
    return config


#: What may change on ``--resume``: where the evaluations run, which does not change any result (the same seed
#: gives the same history on every executor); e.g. a run whose Dask scheduler is gone, continued on processes.
RESUME_MAY_CHANGE = ("--executor", "--workers")


def resume_config(run_dir: Path, given: list[str], executor: str | None, workers: int | None) -> dict:
    """The config of the run in ``run_dir`` that ``--resume`` continues, with ``executor``/``workers`` changed
    if given.  Nothing is written here: a resume that is then refused (a second writer, a store that does not
    match) must leave config.json as it was; :func:`config_writer` writes the change once the run goes on.
    ``given``: the other options the command was given, which it refuses (a resumed run continues exactly as
    configured).  Refuses a directory without a store: a resume that would silently restart."""
    if given:
        raise ValueError(f"--resume continues the run exactly as configured in its config.json; "
                         f"{', '.join(given)} cannot be given with it (only {' and '.join(RESUME_MAY_CHANGE)} "
                         f"may, as they do not change results; and a larger --budget, which extends the run)")
    run_dir = Path(run_dir)
    config = read_config(run_dir)
    if not (run_dir / STORE_NAME).exists():
        raise FileNotFoundError(f"{run_dir / STORE_NAME} is missing: --resume continues a run from its store "
                                f"(copy the store back, or start a new run with --out)")
    if executor is not None or workers is not None:
        executor = config["executor"] if executor is None else executor
        workers = (1 if executor == "serial" else config["workers"]) if workers is None else workers
        if workers < 1:
            raise ValueError(f"--workers must be at least 1, got {workers}")
        check_executor(executor, workers)
        config.update(executor=executor, workers=int(workers))
    return config


def write_config(run_dir: Path, config: dict, *, new: bool = False) -> None:
    """Write ``config.json`` into ``run_dir``.  ``new``: claim the directory for a new run: the file is created
    exclusively (``O_EXCL``), so of two runs started with the same directory exactly one gets it, and the
    other has written nothing (a ``ValueError``)."""
    path = Path(run_dir) / "config.json"
    if not new:
        path.write_text(json.dumps(config, indent=2))
        return
    try:
        with open(path, "x", encoding="utf-8") as f:
            f.write(json.dumps(config, indent=2))
    except FileExistsError:
        raise ValueError(f"{str(run_dir)!r} already holds a run's config.json; continue that run with --resume "
                         f"{run_dir}, or choose another --out") from None


def config_writer(run_dir: Path, config: dict):
    """A ``minimize`` callback that writes ``config`` into ``run_dir`` after the first generation, if it differs
    from the file: a resume's new ``--executor``/``--workers``, recorded once the store has been opened for
    writing (so a refused resume never changes the file)."""
    path = Path(run_dir) / "config.json"
    pending = [read_config(run_dir) != config]

    def write(info) -> None:
        if pending[0]:
            path.write_text(json.dumps(config, indent=2))
            pending[0] = False

    return write


def default_run_dir(label: str, seed: int) -> Path:
    """``runs/<local time>-<label>-seed<seed>``: a new run's directory when none is given."""
    stamp = _dt.datetime.now().strftime("%Y%m%d-%H%M%S")
    return Path("runs") / f"{stamp}-{label}-seed{seed}"


def stored_evaluations(store: Path) -> int:
    """Evaluations in a run store (0 if it does not exist or holds no table yet, −1 if it cannot be read);
    read-only."""
    if not store.exists():
        return 0
    try:
        with sqlite3.connect(f"file:{store}?mode=ro", uri=True) as db:
            return int(db.execute("SELECT COUNT(*) FROM evaluations").fetchone()[0])
    except sqlite3.Error:
        return -1  # unreadable: keep it, it is not ours to judge here


def remove_failed_start(run_dir: Path, created: bool, store_existed: bool = False) -> None:
    """After a start that failed before any evaluation: remove what this start wrote (the store and its side
    files unless ``store_existed``, config.json, and the directory if ``created`` and now empty), so that no
    directory without results (or a config.json of a run that never ran) is left behind.  Call it only after
    claiming the directory with ``write_config(..., new=True)``: then nothing removed is another run's."""
    store = Path(run_dir) / STORE_NAME
    if stored_evaluations(store) != 0:
        return
    if not store_existed:
        for suffix in ("", "-wal", "-shm", "-journal", "-lock"):
            Path(f"{store}{suffix}").unlink(missing_ok=True)
    for f in (Path(run_dir) / "config.json", Path(run_dir) / "study.yaml"):
        f.unlink(missing_ok=True)
    if created:
        try:
            Path(run_dir).rmdir()
        except OSError:  # not empty: something else is in it
            pass


def versions() -> dict:
    """Python's version and those of the installed distributions a result depends on."""
    return versions_of(_VERSIONED)


def json_default(o):
    """``json.dumps``'s ``default`` for summaries: numpy scalars and arrays as Python values, objects with a
    ``to_dict`` as that dict, anything else as its ``str``."""
    if isinstance(o, (np.floating, np.integer)):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    if hasattr(o, "to_dict"):
        return o.to_dict()
    return str(o)
