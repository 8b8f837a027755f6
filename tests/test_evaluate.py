"""``fabgen evaluate`` and ``fabgen experiments`` through the real command line: a scenario file is one fixed
scenario, a parameter file tuned for another planner is refused (or used on purpose), every evaluation gets
its own folder, progress goes to stderr, the box plot's labels do not overlap, and the experiments compare
the paper's and the robust tuning protocol."""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import _build
import numpy as np
import pytest

from fabgen.codegen.manifest import load_manifest
from fabgen.params import index, manual_vector
from fabgen.params_file import save_params_file
from fabgen.sources import code_identity
from fabgen.tune.results_page import BENCHMARK_BLOCKS, held_out_worlds

REPO = Path(__file__).resolve().parents[1]
SCENARIO = """name: small
duration: 0.5
goal: {position: [0.5, 0.1, 0.5], direction: [1, 0, 0]}
obstacles:
  - {position: [0.5, -0.3, 0.5], radius: 0.05}
"""


def _fabgen(*args: object, cwd: Path = REPO) -> subprocess.CompletedProcess:
    """``fabgen ARGS`` in a fresh interpreter."""
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    return subprocess.run([sys.executable, "-m", "fabgen.cli", *map(str, args)], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=300)


@pytest.fixture(scope="module")
def panda() -> Path:
    return _build.build("panda").dir


@pytest.fixture(scope="module")
def experiment_planners() -> dict[str, Path]:
    """The planners ``fabgen experiments`` builds (each robot's shipped spec with the experiments' slots), built
    once for this file's runs of it, which find them in their build folder as up-to-date builds."""
    from fabgen.tune.experiment_plan import MAX_OBSTACLES, MOBILE_ROBOT, TRANSFER_ROBOTS

    return {robot: _build.build(robot, MAX_OBSTACLES).dir for robot in ("panda", *TRANSFER_ROBOTS, MOBILE_ROBOT)}


def _with_planners(build_dir: Path, planners: dict[str, Path]) -> None:
    for robot, built in planners.items():
        shutil.copytree(built, build_dir / robot)


@pytest.fixture()
def scenario(tmp_path) -> Path:
    path = tmp_path / "small.yaml"
    path.write_text(SCENARIO)
    return path


def test_a_scenario_file_is_evaluated_once_and_said_fixed(panda, scenario, tmp_path):
    proc = _fabgen("evaluate", panda, "--scenario", scenario, "--params", "manual", "random:1",
                   "--out", tmp_path / "o")
    assert proc.returncode == 0, proc.stderr
    assert "a fixed scenario" in proc.stdout and "1 episode per set" in proc.stdout
    assert "±" not in proc.stdout   # no spread of a single episode
    assert "2/2" in proc.stderr and "episode" in proc.stderr   # the progress bar, per episode
    report = json.loads((tmp_path / "o" / "evaluate.json").read_text())
    assert report["fixed_scenario"] and report["seeds"] is None
    assert [len(report["episodes"][k]) for k in ("manual", "random-0")] == [1, 1]
    refused = _fabgen("evaluate", panda, "--scenario", scenario, "--seeds", "5", "--out", tmp_path / "r")
    assert refused.returncode == 2 and "Traceback" not in refused.stderr
    assert "--seeds 5: scenario file" in refused.stderr and "one fixed scenario" in refused.stderr
    assert not (tmp_path / "r" / "evaluate.json").exists()


