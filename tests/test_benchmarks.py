"""Benchmark scripts run: each at tiny sizes into a temporary file, printing its targets with pass or miss and
writing the JSON it documents (the figures themselves are the benchmarks' business, not the tests')."""

from __future__ import annotations

import json
import math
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


def _finite(*values) -> bool:
    return all(isinstance(v, (int, float)) and math.isfinite(v) for v in values)


def test_bench_planner(tmp_path):
    out = tmp_path / "planner.json"
    text = _run("bench_planner.py", "--sizes", "1", "2", "3", "4", "5", "--rounds", "2", "--baseline", "none",
                "--opt=-O0", "--out", str(out))
    r = json.loads(out.read_text())
    assert [(x["row"], x["obstacles"]) for x in r["rows"]][:4] == [("static", n) for n in (1, 2, 3, 4)]
    assert {x["row"] for x in r["rows"]} >= {"dynamic inputs", "world", "large", "used 10/1000", "native", "boxer_panda"}
    assert all(_finite(x["c_step_us"], x["build_s"]) and x["c_step_us"] > 0 and x["c_failures"] == 0
               for x in r["rows"])
    assert r["baseline"] == [] and not any("baseline" in name for name in r["targets"])
    assert all(_finite(t["value"]) and isinstance(t["pass"], bool) for t in r["targets"].values())
    assert text.count("PASS") + text.count("MISS") == len(r["targets"])


def test_bench_broad_phase(tmp_path):
    out = tmp_path / "broad.json"
    text = _run("bench_broad_phase.py", "--rounds", "2", "--states", "2", "--influences", "0.25", "--episode-seeds",
                "1", "--episode-influences", "0.5", "--opt=-O0", "--out", str(out))
    r = json.loads(out.read_text())
    assert {(x["planner"], x["obstacles"]) for x in r["rows"]} == {(p, n) for p in ("every", "broad")
                                                                 for n in (10, 1000, 10_000)}
    assert all(_finite(x["c_step_us"]) and x["c_step_us"] > 0 for x in r["rows"])
    assert r["work_bytes"]["every"] > 0 and all(_finite(e["max"], e["median"]) for e in r["errors"])
    assert {(e["influence"], e["scenario"]) for e in r["episodes"]} == {(i, s) for i in (None, 0.5)
                                                                      for s in ("ring", "table", "dynamic")}
    assert all(_finite(e["cost_mean"]) and e["reached"] <= e["episodes"] == 1 for e in r["episodes"])
    assert text.count("PASS") + text.count("MISS") == len(r["targets"]) == 2


def test_bench_sim(tmp_path):
    out = tmp_path / "sim.json"
    text = _run("bench_sim.py", "--repeats", "1", "--scenarios", "ring", "dynamic", "--out", str(out))
    r = json.loads(out.read_text())
    assert [(x["scenario"], x["contacts"]) for x in r["rows"]] == [
        ("ring", "pairs"), ("ring", "broadphase"), ("dynamic", "pairs"), ("dynamic", "broadphase")]
    assert all(_finite(x["episode_s"], x["planner_s"], x["physics_s"]) and x["steps"] == 600 for x in r["rows"])
    t = r["targets"]
    assert t["pass"] == (t["ring_episode_s"] <= t["target_s"]) and ("pass" in text or "MISS" in text)


def test_bench_scene(tmp_path):
    out = tmp_path / "scene.json"
    _run("bench_scene.py", "--repeats", "1", "--out", str(out))
    r = json.loads(out.read_text())
    assert [(b["robot"], b["collision"]) for b in r["builds"]] == [
        ("panda", "urdf"), ("panda", "spheres"), ("kinova", "urdf"), ("kinova", "spheres")]
    assert all(_finite(b["first_s"], b["again_s"]) for b in r["builds"]) and r["builds"][2]["meshes"] > 0
    ring, through = r["episodes"]
    assert ring["contact_steps"] == 0 and through["contact_steps"] == through["physics_steps"] > 0


def test_bench_spheres(tmp_path):
    out = tmp_path / "spheres.json"
    _run("bench_spheres.py", "--robots", "iiwa7", "--out", str(out))
    r = json.loads(out.read_text())
    assert [x["fit"] for x in r["rows"]] == [{"tolerance": 0.04}, {"tolerance": 0.03}, {"per_link": 2}]
    assert all(x["robot"] == "iiwa7" and x["spheres"] > 0 and _finite(x["excess_max"], x["fit_s"]) for x in r["rows"])
    assert r["targets"]["pass"] == all(x["within_tolerance"] for x in r["rows"])


