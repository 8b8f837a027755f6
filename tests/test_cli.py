"""The top-level command line: robots, check, and error reporting."""

import json

from fabgen.cli import main
from fabgen.fabric import build_tree


def test_robots_lists_the_shipped_robots(capsys):
    assert main(["robots"]) == 0
    names = capsys.readouterr().out.split()
    assert {"panda", "ur5", "xarm7"} <= set(names)


def test_check_reports_the_tree(capsys):
    assert main(["check", "ur5", "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    tree = build_tree("ur5")
    assert info["sx_instructions"] == tree.n_instructions and info["max_obstacles"] == 10
    assert (info["max_planes"], info["max_boxes"]) == (1, 4)
    assert info["joints"] == tree.robot.joint_names


def test_build_overrides_the_world_slots(tmp_path, capsys):
    """``--max-planes`` / ``--max-boxes`` set the compiled slots (the library reports them), bounded like the spec."""
    from fabgen.runtime import Planner

    assert main(["build", "panda", "--out", str(tmp_path / "p"), "--max-planes", "2", "--max-boxes", "0"]) == 0
    p = Planner(tmp_path / "p")
    assert (p.max_obstacles, p.max_planes, p.max_boxes) == (10, 2, 0)
    capsys.readouterr()
    assert main(["build", "panda", "--out", str(tmp_path / "q"), "--max-boxes", "101"]) == 2
    assert "max_boxes: must be at most 100 box slots, got 101" in capsys.readouterr().err


def test_build_says_how_long_a_long_compile_takes(tmp_path, capsys, monkeypatch):
    """Before compiling, ``fabgen build`` states the C's size and the estimated compile time when the estimate is
    long (here the threshold is lowered so that the Panda's C counts as long); a short one is not announced."""
    import fabgen.codegen.compile as compile_module
    from fabgen.codegen.compile import estimate_compile_seconds

    assert main(["build", "panda", "--out", str(tmp_path / "short"), "--opt=-O1"]) == 0
    assert "fabgen build: compiling" not in capsys.readouterr().err
    monkeypatch.setattr(compile_module, "LONG_COMPILE_S", 0.0)
    assert main(["build", "panda", "--out", str(tmp_path / "long"), "--opt=-O1"]) == 0
    err = capsys.readouterr().err
    size = (tmp_path / "long" / "panda_tree.c").stat().st_size
    assert f"compiling {size / 1e6:.1f} MB of C with -O1: about " in err
    # the estimate grows faster than the size, and -O1 compiles in less time than -O2
    o2 = [estimate_compile_seconds(n, ["-O2"]) for n in (250_000, 2_000_000, 14_000_000)]
    assert o2[0] < o2[1] < o2[2] and o2[2] / o2[1] > 7.0
    assert estimate_compile_seconds(2_000_000, ["-O1"]) < o2[1]


def test_errors_exit_2_with_the_problem(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text("robot: panda\ngoal: {link: nowhere}\ncollision_spheres: [{link: panda_hand, radius: 0.08}]\n")
    assert main(["check", str(bad)]) == 2
    assert "goal.link: unknown link 'nowhere'" in capsys.readouterr().err
    assert main(["build", "nosuchspec", "--out", str(tmp_path / "x")]) == 2
    assert "does not exist" in capsys.readouterr().err


def test_every_command_and_option_is_described():
    import argparse

    from fabgen.cli import _parser

    [sub] = [a for a in _parser()._actions if isinstance(a, argparse._SubParsersAction)]
    assert {"robots", "check", "build", "sim", "tune", "evaluate", "experiments"} <= set(sub.choices)
    for name, parser in sub.choices.items():
        assert parser.description, f"fabgen {name} has no description"
        for action in parser._actions:
            assert action.help, f"fabgen {name} {'/'.join(action.option_strings) or action.dest} has no help text"


def test_robots_lists_every_urdf_grouped_with_the_shipped_specs(capsys):
    import xml.etree.ElementTree as ET
    from pathlib import Path

    from fabgen.robot import example_robot_data_dir

    assert main(["robots", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    shipped = sorted(str(p.resolve()) for p in (example_robot_data_dir() / "example-robot-data").rglob("*.urdf"))
    erd = [r for r in rows if r["source"] == "example-robot-data"]
    assert sorted(str(Path(r["path"]).resolve()) for r in erd) == shipped   # */robots/*.urdf included
    own = [r for r in rows if r["source"] == "fabgen"]   # fabgen's own models, listed first
    assert [r["name"] for r in own] == ["iiwa7"] and rows[:len(own)] == own
    assert own[0]["group"] == "arm" and own[0]["actuated_joints"] == 7 and own[0]["specs"] == ["iiwa7"]
    by_name = {r["name"]: r for r in rows}
    for name, group in (("panda", "arm"), ("kinova", "arm"), ("tiago", "mobile"), ("solo12", "legged"),
                        ("talos_reduced", "legged"), ("allegro_right_hand", "hand"), ("ur_ur3", "other")):
        assert by_name[name]["group"] == group, name
    # boxer_panda mounts the Panda on a base: a spec of the panda robot too
    assert by_name["panda"]["specs"] == ["boxer_panda", "boxer_panda_holonomic", "panda"]
    assert by_name["ur3"]["specs"] == []
    for r in rows:   # joint counts and end effectors against the URDF's own elements
        root = ET.parse(r["path"]).getroot()
        movable = [j for j in root.findall("joint") if j.get("type") in ("revolute", "continuous", "prismatic")]
        assert r["actuated_joints"] == len(movable), r["name"]
        parents = {j.find("parent").get("link") for j in root.findall("joint")}
        assert all(e not in parents for e in r["end_effectors"]), r["name"]   # leaf links
    assert {"panda_leftfinger", "panda_hand_tcp"} <= set(by_name["panda"]["end_effectors"])
    assert by_name["ur5"]["end_effectors"] == ["ee_link", "tool0"]
    assert main(["robots", "--paths"]) == 0
    text = capsys.readouterr().out
    assert "fixed-base arms" in text and "hands (2):" in text and str(by_name["kinova"]["path"]) in text


def test_check_and_build_help_list_the_shipped_specs():
    """The spec argument's help names every file of fabgen/specs (iiwa7 included), not a fixed list."""
    import argparse

    from fabgen.cli import _parser
    from fabgen.spec import SPECS_DIR

    [sub] = [a for a in _parser()._actions if isinstance(a, argparse._SubParsersAction)]
    names = sorted(f.stem for f in SPECS_DIR.glob("*.yaml"))
    assert "iiwa7" in names and "spheres" in sub.choices
    for command in ("check", "build"):
        [spec] = [a for a in sub.choices[command]._actions if a.dest == "spec"]
        assert spec.help == f"spec YAML path or shipped spec name ({', '.join(names)})"


def test_the_command_exits_with_mains_status_after_the_atexit_handlers(tmp_path):
    """``fabgen`` (``cli.entry``) skips the interpreter's teardown but not a normal exit's work: the atexit handlers
    run (a handler writes a file), a non-daemon thread finishes, output piped to a file is complete, and the exit
    status is main's (0 for ``robots``, 2 for an error)."""
    import subprocess
    import sys

    mark, late = tmp_path / "atexit", tmp_path / "thread"
    code = ("import atexit, pathlib, sys, threading, time\n"
            f"atexit.register(lambda: pathlib.Path({str(mark)!r}).write_text('ran'))\n"
            f"threading.Thread(target=lambda: (time.sleep(0.3), pathlib.Path({str(late)!r}).write_text('done'))).start()\n"
            "from fabgen.cli import entry\n"
            "sys.argv = ['fabgen'] + sys.argv[1:]\n"
            "entry()\n")
    ok = subprocess.run([sys.executable, "-c", code, "robots"], capture_output=True, text=True, timeout=120)
    assert ok.returncode == 0, ok.stderr
    assert mark.read_text() == "ran" and late.read_text() == "done"
    listed = subprocess.run([sys.executable, "-m", "fabgen.cli", "robots"], capture_output=True, text=True,
                            timeout=120).stdout   # a normal exit
    assert ok.stdout == listed and "panda" in ok.stdout
    mark.unlink()
    bad = subprocess.run([sys.executable, "-c", code, "build", str(tmp_path / "no-such-spec.yaml")],
                         capture_output=True, text=True, timeout=120)
    assert bad.returncode == 2 and "error" in bad.stderr and mark.read_text() == "ran"