def test_a_parameter_file_for_another_planner_is_refused_unless_transfer(panda, scenario, tmp_path):
    ur5 = load_manifest(_build.build("ur5").dir)
    own = load_manifest(panda)
    vec = manual_vector()
    vec[index("B_max")] = 9.5
    (tmp_path / "ur5").mkdir()
    foreign = save_params_file(tmp_path / "ur5" / "best.yaml", vec,
                               {"planner": ur5["name"], "spec_hash": ur5["spec_hash"]})
    old = save_params_file(tmp_path / "old.yaml", vec, {"study": "from before"})
    proc = _fabgen("evaluate", panda, "--scenario", scenario, "--params", foreign, "--json", "--out", tmp_path / "a")
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    [line] = [x for x in proc.stderr.splitlines() if "error" in x]
    assert f"tuned for planner ur5 (spec hash {ur5['spec_hash'][:12]})" in line
    assert f"not for planner panda (spec hash {own['spec_hash'][:12]})" in line and "--allow-transfer" in line
    proc = _fabgen("evaluate", panda, "--scenario", scenario, "--params", foreign, old, "--allow-transfer",
                   "--json", "--out", tmp_path / "b")
    assert proc.returncode == 0, proc.stderr
    assert "note:" in proc.stderr and "used as a transfer" in proc.stderr
    assert f"{old} records no planner" in proc.stderr   # an older file loads, with a note
    report = json.loads(proc.stdout)
    assert report["tuned_for"] == {"ur5": {"planner": "ur5", "spec_hash": ur5["spec_hash"]},
                                   "old": {"planner": None, "spec_hash": None}}
    assert [s["label"] for s in report["sets"]] == ["ur5", "old"]
    # the transfer ran the file's values: the two sets hold the same vector, so their episodes agree
    assert report["episodes"]["ur5"][0]["cost"] == report["episodes"]["old"][0]["cost"]
    same = save_params_file(tmp_path / "same.yaml", vec, {"planner": own["name"], "spec_hash": own["spec_hash"]})
    proc = _fabgen("evaluate", panda, "--scenario", scenario, "--params", same, "--json", "--out", tmp_path / "c")
    assert proc.returncode == 0 and "note:" not in proc.stderr, proc.stderr


def test_every_evaluation_gets_its_own_folder(panda, scenario):
    folder = Path(panda) / "evaluate"
    before = set(folder.iterdir()) if folder.is_dir() else set()
    runs = [("manual",), ("random:1",), ("manual",)]
    outs = []
    for params in runs:
        proc = _fabgen("evaluate", panda, "--scenario", scenario, "--params", *params, "--json", "--quiet")
        assert proc.returncode == 0, proc.stderr
        assert proc.stderr == ""   # --quiet and --json: no progress bar
        outs.append(Path(json.loads(proc.stdout)["files"]["json"]).parent)
    assert outs[0] != outs[1] and outs[0] == outs[2]   # another evaluation, another folder; the same, the same
    assert outs[0].name.startswith("small-manual-fixed-") and outs[1].name.startswith("small-random1-fixed-")
    assert set(folder.iterdir()) - before == {outs[0], outs[1]}
    assert json.loads((outs[0] / "evaluate.json").read_text())["sets"][0]["label"] == "manual"
    scenario.write_text(SCENARIO.replace("0.05}", "0.06}"))   # the same name, another scenario
    proc = _fabgen("evaluate", panda, "--scenario", scenario, "--params", "manual", "--json", "--quiet")
    assert Path(json.loads(proc.stdout)["files"]["json"]).parent not in outs


def test_box_plot_labels_do_not_overlap():
    from fabgen.tune.plots import box_figure

    labels = ["manual"] + [f"random-{i}" for i in range(7)] + ["ur5, ring: panda-ring-tuned",
                                                              "xarm7, ring: a much longer label of a parameter set"]
    rng = np.random.default_rng(0)
    fig = box_figure({k: list(rng.uniform(0.3, 0.8, 5)) for k in labels}, "a title")
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    ticks = [t for t in fig.axes[0].get_yticklabels() if t.get_text()]
    assert [t.get_text() for t in ticks] == labels
    boxes = [t.get_window_extent(renderer) for t in ticks]
    for i, a in enumerate(boxes):
        assert 0 <= a.x0 and a.x1 <= fig.bbox.width and 0 <= a.y0 and a.y1 <= fig.bbox.height   # not clipped
        for b in boxes[i + 1:]:
            assert not a.overlaps(b)


