"""A design study (:mod:`hexapod_gym.study`) in the application: its problem, and its copy in a run directory.

A run started with ``--study FILE`` keeps the file's bytes as ``study.yaml`` in its run directory and records
in ``config.json`` (and ``summary.json``) the file's path, its SHA-256 and the values that differ from the
paper's study.  ``--resume`` reads the copy, and refuses a copy whose hash is no longer the recorded one.
"""

from __future__ import annotations

import hashlib
from dataclasses import replace
from pathlib import Path

from ..study import Study, load_study
from .problem import HexapodProblem

__all__ = ["STUDY_COPY", "study_problem", "keep_study", "run_study", "study_settings"]

#: The study file's copy in a run directory.
STUDY_COPY = "study.yaml"


def study_settings(study: Study, measured_cycles: int | None = None):
    """The study's evaluation settings, with ``measured_cycles`` (``--cycles``) instead of its own if given."""
    if measured_cycles is None:
        return study.settings
    return replace(study.settings, measured_cycles=measured_cycles)


def study_problem(study: Study, measured_cycles: int | None = None, cls=HexapodProblem, **kwargs) -> HexapodProblem:
    """The problem of ``study`` (a :class:`HexapodProblem`, or ``cls`` with the same arguments and ``kwargs``)."""
    args = study.problem_kwargs()
    args["settings"] = study_settings(study, measured_cycles)
    return cls(**args, **kwargs)


def keep_study(run_dir: Path, study: Study) -> Path:
    """Write the study file's bytes into ``run_dir`` as :data:`STUDY_COPY`."""
    copy = Path(run_dir) / STUDY_COPY
    copy.write_bytes(study.text.encode("utf-8"))
    return copy


def run_study(run_dir: Path, config: dict, given: str | None = None) -> Study | None:
    """The study of the run in ``run_dir`` (``None``: a run without one), from its copy, checked against the
    hash ``config.json`` recorded; ``given``: a study file named on the command line with ``--resume``, which
    must be the same file."""
    record = config.get("study")
    if record is None:
        if given is not None:
            raise ValueError(f"{run_dir} was started without a study file; --study cannot be given to its --resume")
        return None
    if not (isinstance(record, dict) and isinstance(record.get("sha256"), str)):
        raise ValueError(f"{Path(run_dir) / 'config.json'}: 'study' must record the study file's sha256, got "
                         f"{record!r:.80}")
    copy = Path(run_dir) / STUDY_COPY
    if not copy.is_file():
        raise FileNotFoundError(f"{copy} is missing: the run was started with a study file, and --resume reads its "
                                f"copy (put it back)")
    digest = hashlib.sha256(copy.read_bytes()).hexdigest()
    if digest != record["sha256"]:
        raise ValueError(f"{copy} has changed since the run started (sha256 {digest[:12]}…, recorded "
                         f"{record['sha256'][:12]}…); a resumed run continues the study it started with (start a "
                         f"new run for the changed study)")
    if given is not None:
        other = hashlib.sha256(Path(given).read_bytes()).hexdigest()
        if other != digest:
            raise ValueError(f"--study {given} is not the study file {run_dir} was started with (sha256 "
                             f"{other[:12]}…, the run's {digest[:12]}…); --resume continues the run's own study")
    return load_study(copy)
