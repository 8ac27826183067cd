"""What installing an extra costs: packages, bytes downloaded and bytes installed, the README's way or ways.

Each way is a list of ``pip install`` commands run, in order, in a new virtual environment (``python -m venv``):

* ``pypi`` — ``pip install -e '<checkout>[rl]'``: everything from PyPI (on Linux, PyTorch's CUDA build);
* ``torch-cpu-first`` — ``pip install torch --index-url https://download.pytorch.org/whl/cpu`` and then the same:
  PyTorch's CPU build from PyTorch's own index, which the second command keeps.  Where that index cannot be reached,
  ``--torch-wheel FILE`` installs a CPU wheel fetched from it before (the report names the file).

pip runs isolated from this host's configuration (``PIP_CONFIG_FILE`` set to the null device, no ``PIP_*`` variable
but the certificate and the timeout) and without a cache, so it resolves and downloads what a fresh machine would;
``--host-config`` keeps the host's instead (its constraints and local wheels, named in the report).  Measured per
installed distribution (``pip install --report``): its version, the size of the archive pip fetched (an HTTP
``HEAD`` of its URL, or the file's size for a local one) and its installed bytes (the files its ``RECORD`` lists);
per way: the venv's growth in bytes (apparent sizes, the new venv's own pip excluded).

Outputs (``--out``): ``packages.csv`` (way, name, version, download_bytes, installed_bytes) and ``report.md``.
``python benchmarks/install_size.py`` (both ways: gigabytes of downloads), ``--ways``, ``--extra``; ``--quick``: the
checkout alone without its dependencies (``--no-deps``), a test that the table is made, not a measurement.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import tomllib
import urllib.request
from pathlib import Path

import pandas as pd

from provenance import header

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "benchmarks" / "results" / "install_size"
TORCH_CPU_INDEX = "https://download.pytorch.org/whl/cpu"
#: the groups the report sums, by distribution name (the rest: "other")
GROUPS = (("PyTorch", lambda n: n == "torch"), ("CUDA libraries", lambda n: n.startswith("nvidia-")),
          ("Triton", lambda n: n == "triton"))
#: what a venv's python prints: every distribution with its installed bytes
_SIZES = """
import importlib.metadata as md, json, os
out = {}
for d in md.distributions():
    total = 0
    for f in d.files or ():
        p = d.locate_file(f)
        if os.path.isfile(p) and not os.path.islink(p):
            total += os.path.getsize(p)
    out[d.metadata["Name"]] = total