def test_experiments_report_progress_and_write_into_the_build_folder(tmp_path, experiment_planners):
    _with_planners(tmp_path / "b", experiment_planners)
    proc = _fabgen("experiments", "--trials", "1", "--test-seeds", "1", "--random-sets", "0", "--duration", "0.5",
                   "--tuning-seeds", "1", "--build-dir", "b", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert (tmp_path / "b" / "results.md").is_file() and (tmp_path / "b" / "figures").is_dir()
    assert not (tmp_path / "docs").exists()   # the old default, which overwrote the repository's page
    lines = proc.stderr.splitlines()
    # 5 studies of experiments 1-3 (panda ring, ur5, iiwa7, xarm7, panda table); experiment 4 adds one robust
    # study per scenario (the paper ones are shared), experiment 6 one per dynamic-world scenario, 7 the
    # multi-objective one, 8 the mobile manipulator's, 9 one on the hardware proxy per tuning seed; evaluations:
    # 7 of experiments 1-4, 3 observation modes, 2 dynamic-world scenarios, 1 of the Pareto front, 2 mobile
    # scenarios, 2 controllers
    for i in range(1, 13):
        assert sum(line.startswith(f"fabgen experiments: study {i}/12 ") for line in lines) == 2, proc.stderr
    for i in range(1, 18):
        assert sum(line.startswith(f"fabgen experiments: evaluation {i}/17 ") for line in lines) == 2, proc.stderr
    page = (tmp_path / "b" / "results.md").read_text()
    assert held_out_worlds() in page.split("## Studies")[0]   # in the setup paragraph
    code = code_identity()
    assert f"Code: fabgen {code['fabgen']}, commit `" in page and f"sources digest `{code['sources'][:12]}`" in page
    studies = _table_rows(page, "## Studies")
    assert studies and all(re.fullmatch(r"(\d+) \(\1, 0\)", row[3]) for row in studies.values())   # all new
    observed = _table_rows(page, "## 5. The dynamic world")
    assert len(observed) == 3   # rows keyed by the first cell: one per observation mode (2 sets each)
    assert page.count("| static leaves: positions only, at rest | ") == 2
    for scenario in ("dynamic", "shelf"):
        assert list(_table_rows(page, f"### panda, {scenario}\n")) == ["manual", "ring-tuned", f"{scenario}-tuned"]
    assert (tmp_path / "b" / "figures" / "dynamic_world.png").is_file()
    for scenario in ("mobile_reach", "mobile_picking"):
        assert list(_table_rows(page, f"### boxer_panda, {scenario}\n")) == ["manual", "mobile_reach-tuned"]
    assert "### iiwa7, ring" in page and (tmp_path / "b" / "figures" / "mobile.png").is_file()
    for block in BENCHMARK_BLOCKS:   # left empty, for scripts/docs_numbers.py
        assert f"<!-- numbers: {block} -->\n<!-- end numbers -->" in page.split("## 10. Perceived worlds")[1]
    # --quiet and --out apart from --build-dir: test_experiments_compare_the_paper_and_the_robust_protocol


def test_the_repository_results_page_says_how_the_worlds_are_drawn():
    """docs/results.md is regenerated on purpose only (a full run takes long): its setup paragraph carries the
    generator's sentence on how the held-out worlds are drawn, as the generator words it now."""
    page = (REPO / "docs" / "results.md").read_text()
    assert held_out_worlds() in page.split("## Studies")[0]
    assert all(f"<!-- numbers: {block} -->" in page for block in BENCHMARK_BLOCKS)   # rendered: test_docs_numbers


def _table_rows(page: str, heading: str) -> dict[str, list[str]]:
    """The rows of the first table after ``heading`` in a results page, by their first cell."""
    rows: dict[str, list[str]] = {}
    lines = page.split(heading, 1)[1].splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith("|"))
    for line in lines[start + 2:]:
        if not line.startswith("|"):
            break
        cells = [c.strip() for c in line.strip("|").split("|")]
        rows[cells[0] if cells[0] not in ("ring", "table") else f"{cells[0]} {cells[1]}"] = cells
    return rows


