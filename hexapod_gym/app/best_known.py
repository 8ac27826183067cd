"""Best-known values of the benchmark instances, and their check: ``hexapod-gym verify FILE``.

A best-known file is a CSV, one row per claim, with the columns :data:`COLUMNS`:

==================  ==========================================================================================
``instance``        the instance id (:mod:`hexapod_gym.instances`)
``fidelity``        how the design is evaluated: a named fidelity level (``converged``, the paper's protocol;
                    ``medium``; ``low``: :data:`hexapod_gym.fidelity.FIDELITIES`, on the instance's scenario set,
                    which must be the level's), or ``measured_cycles=N`` (the converged level's integrator and
                    step with N measured cycles, on the instance's own scenarios)
``budget``          evaluations the search spent to find the design (0: no search, a baseline)
``fitness``         the claimed fitness, written exactly (Python's ``repr`` of the float: it reads back to the
                    same bits)
``how_found``       the optimiser, seed and where its run is kept
``versions``        hexapod-gym and MuJoCo versions of the evaluation the claim was made with
one per parameter   the design, all 19 parameters in SI units, exactly; those the instance does not optimise
                    are its initial-structure values
==================  ==========================================================================================

:func:`verify` evaluates each row's design on its instance at its fidelity and compares the fitness with the
claim bit for bit (an evaluation is deterministic: the same morphology, scenarios and settings give the same
bits).  A row is *confirmed* when they are equal, *refuted* when they differ or when the design does not hold the
instance's fixed parameters at their values.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

from .._validate import parse_real
from ..fidelity import FIDELITIES
from ..fitness import MAX_MEASURED_CYCLES, EvaluationSettings
from ..instances import instance
from ..morphology import PARAMETER_NAMES
from .problem import HexapodProblem

__all__ = ["COLUMNS", "Claim", "Verdict", "read_claims", "write_claims", "verify", "claim_problem"]

#: The columns of a best-known file, in order (module docstring).
COLUMNS: tuple[str, ...] = ("instance", "fidelity", "budget", "fitness", "how_found", "versions", *PARAMETER_NAMES)


def _fidelity_arguments(fidelity: str) -> dict:
    """``HexapodProblem.from_instance``'s arguments for a claim's ``fidelity``: a level name of
    :data:`~hexapod_gym.fidelity.FIDELITIES` or ``measured_cycles=N`` (1 … 100); anything else is a ``ValueError``."""
    if fidelity in FIDELITIES:
        return {"fidelity": fidelity}
    key, _, value = fidelity.partition("=")
    if key == "measured_cycles" and value.isascii() and value.isdigit() and 1 <= int(value) <= MAX_MEASURED_CYCLES:
        return {"settings": EvaluationSettings(measured_cycles=int(value))}
    raise ValueError(f"fidelity {fidelity!r} is unknown; valid: {', '.join(FIDELITIES)} (the named levels), "
                     f"measured_cycles=N with N in [1, {MAX_MEASURED_CYCLES}]")


def claim_problem(instance_id: str, fidelity: str) -> HexapodProblem:
    """The problem a claim is evaluated on: instance ``instance_id`` at ``fidelity`` (module docstring)."""
    return HexapodProblem.from_instance(instance_id, **_fidelity_arguments(fidelity))


@dataclass(frozen=True)
class Claim:
    """One row of a best-known file (module docstring)."""

    instance: str
    fidelity: str
    budget: int
    fitness: float
    how_found: str
    versions: str
    design: dict[str, float]

    def row(self) -> dict[str, str]:
        return {"instance": self.instance, "fidelity": self.fidelity, "budget": str(self.budget),
                "fitness": repr(self.fitness), "how_found": self.how_found, "versions": self.versions,
                **{n: repr(float(self.design[n])) for n in PARAMETER_NAMES}}


@dataclass(frozen=True)
class Verdict:
    """The check of one claim: ``confirmed``, the re-evaluated ``fitness`` and why not, if refuted."""

    line: int
    claim: Claim
    confirmed: bool
    fitness: float
    reason: str = ""

    def text(self) -> str:
        c = self.claim
        head = f"line {self.line}: {c.instance} at {c.fidelity}, claimed {c.fitness!r}"
        if self.confirmed:
            return f"{head}: confirmed (re-evaluated {self.fitness!r}, the same bits)"
        return f"{head}: REFUTED ({self.reason})"


def read_claims(path) -> list[tuple[int, Claim]]:
    """The claims of a best-known file with their line numbers; a malformed row is a one-line ``ValueError``
    naming the file, the line and the column."""
    path = Path(path)
    with path.open(newline="") as fh:
        reader = csv.DictReader(fh)
        header = tuple(reader.fieldnames or ())
        if header != COLUMNS:
            missing = [c for c in COLUMNS if c not in header]
            extra = [c for c in header if c not in COLUMNS]
            raise ValueError(f"{path}: the header must be the columns {', '.join(COLUMNS)} in that order"
                             + (f"; missing {', '.join(missing)}" if missing else "")
                             + (f"; unknown {', '.join(extra)}" if extra else ""))
        out = []
        for row in reader:
            line = reader.line_num
            where = f"{path}:{line}"
            if not row["instance"]:
                raise ValueError(f"{where}: column instance is empty")
            try:
                instance(row["instance"])
                _fidelity_arguments(row["fidelity"])
            except ValueError as exc:
                raise ValueError(f"{where}: {exc}") from None
            budget = row["budget"]
            if not (budget.isascii() and budget.isdigit()):
                raise ValueError(f"{where}: column budget must be an integer ≥ 0, got {budget!r}")
            values = {}
            for name in ("fitness", *PARAMETER_NAMES):
                try:
                    values[name] = parse_real(name, row[name])
                except ValueError:
                    raise ValueError(f"{where}: column {name} must be a finite decimal number, got {row[name]!r}") \
                        from None
                if not math.isfinite(values[name]):
                    raise ValueError(f"{where}: column {name} must be finite, got {row[name]!r}")
            out.append((line, Claim(row["instance"], row["fidelity"], int(budget), values.pop("fitness"),
                                    row["how_found"], row["versions"], values)))
    if not out:
        raise ValueError(f"{path}: no rows")
    return out


def write_claims(path, claims) -> None:
    """Write ``claims`` as a best-known file."""
    with Path(path).open("w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=COLUMNS, lineterminator="\n")
        writer.writeheader()
        for claim in claims:
            writer.writerow(claim.row())


def evaluate_claim(claim: Claim) -> tuple[float, str]:
    """``(fitness, reason)``: the claim's design evaluated on its instance at its fidelity; ``reason`` is not
    empty when the design is not a point of the instance (a fixed parameter off its value)."""
    problem = claim_problem(claim.instance, claim.fidelity)
    off = [n for n, v in problem.fixed.items() if claim.design[n] != v]
    if off:
        return math.nan, (f"{', '.join(off)} not at the initial structure's value, which instance {claim.instance} "
                          f"holds fixed")
    return problem.evaluate([claim.design[n] for n in problem.space.names]).fitness, ""


def verify(path) -> list[Verdict]:
    """Re-evaluate every claim of the best-known file ``path`` (module docstring)."""
    verdicts = []
    for line, claim in read_claims(path):
        fitness, reason = evaluate_claim(claim)
        if not reason and fitness.hex() != claim.fitness.hex():
            reason = f"re-evaluated {fitness!r}, {fitness - claim.fitness:+.3g} from the claim"
        verdicts.append(Verdict(line, claim, not reason, fitness, reason))
    return verdicts
