"""``fabgen sim``: metrics on stdout (JSON with --json), trajectory and plot files, parameter files, errors."""

from __future__ import annotations

import argparse
import json

import _build
import numpy as np
import pytest

from fabgen.params import index, manual_vector
from fabgen.sim import cli
from fabgen.params_file import save_params_file


@pytest.fixture(scope="module")
def planner_dir():
    return str(_build.build("panda", 10).dir)


def _main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="fabgen")
    cli.add_parser(parser.add_subparsers(dest="command", required=True))
    args = parser.parse_args(argv)
    return args.func(args)


def test_json_metrics_and_files(planner_dir, tmp_path, capsys):
    rc = _main(["sim", planner_dir, "--scenario", "table", "--seed", "3", "--out", str(tmp_path), "--json"])
    assert rc == 0
    info = json.loads(capsys.readouterr().out)
    m = info["metrics"]
    assert info["scenario"] == "table" and info["seed"] == 3 and m["steps"] == 600
    assert {"cost", "c_dist", "c_path", "c_clear", "success", "time_to_goal", "min_clearance", "contact_steps",
            "max_penetration", "planner_time_mean"} <= set(m)
    assert m["success"] and m["contact_steps"] == 0
    z = np.load(info["files"]["trajectory"])
    assert z["q"].shape == (601, 7) and json.loads(str(z["metrics"]))["cost"] == m["cost"]
    png = open(info["files"]["plot"], "rb").read(8)
    assert png.startswith(b"\x89PNG")


def test_table_output_and_params_file(planner_dir, tmp_path, capsys):
    vec = manual_vector()
    vec[index("ex_factor")] = 5.0
    params = save_params_file(tmp_path / "slow.yaml", vec)
    assert _main(["sim", planner_dir, "--params", str(params), "--duration", "5", "--out", str(tmp_path)]) == 0
    text = capsys.readouterr().out
    assert "cost" in text and "c_clear" in text and "100 steps" in text
    z = np.load(tmp_path / "panda_ring_s0.npz")
    assert z["params"][index("ex_factor")] == 5.0


@pytest.mark.parametrize("extra, match", [
    (["--scenario", "rings"], "unknown scenario"),
    (["--params", "missing.yaml"], "does not exist"),
    (["--render-every", "0"], "--render-every"),
])
def test_errors_exit_2(planner_dir, tmp_path, capsys, extra, match):
    assert _main(["sim", planner_dir, "--out", str(tmp_path), *extra]) == cli.EXIT_USAGE
    assert match in capsys.readouterr().err


def test_not_a_planner_folder(tmp_path, capsys):
    assert _main(["sim", str(tmp_path)]) == cli.EXIT_USAGE
    assert "not a planner folder" in capsys.readouterr().err


def test_render_without_a_gl_backend_says_why_and_keeps_the_results(planner_dir, tmp_path, capsys, monkeypatch):
    import fabgen.sim.render as render

    def unavailable(*a, **k):
        raise render.RenderUnavailable("offscreen rendering is not available with MUJOCO_GL=none (test)")

    monkeypatch.setattr(render, "render_episode", unavailable)
    rc = _main(["sim", planner_dir, "--duration", "2", "--render", "--json", "--out", str(tmp_path)])
    captured = capsys.readouterr()
    assert rc == cli.EXIT_USAGE and "--render: offscreen rendering is not available" in captured.err
    info = json.loads(captured.out)
    assert "render_error" in info and info["metrics"]["steps"] == 40
    assert (tmp_path / "panda_ring_s0.npz").is_file() and (tmp_path / "panda_ring_s0.png").is_file()


def test_render_writes_a_gif_or_says_why_not(planner_dir, tmp_path, capsys):
    rc = _main(["sim", planner_dir, "--duration", "2", "--render", "--render-every", "10", "--out", str(tmp_path)])
    captured = capsys.readouterr()
    if rc == cli.EXIT_USAGE:
        assert "offscreen rendering is not available" in captured.err and "MUJOCO_GL" in captured.err
        pytest.skip("no offscreen GL backend on this machine")
    assert rc == 0
    from PIL import Image

    with Image.open(tmp_path / "panda_ring_s0.gif") as gif:
        assert gif.n_frames == 5 and gif.size == (640, 480)


def test_the_draws_of_a_feasible_world_are_reported(planner_dir, tmp_path, capsys):
    # table seed 4: the first two worlds leave the Panda's spheres no collision-free pose at the goal
    assert _main(["sim", planner_dir, "--scenario", "table", "--seed", "4", "--duration", "1", "--out",
                  str(tmp_path), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["draws"] == 3 and info["setup"] == "fabgen" and info["unreachable"] is None
    assert _main(["sim", planner_dir, "--scenario", "table", "--seed", "4", "--duration", "1", "--out",
                  str(tmp_path)]) == 0
    assert "fabgen setup; the world was drawn 3 time(s) until a collision-free goal pose" in capsys.readouterr().out


def test_an_infeasible_scenario_file_is_run_with_one_warning(planner_dir, tmp_path, capsys):
    path = tmp_path / "blocked.yaml"
    path.write_text("goal: {position: [0.6, 0.0, 0.6], direction: [1, 0, 0]}\n"
                    "obstacles:\n  - {position: [0.6, 0.0, 0.6], radius: 0.2}\nduration: 1\n")
    assert _main(["sim", planner_dir, "--scenario", str(path), "--out", str(tmp_path), "--json"]) == 0
    captured = capsys.readouterr()
    warning = captured.err.strip().splitlines()
    assert len(warning) == 1 and warning[0].startswith(f"fabgen sim: warning: {path}: infeasible for the planner's "
                                                       "collision spheres: no collision-free pose of the goal link")
    info = json.loads(captured.out)
    assert info["draws"] is None and info["unreachable"].startswith("no collision-free pose")


@pytest.mark.parametrize("backend", [None, "egl", "osmesa", "nonsense"])
def test_any_mujoco_gl_leaves_the_commands_usable(backend, planner_dir, tmp_path):
    """Real processes with MUJOCO_GL unset, a backend (present or not) and a value MuJoCo does not know: the
    help of every command and a simulated episode work; only rendering says, in one line, what is wrong."""
    import os
    import subprocess
    import sys

    env = {k: v for k, v in os.environ.items() if k != "MUJOCO_GL"}
    if backend is not None:
        env["MUJOCO_GL"] = backend
    run = [sys.executable, "-m", "fabgen.cli"]
    for argv in (["--help"], ["build", "--help"], ["sim", "--help"], ["tune", "--help"]):
        p = subprocess.run(run + argv, capture_output=True, text=True, env=env)
        assert p.returncode == 0 and "Traceback" not in p.stderr, (argv, p.stderr)
    p = subprocess.run(run + ["sim", planner_dir, "--duration", "0.5", "--out", str(tmp_path), "--render"],
                       capture_output=True, text=True, env=env)
    assert "Traceback" not in p.stderr and "c_dist" in p.stdout, p.stderr
    if backend == "nonsense":
        assert p.returncode == cli.EXIT_USAGE
        errors = [line for line in p.stderr.splitlines() if "error" in line]
        assert len(errors) == 1 and "MUJOCO_GL='nonsense' is not an OpenGL backend MuJoCo knows" in errors[0]