def test_bench_storage(tmp_path):
    """Memory, journal file and SQLite (PostgreSQL only with --postgres)."""
    out = tmp_path / "storage.json"
    _run("bench_storage.py", "--trials", "3", "--repeats", "1", "--out", str(out))
    r = json.loads(out.read_text())
    assert [x["storage"] for x in r["rows"]] == ["memory", "journal file", "sqlite (Optuna defaults)",
                                                 "sqlite (fabgen)"]
    assert all(_finite(x["ms_per_trial"], x["overhead_ms"]) and x["ms_per_trial"] > 0 for x in r["rows"])


def test_bench_pareto(tmp_path):
    out = tmp_path / "pareto.json"
    _run("bench_pareto.py", "--trials", "3", "--seeds", "2", "--out", str(out))
    r = json.loads(out.read_text())
    assert r["trials"] == 3 and len(r["rows"]) == 5
    assert all(len(x["hypervolume"]) == 2 and 0 <= x["hypervolume_mean"] <= 1 and _finite(x["best_weighted_mean"])
               and all(1 <= n <= 3 for n in x["front_size"]) for x in r["rows"])


def test_compare_reference_without_its_venv_and_render_only(tmp_path):
    p = subprocess.run([sys.executable, str(BENCH / "compare_reference.py"), "--reference-python",
                        str(tmp_path / "missing" / "python"), "--out", str(tmp_path)], cwd=ROOT, capture_output=True,
                       text=True, timeout=120)
    assert p.returncode == 2 and "pip install fabrics==0.10.0" in p.stderr and "--reference-python" in p.stderr
    assert not any(tmp_path.iterdir())
    shutil.copy(BENCH / "results" / "compare_reference.json", tmp_path)
    _run("compare_reference.py", "--render-only", "--out", str(tmp_path))
    page = (tmp_path / "compare_reference.md").read_text()
    assert page == (BENCH / "results" / "compare_reference.md").read_text()   # the committed page is its JSON's
    assert "/work" not in page and str(ROOT) not in page and page.count("| + orientation | random |") == 2 and page.count("| + orientation |") == 5


def test_mobile_success(tmp_path):
    out = tmp_path / "mobile.json"
    _run("mobile_success.py", "--seeds", "1", "--out", str(out))
    r = json.loads(out.read_text())
    assert [x["row"] for x in r["rows"]] == ["mobile_reach, diff drive", "mobile_picking, diff drive",
                                             "mobile_reach, holonomic", "mobile_picking, holonomic",
                                             "ring, Panda (fixed base)"]
    assert all(x["all"]["n"] == 1 and _finite(x["all"]["final_distance_mean"], x["all"]["wall_time_mean"])
               for x in r["rows"])
    t = r["target"]
    assert t["pass"] == (t["ok"] >= t["need"])


def test_arm_trap(tmp_path):
    out = tmp_path / "arm_trap.json"
    _run("arm_trap.py", "--seeds", "1", "--held", "1", "--no-fitted", "--out", str(out))
    d = json.loads(out.read_text())
    rows = {r["row"]: r for r in d["rows"]}
    assert set(rows) == {f"shipped panda spec, {w}, {h}" for w in ("development", "held out")
                         for h in ("reactive", "way around")}
    reactive, routed = rows["shipped panda spec, development, reactive"], rows["shipped panda spec, development, way around"]
    assert reactive["episodes"][0]["plans"] is None and routed["episodes"][0]["plans"] >= 1   # seed 0 stalls
    assert not reactive["ok"] and d["target"]["ok_per_ten"] == [rows["shipped panda spec, held out, way around"]["ok"]]


def test_robot_matrix(tmp_path):
    out = tmp_path / "matrix.json"
    _run("robot_matrix.py", "--robots", "iiwa7", "--rounds", "2", "--duration", "2", "--states", "2", "--seeds", "1",
         "--build-only", "--out", str(out))
    r = json.loads(out.read_text())
    (row,) = r["rows"]
    assert row["robot"] == "iiwa7" and row["ring"]["n"] == row["table"]["n"] == len(r["seeds"])
    assert _finite(row["step"]["c_step_us"], row["step"]["ratio_to_panda_handmade"], row["build_O2"]["build_s"])
    assert r["passed"]["iiwa7"] == {s: row[s]["ok"] >= r["need"] for s in ("ring", "table")}
    assert r["build_only"] == []


