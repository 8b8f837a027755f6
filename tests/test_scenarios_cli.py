"""The dynamic world's scenarios through the command line: scenario file errors (one line, naming the field, exit
2), slot checks against the planner, --observe, and tuning on every new built-in scenario."""

from __future__ import annotations

import json

import _build
import pytest

from fabgen.cli import main

NEW_SCENARIOS = ("dynamic", "shelf", "tracking", "table")


@pytest.fixture(scope="module")
def planner_dir():
    """The Panda planner with the shipped spec's slots: 10 spheres, 1 plane, 4 boxes."""
    return str(_build.build("panda", 10).dir)


GOAL = "goal: {position: [0.6, 0, 0.6], direction: [1, 0, 0]}\n"


@pytest.mark.parametrize("text, message", [
    (GOAL + "obstacles: [{position: [0.5, 0, 0.5], radius: 0.1, motion: {type: linear, velocity: [0, 1]}}]\n",
     "obstacles[0].motion.velocity: expected a list of 3 numbers, got [0, 1]"),
    (GOAL + "obstacles: [{position: [0.5, 0, 0.5], radius: 0.1, motion: {type: warp}}]\n",
     "obstacles[0].motion.type: expected one of linear, circular, back_and_forth, smooth, got 'warp'"),
    ("goal: {position: [0.6, 0, 0.6], path: {type: smooth, seed: 1, extent: [0.1, 0, 0], speed: 0.1, turns: 3}}\n",
     "goal.path: unknown key(s) turns; allowed: extent, harmonics, seed, speed, type"),
    (GOAL + "planes: [{normal: [0, 0, 0], offset: 0}]\n", "planes[0].normal: must be a non-zero vector"),
    (GOAL + "boxes: [{center: [0.5, 0, 0.3], half_extents: [0.1, -0.1, 0.1]}]\n",
     "boxes[0].half_extents: every half extent must be > 0"),
    (GOAL + "table: {top: 0, plane: yes please}\n", "table.plane: expected true or false"),
    (GOAL + "boxes: !!python/object/apply:os.system [echo]\n", "malformed YAML"),
    (GOAL + "planes: [{normal: [0, 0, 1], offset: 0}, {normal: [0, 1, 0], offset: -0.5}]\n",
     "scenario planes_file has 2 planes, planner 'panda' has 1 planes slots; rebuild it with max_planes: 2 (or more) "
     "in the spec"),
])
def test_scenario_file_errors_exit_2_with_one_line_naming_the_field(planner_dir, tmp_path, capsys, text, message):
    path = tmp_path / ("planes_file.yaml" if "max_planes" in message else "bad.yaml")
    path.write_text(text)
    rc = main(["sim", planner_dir, "--scenario", str(path), "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert rc == 2
    assert err.count("\n") == 1 and err.startswith("fabgen sim: error: "), err
    assert message in err, err
    assert not (tmp_path / "out").exists() or not any((tmp_path / "out").iterdir())   # nothing was written


def test_observe_position_and_the_tracking_lag_in_the_json(planner_dir, tmp_path, capsys):
    rc = main(["sim", planner_dir, "--scenario", "tracking", "--seed", "1", "--duration", "10", "--observe",
               "position", "--json", "--out", str(tmp_path)])
    assert rc == 0
    info = json.loads(capsys.readouterr().out)
    assert info["observe"] == "position" and info["scenario"] == "tracking"
    assert 0 < info["metrics"]["tracking_lag"] < 0.05
    rc = main(["sim", planner_dir, "--scenario", "shelf", "--duration", "2", "--out", str(tmp_path)])
    out = capsys.readouterr().out
    assert rc == 0 and "tracking lag" not in out and "scenario shelf (seed 0)" in out


@pytest.mark.parametrize("scenario", NEW_SCENARIOS)
def test_tuning_runs_on_every_new_scenario(planner_dir, tmp_path, capsys, scenario):
    rc = main(["tune", planner_dir, "--scenario", scenario, "--trials", "2", "--duration", "1", "--storage",
               str(tmp_path / "s.db"), "--out", str(tmp_path / "o"), "--json", "--no-plots", "--quiet",
               "--validation-episodes", "1"])
    assert rc == 0
    info = json.loads(capsys.readouterr().out, parse_constant=lambda c: pytest.fail(f"{c} in the JSON"))
    assert info["trials"] == 2 and info["manual"]["trial"] == 0
    assert info["study"].startswith(f"panda-{scenario}-s0")
    v = info["validation"]   # best.yaml validated on a seed of the scenario: never above the start there
    assert v["paired"]["n"] == 1 and v["paired"]["se"] is None   # no spread from one seed
    assert v["sets"][v["chosen"]]["validation_mean"] <= v["sets"]["start"]["validation_mean"]
    assert info["best"]["trial"] == v["trial"]
