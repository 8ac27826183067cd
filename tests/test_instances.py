"""Benchmark instances with ids, best-known files and ``hexapod-gym verify``."""

from __future__ import annotations

import csv
import math
from pathlib import Path

import pytest

from hexapod_gym.app.best_known import Claim, evaluate_claim, read_claims, verify, write_claims
from hexapod_gym.app.cli import main
from hexapod_gym.app.problem import HexapodProblem
from hexapod_gym.fitness import EvaluationSettings
from hexapod_gym.instances import PAIR, SUBSPACES, instance, instances
from hexapod_gym.morphology import PARAMETER_NAMES, Morphology

ROOT = Path(__file__).resolve().parents[1]
CHEAP = EvaluationSettings(measured_cycles=1)


def test_instance_ids_and_subspaces():
    ids = instances()
    assert "full19-eq13" in ids and "pair-flat" in ids and len(ids) == len(SUBSPACES) * 6
    assert instance("full19-eq13").parameters == PARAMETER_NAMES
    step1, step2 = SUBSPACES["step1"], SUBSPACES["step2"]
    assert len(step1) == 10 and len(step2) == 11
    # step 2 is what step 1 left, and the two parameters the paper carried over
    assert set(step2) - set(step1) == set(PARAMETER_NAMES) - set(step1)
    assert set(step1) & set(step2) == {"body_height", "inner_trajectory_y_offset"}
    assert set(SUBSPACES["pair"]) == set(PAIR)
    assert [w.name for w in instance("step1-slopes40").scenarios] == ["uphill40", "downhill40"]
    with pytest.raises(ValueError, match="unknown instance 'nope'; valid: full19-eq13, "):
        instance("nope")


def test_from_instance_holds_the_rest_at_the_initial_structure():
    p = HexapodProblem.from_instance("pair-flat", CHEAP)
    assert p.space.dim == 2 and p.instance_id == "pair-flat" and p.describe()["instance"] == "pair-flat"
    initial = Morphology().to_dict()
    assert p.fixed == {n: v for n, v in initial.items() if n not in PAIR}
    assert [w.name for w in p.scenarios] == ["flat"]
    assert p.evaluate(p.space.x0).fitness == 3.0  # the initial structure scores 3 per scenario (Eq. 12)


def test_adapters_name_the_instance():
    from optimizers.integrations.ioh import IOHProblem

    assert IOHProblem(HexapodProblem.from_instance("step2-flat", CHEAP)).name == "hexapod_gym_step2-flat"


def test_cli_instance_refuses_scenario(capsys):
    assert main(["optimize", "--instance", "pair-flat", "--scenario", "flat", "--budget", "2"]) == 2
    assert "--instance cannot be given with --scenario" in capsys.readouterr().err
    assert main(["optimize", "--instance", "pair-x", "--budget", "2"]) == 2
    assert "unknown instance 'pair-x'" in capsys.readouterr().err


def test_cli_lists_instances(capsys):
    assert main(["instances"]) == 0
    out = capsys.readouterr().out
    assert "step1-eq13         10 parameters  2·flat + uphill30 + downhill30" in out


def _baseline(tmp_path) -> Path:
    claim = Claim("pair-flat", "measured_cycles=1", 0, 0.0, "test", "test", Morphology().to_dict())
    fitness, reason = evaluate_claim(claim)
    assert not reason
    path = tmp_path / "claims.csv"
    write_claims(path, [Claim(**{**vars(claim), "fitness": fitness})])
    return path


def test_verify_confirms_a_true_claim_and_refutes_a_tampered_one(tmp_path, capsys):
    path = _baseline(tmp_path)
    (verdict,) = verify(path)
    assert verdict.confirmed and verdict.fitness == 3.0
    assert main(["verify", str(path)]) == 0
    assert "confirmed" in capsys.readouterr().out
    # the same claim one bit off
    rows = list(csv.DictReader(path.open()))
    rows[0]["fitness"] = repr(math.nextafter(3.0, 4.0))
    with path.open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]), lineterminator="\n")
        w.writeheader()
        w.writerows(rows)
    (verdict,) = verify(path)
    assert not verdict.confirmed and "re-evaluated 3.0" in verdict.reason
    assert main(["verify", str(path)]) == 1
    assert "REFUTED" in capsys.readouterr().out


def test_verify_refutes_a_design_off_the_instance(tmp_path):
    design = {**Morphology().to_dict(), "body_height": 0.1}  # pair-flat holds body_height at 0.12
    path = tmp_path / "claims.csv"
    write_claims(path, [Claim("pair-flat", "measured_cycles=1", 0, 3.0, "test", "test", design)])
    (verdict,) = verify(path)
    assert not verdict.confirmed and "body_height not at the initial structure's value" in verdict.reason


def test_a_claim_at_a_named_fidelity_level_is_evaluated_at_that_level(tmp_path):
    design = Morphology(body_height=0.095, foot_damping=310.0).to_dict()
    problem = HexapodProblem.from_instance("full19-eq13", fidelity="medium")
    fitness = problem.evaluate([design[n] for n in problem.space.names]).fitness
    path = tmp_path / "claims.csv"
    write_claims(path, [Claim("full19-eq13", "medium", 0, fitness, "test", "test", design)])
    (verdict,) = verify(path)
    assert verdict.confirmed and verdict.fitness.hex() == fitness.hex()
    # a level fixes its scenario set: on an instance of another set it is refused, not evaluated elsewhere
    write_claims(path, [Claim("pair-flat", "medium", 0, fitness, "test", "test", Morphology().to_dict())])
    with pytest.raises(ValueError, match="fidelity 'medium' sets the scenarios"):
        verify(path)


def test_malformed_claims_are_one_line_errors(tmp_path, capsys):
    path = _baseline(tmp_path)
    text = path.read_text().replace("measured_cycles=1", "cycles=1")
    path.write_text(text)
    with pytest.raises(ValueError, match=r"claims.csv:2: fidelity .cycles=1. is unknown; valid: converged, medium"):
        read_claims(path)
    assert main(["verify", str(path)]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "fidelity 'cycles=1' is unknown" in err


@pytest.mark.slow
def test_shipped_best_known_values_are_confirmed():
    verdicts = verify(ROOT / "benchmarks" / "reference" / "best_known.csv")
    assert verdicts and all(v.confirmed for v in verdicts), [v.text() for v in verdicts]