def test_experiments_compare_the_paper_and_the_robust_protocol(tmp_path, experiment_planners):
    """Both protocols' rows on ring and table; the robust studies optimise the mean over K seeded scenarios
    (checked against episodes simulated here); the summary's numbers follow from the per-set table."""
    import optuna

    from fabgen.sim.episode import Simulator
    from fabgen.sim.policy import PlannerPolicy
    from fabgen.scenarios.scenario import make_scenario
    from fabgen.spec import load_robot_for
    from fabgen.tune.objective import Weights, episode_cost

    _with_planners(tmp_path / "tmp2", experiment_planners)
    proc = _fabgen("experiments", "--protocol", "robust", "--episodes", "2", "--trials", "2", "--test-seeds", "1",
                   "--random-sets", "0", "--duration", "0.5", "--out", "tmp", "--build-dir", "tmp2", "--quiet",
                   cwd=tmp_path)
    assert proc.returncode == 0 and proc.stderr == "", proc.stderr   # --quiet: nothing on stderr
    assert not (tmp_path / "tmp2" / "results.md").exists()   # the page goes to --out, the builds to --build-dir
    page = (tmp_path / "tmp" / "results.md").read_text()
    assert "--protocol robust --episodes 2 --tuning-seeds 3" in page
    assert "## 4. Tuning protocols" in page and (tmp_path / "tmp" / "figures" / "protocols.png").is_file()
    summary = _table_rows(page, "## 4. Tuning protocols")
    assert set(summary) == {"ring paper (1 fixed scenario)", "ring robust (K = 2)", "table paper (1 fixed scenario)",
                            "table robust (K = 2)"}
    for scenario in ("ring", "table"):
        sets = _table_rows(page, f"### panda, {scenario}: every tuned set")
        paper, robust = ["paper-s0", "paper-s1", "paper-s2"], ["robust-k2-s0", "robust-k2-s2", "robust-k2-s4"]
        assert list(sets) == ["manual"] + paper + robust
        held_out = {label: float(sets[label][1].split(" ± ")[0]) for label in paper + robust}
        for name, labels in (("paper (1 fixed scenario)", paper), ("robust (K = 2)", robust)):
            mean, sd = (float(v) for v in summary[f"{scenario} {name}"][3].split(" ± "))
            values = [held_out[label] for label in labels]
            assert mean == pytest.approx(np.mean(values), abs=1.5e-3)
            assert sd == pytest.approx(np.std(values, ddof=1), abs=1.5e-3)
            assert float(summary[f"{scenario} {name}"][4]) == pytest.approx(max(values), abs=5e-4)
        diff = float(page.split(f"- {scenario}: robust - paper = ")[1].split()[0])
        assert diff == pytest.approx(np.mean([held_out[r] - held_out[p] for p, r in zip(paper, robust)]), abs=1.5e-3)
    # experiments 1-3 ran the robust protocol too: the Panda ring study of seed 0 averages scenarios 0 and 1
    storage = f"sqlite:///{tmp_path / 'tmp2' / 'experiments.db'}"
    policy = PlannerPolicy(tmp_path / "tmp2" / "panda")
    robot = load_robot_for(policy.spec)
    for name, seeds in (("panda-ring-s0-k2-n2-d0.5", [0, 1]), ("panda-ring-s2-k2-n2-d0.5", [2, 3]),
                        ("panda-ring-s1-n2-d0.5", [1])):
        study = optuna.load_study(study_name=name, storage=storage)
        assert study.user_attrs["objective"]["seeds"] == seeds
        manual = next(t for t in study.trials if t.user_attrs.get("source") == "manual")
        costs = [episode_cost(Simulator(policy.spec, make_scenario("ring", robot, s, 0.5), robot=robot)
                              .run(policy, manual_vector()).metrics, Weights.paper()) for s in seeds]
        assert manual.value == pytest.approx(np.mean(costs), rel=1e-9)


@pytest.mark.parametrize("args, message", [
    (["--protocol", "fast"], "--protocol must be one of paper, robust, got 'fast'"),
    (["--episodes", "0"], "--episodes must be an integer >= 2"),
    (["--protocol", "robust", "--episodes", "1"], "one fixed scenario is --protocol paper"),
    (["--tuning-seeds", "0"], "--tuning-seeds must be an integer >= 1, got 0"),
])
def test_experiments_refuse_a_bad_protocol_before_building(tmp_path, args, message):
    proc = _fabgen("experiments", *args, "--out", "o", "--build-dir", "b", cwd=tmp_path)
    assert proc.returncode == 2 and proc.stdout == "", proc
    assert proc.stderr.startswith("fabgen experiments: error: ") and message in proc.stderr, proc.stderr
    assert len(proc.stderr.splitlines()) == 1, proc.stderr
    assert not (tmp_path / "b").exists() and not (tmp_path / "o").exists()