print(json.dumps(out))
"""


def ways(extra: str, quick: bool, torch_wheel: Path | None = None) -> dict[str, list[list[str]]]:
    project = f"{ROOT}[{extra}]" if extra else str(ROOT)
    if quick:
        return {"quick": [["-e", str(ROOT), "--no-deps"]]}
    torch = [str(torch_wheel)] if torch_wheel is not None else ["torch", "--index-url", TORCH_CPU_INDEX]
    return {"pypi": [["-e", project]], "torch-cpu-first": [torch, ["-e", project]]}


def pip_env(host_config: bool) -> dict[str, str]:
    if host_config:
        return dict(os.environ)
    env = {k: v for k, v in os.environ.items() if not k.startswith("PIP_") or k in ("PIP_CERT", "PIP_DEFAULT_TIMEOUT")}
    env.update(PIP_CONFIG_FILE=os.devnull, PIP_DISABLE_PIP_VERSION_CHECK="1")
    return env


def tree_bytes(path: Path) -> int:
    """Apparent size of every regular file under ``path``."""
    total = 0
    for root, _, files in os.walk(path):
        for name in files:
            p = os.path.join(root, name)
            if os.path.isfile(p) and not os.path.islink(p):
                total += os.path.getsize(p)
    return total


def archive_bytes(url: str) -> float:
    """The size of the archive at ``url``: a local file's size, or the ``Content-Length`` of an HTTP ``HEAD``
    (NaN where neither answers)."""
    if url.startswith("file://"):
        path = Path(urllib.request.url2pathname(url[len("file://"):]))
        return float(path.stat().st_size) if path.is_file() else float("nan")
    try:
        with urllib.request.urlopen(urllib.request.Request(url, method="HEAD"), timeout=60) as answer:
            length = answer.headers.get("Content-Length")
        return float(length) if length else float("nan")
    except OSError:
        return float("nan")


def measure(name: str, commands: list[list[str]], env: dict[str, str], scratch: Path) -> tuple[list[dict], dict]:
    venv = scratch / name
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
    python = str(venv / "bin" / "python")
    before = json.loads(subprocess.run([python, "-c", _SIZES], check=True, capture_output=True, text=True).stdout)
    start = tree_bytes(venv)
    installed: dict[str, dict] = {}
    for k, args in enumerate(commands):
        report = scratch / f"{name}-{k}.json"
        command = [python, "-m", "pip", "install", "--no-cache-dir", "--report", str(report), *args]
        if subprocess.run(command, env=env).returncode != 0:
            raise SystemExit(f"install_size.py: way {name!r}: `pip install {' '.join(args)}` failed (pip's output "
                             f"above); the ways measured before it are in --out")
        for item in json.loads(report.read_text())["install"]:
            installed[item["metadata"]["name"]] = item
    sizes = json.loads(subprocess.run([python, "-c", _SIZES], check=True, capture_output=True, text=True).stdout)
    rows = []
    for dist, item in installed.items():
        url = item["download_info"]["url"]
        local_tree = url.startswith("file://") and "dir_info" in item["download_info"]  # the checkout itself
        rows.append({"way": name, "name": dist, "version": item["metadata"]["version"],
                     "download_bytes": float("nan") if local_tree else archive_bytes(url),
                     "installed_bytes": sizes.get(dist, float("nan")), "source": "checkout" if local_tree else url})
    growth = tree_bytes(venv) - start
    shown = [["." + a[len(str(ROOT)):] if a.startswith(str(ROOT)) else a for a in args] for args in commands]
    return rows, {"way": name, "commands": ["pip install " + " ".join(a) for a in shown],  # from the checkout
                  "packages": len(rows), "venv_growth_bytes": growth,
                  "preinstalled": sorted(d for d in before if d not in installed)}


def gb(x: float) -> str:
    return "—" if pd.isna(x) else f"{x / 1e9:.2f} GB"


def report(table: pd.DataFrame, summaries: list[dict], head: str, host_config: bool) -> str:
    config = ("as this host's pip configuration (`pip config list`: its constraints and local wheels)" if host_config
              else "isolated from this host's configuration (no config file, no constraints, no local wheels), "
              "without a cache: what a fresh machine resolves and downloads")
    lines = ["# Install size", "", head, f"pip: {config}."]
    wheels = sorted({a for s in summaries for c in s["commands"] for a in c.split() if a.endswith(".whl")})
    if wheels:
        lines.append(f"A wheel installed from a file (`--torch-wheel`, PyTorch's index not reached from this host): "
                     f"{', '.join(f'`{Path(w).name}`' for w in wheels)}; its size is the file's.")
    lines.append("")
    lines += ["| way | commands | packages | downloaded | installed (files of the distributions) | venv growth |"
              " of it: " + ", ".join(g for g, _ in GROUPS) + ", other |",
              "|---|---|---|---|---|---|---|"]
    for s in summaries:
        t = table[table.way == s["way"]]
        parts = []
        rest = pd.Series(True, index=t.index)
        for _, match in GROUPS:
            hit = t.name.str.lower().map(match)
            parts.append(gb(t.installed_bytes[hit].sum()) if hit.any() else "—")
            rest &= ~hit
        parts.append(gb(t.installed_bytes[rest].sum()))
        unknown = int((t.download_bytes.isna() & (t.source != "checkout")).sum())  # an archive HEAD did not size
        fetched = gb(t.download_bytes.sum(min_count=1)) + (f" and {unknown} archive(s) of unknown size" if unknown
                                                           else "")
        lines.append(f"| {s['way']} | {'; '.join(f'`{c}`' for c in s['commands'])} | {s['packages']} | "
                     f"{fetched} | {gb(t.installed_bytes.sum())} | "
                     f"{gb(s['venv_growth_bytes'])} | {' / '.join(parts)} |")
    lines += ["", "The largest distributions:", "", "| way | name | version | downloaded | installed |",
              "|---|---|---|---|---|"]
    for s in summaries:
        for r in table[table.way == s["way"]].nlargest(5, "installed_bytes").itertuples():
            lines.append(f"| {r.way} | {r.name} | {r.version} | {gb(r.download_bytes)} | {gb(r.installed_bytes)} |")
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--extra", default="rl", help="the project's extra to install (default rl; empty: the core)")
    ap.add_argument("--ways", nargs="+", choices=("pypi", "torch-cpu-first"), help="default: both")
    ap.add_argument("--host-config", action="store_true", help="keep this host's pip configuration")
    ap.add_argument("--torch-wheel", type=Path, help="torch-cpu-first: install this CPU wheel of PyTorch (fetched "
                    "from its index before) instead of asking the index")
    ap.add_argument("--out", type=Path, default=OUT)
    ap.add_argument("--quick", action="store_true", help="the checkout alone, --no-deps")
    args = ap.parse_args(argv)
    extras = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["optional-dependencies"]
    if args.extra and args.extra not in extras:
        ap.error(f"--extra must be one of the project's extras ({', '.join(extras)}) or empty; got {args.extra!r}")
    if args.torch_wheel is not None and not (args.torch_wheel.is_file() and args.torch_wheel.suffix == ".whl"):
        ap.error(f"--torch-wheel must be a wheel file (.whl) of PyTorch; got {args.torch_wheel}")
    table = ways(args.extra, args.quick, args.torch_wheel.resolve() if args.torch_wheel else None)
    chosen = list(table) if args.quick or not args.ways else args.ways
    env = pip_env(args.host_config)
    rows, summaries, head = [], [], header()
    args.out.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="install_size-") as scratch:
        for name in chosen:
            got, summary = measure(name, table[name], env, Path(scratch))
            rows += got
            summaries.append(summary)
            frame = pd.DataFrame(rows)  # kept as each way ends
            frame.to_csv(args.out / "packages.csv", index=False)
            (args.out / "summary.json").write_text(json.dumps(summaries, indent=1) + "\n")
            text = report(frame, summaries, head, args.host_config)
            (args.out / "report.md").write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
