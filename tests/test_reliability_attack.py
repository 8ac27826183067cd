"""benchmarks/reliability_attack.py --quick: every attack on the application side is refused or handled."""

import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow  # benchmark scripts: python -m pytest -m slow

SCRIPT = Path(__file__).resolve().parents[1] / "benchmarks" / "reliability_attack.py"


def test_quick_attack_finds_no_failure(tmp_path):
    done = subprocess.run([sys.executable, str(SCRIPT), "--quick"], capture_output=True, text=True, timeout=600,
                          cwd=tmp_path)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-2000:]
    table = done.stdout.split("\n\n")[0].splitlines()[2:]
    rows = {line.split()[0]: line.split()[1:] for line in table if line[:1].isalpha() and line.split()[-1].isdigit()}
    for category in ("api", "env", "cli", "run", "fuzzed", "determinism", "total"):  # first words
        assert category in rows, done.stdout
    assert rows["total"][1:] == ["0", "0"] and int(rows["total"][0]) > 100
    assert sorted(p.name for p in tmp_path.iterdir()) == []  # nothing written into the working directory
