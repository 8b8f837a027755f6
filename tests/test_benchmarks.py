"""Benchmark scripts run: each at tiny sizes into a temporary file, printing its targets with pass or miss and
writing the JSON it documents (the figures themselves are the benchmarks' business, not the tests')."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).parents[1]
BENCH = ROOT / "benchmarks"
needs_git = pytest.mark.skipif(shutil.which("git") is None or not (ROOT / ".git").exists(),
                               reason="the A/B benchmarks compare against a git revision")


def _run(script: str, *args: str, timeout: float = 600) -> str:
    p = subprocess.run([sys.executable, str(BENCH / script), *args], cwd=ROOT, capture_output=True, text=True,
                       timeout=timeout)
    assert p.returncode == 0, f"{script} {' '.join(args)}:\n{p.stdout}\n{p.stderr}"
    return p.stdout


def test_bench_tree(tmp_path):
    out = tmp_path / "tree.json"
    text = _run("bench_tree.py", "--slots", "1", "10", "--repeats", "2", "--out", str(out))
    r = json.loads(out.read_text())
    assert [row["obstacles"] for row in r["rows"]] == [1, 10]
    assert set(r["targets"]) == {"sx_instructions", "build_s"} and all("met" in t for t in r["targets"].values())
    assert "target sx_instructions" in text and ("(met)" in text or "(MISSED)" in text)


@needs_git
def test_bench_ab(tmp_path):
    """The --world variant (the spheres-only one is the same script with zero plane and box slots)."""
    out = tmp_path / "ab.json"
    text = _run("bench_ab.py", "--baseline", "HEAD", "--slots", "2", "--rounds", "2", "--repeats", "1",
                "--out", str(out), "--world")
    r = json.loads(out.read_text())
    assert (r["planes"], r["boxes"]) == (1, 4)
    assert r["ratio"] > 0 and r["met"] == (r["ratio"] <= r["target_ratio"]) and "target <= 1.03" in text


@needs_git
def test_bench_tune_ab(tmp_path):
    out = tmp_path / "tune_ab.json"
    text = _run("bench_tune.py", "--baseline", "HEAD", "--ab", "1", "--trials", "2", "--out", str(out))
    r = json.loads(out.read_text())
    assert set(r["jobs"]) == {"1", "2"} and all(j["ratio"] > 0 for j in r["jobs"].values())
    assert "target <= 1.05" in text