def test_coverage(tmp_path):
    """The coverage of the shipped specs: fabgen's iiwa7 (primitive collision shapes, spheres fitted to them) is
    within the target; the Panda's paper spheres leave links without any primitive (reported, not infinite)."""
    out = tmp_path / "coverage.json"
    text = _run("coverage.py", "--specs", "panda", "iiwa7", "--out", str(out))
    r = {x["spec"]: x for x in json.loads(out.read_text())["rows"]}
    assert r["iiwa7"]["pass"] and r["iiwa7"]["worst_m"] <= 0.005 and not r["iiwa7"]["links_without_primitives"]
    assert not r["panda"]["pass"] and "panda_link1" in r["panda"]["links_without_primitives"]
    assert _finite(r["panda"]["worst_m"]) and "MISS" in text and "pass" in text


def test_scenario_success(tmp_path):
    out = tmp_path / "scenarios.json"
    _run("scenario_success.py", "--seeds", "1", "--out", str(out))
    r = json.loads(out.read_text())
    assert [x["row"] for x in r["rows"]][:4] == ["dynamic", "shelf", "table", "tracking"] and len(r["rows"]) == 10
    assert all(x["n"] == 1 for x in r["rows"]) and _finite(r["targets"]["tracking"]["lag_mean"])
    assert set(r["targets"]) == {"dynamic", "shelf", "table", "tracking"}
    assert all(t["pass"] == (t["ok"] >= t["need"]) for k, t in r["targets"].items() if k != "tracking")


def test_bench_ros(tmp_path):
    """The bridge as its own process, the echo node, both rates; every state counted as answered or missed."""
    from _ros import claim_domain

    out = tmp_path / "ros.json"
    with claim_domain() as domain:
        text = _run("bench_ros.py", "--seconds", "0.2", "--repeats", "20", "--domain-id", str(domain), "--out",
                    str(out), timeout=180)
    r = json.loads(out.read_text())
    rows = r["rows"]
    assert [(x["rate_hz"], x["states"]) for x in rows] == [(100.0, 20), (500.0, 100)]
    assert all(x["answered"] > 0 and x["answered"] + x["missed"] == x["states"] for x in rows)
    assert all(x["echo"]["states"] == x["states"] and x["echo"]["answered"] > 0 for x in rows)
    assert all(_finite(x["round_trip"]["median_ms"], x["publication"]["median_ms"], x["estimate"]["median_ms"],
                       x["echo"]["delivery"]["median_ms"], x["ratio_to_step"]) for x in rows)
    # a command is published after its state and received after its publication
    assert all(0 < x["publication"]["median_ms"] < x["round_trip"]["median_ms"] for x in rows)
    assert _finite(r["baseline"]["step_us"], r["baseline"]["core_plan_us"]) and r["machine"]["cpus"] >= 1
    assert len(r["targets"]) == 4 and all(t["met"] == (t["value"] <= t["target"]) for t in r["targets"].values())
    assert text.count("(met)") + text.count("(MISSED)") == len(r["targets"])


def test_bench_field(tmp_path):
    out = tmp_path / "field.json"
    text = _run("bench_field.py", "--rounds", "3", "--repeats", "1", "--points", "2000", "--out", str(out))
    r = json.loads(out.read_text())
    assert [c["samples"] for c in r["clouds"]] == [64, 128] and set(r["steps_us"]) == {"spheres", "field", "samples"}
    assert len(r["targets"]) == 3 and all(isinstance(t["pass"], bool) for t in r["targets"].values())
    assert ("PASS" in text or "MISS" in text) and "step against a 128^3 field" in text


def test_bench_broad_phase_sweep(tmp_path):
    out = tmp_path / "sweep.json"
    text = _run("bench_broad_phase_sweep.py", "--counts", "5", "30", "--rounds", "3", "--states", "2", "--out",
                str(out))
    r = json.loads(out.read_text())
    assert [row["in_use"] for row in r["rows"]] == [5, 30] and r["slots"] == 30
    assert all(row["every_us"] > 0 and row["broad_us"] > 0 for row in r["rows"]) and r["field"]["us"] > 0
    assert "field (128^3" in text


def test_circle_tracking(tmp_path):
    out = tmp_path / "circle.json"
    text = _run("circle_tracking.py", "--seeds", "1", "--out", str(out))
    r = json.loads(out.read_text())
    assert set(r["scenarios"]) == {"circle", "tracking"} and all(x["episodes"] == 1 for x in r["scenarios"].values())
    c = r["scenarios"]["circle"]
    assert r["targets"]["circle_lag"]["pass"] == (c["within_targets"] == 1)
    assert _finite(c["lag_mean"]) and "target circle_lag" in text and "target velocity_limits" in text
