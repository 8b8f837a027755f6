"""The kept draws of the built-in arm scenarios (fabgen.scenarios.cache): a draw read back is the scenario and
draw count that drawing gives, read without CasADi; each input of the draw is part of the key; a damaged, foreign
or oversized entry is a miss that is drawn and rewritten; a scenario whose file form does not read back equal is
not kept; the switch turns it off; a folder that cannot be written keeps nothing and says so once."""

from __future__ import annotations

import json
import subprocess
import sys
import warnings
from dataclasses import replace

import pytest

import fabgen.scenarios.cache as cache
from fabgen.scenarios.model import Scenario
from fabgen.scenarios.scenario import make_scenario
from fabgen.spec import load_robot_for, load_spec


@pytest.fixture(scope="module")
def panda():
    spec = load_spec("panda")
    return spec, load_robot_for(spec)


@pytest.fixture
def folder(tmp_path, monkeypatch):
    monkeypatch.setenv("FABGEN_CACHE_DIR", str(tmp_path))
    monkeypatch.delenv(cache.SWITCH, raising=False)
    return tmp_path / "scenarios"


def _entries(folder) -> list:
    return sorted(folder.glob("*.json")) if folder.is_dir() else []


@pytest.mark.parametrize("name", ["ring", "table", "shelf", "dynamic", "tracking"])
def test_a_kept_draw_reads_back_as_the_draw(panda, folder, monkeypatch, name):
    spec, robot = panda
    monkeypatch.setenv(cache.SWITCH, "0")
    drawn = make_scenario(name, robot, 3, spec=spec)          # drawn and solved, nothing kept
    assert _entries(folder) == []
    monkeypatch.delenv(cache.SWITCH)
    first = make_scenario(name, robot, 3, spec=spec)          # drawn again and kept
    (entry,) = _entries(folder)
    kept = make_scenario(name, robot, 3, spec=spec)           # read back
    for sc in (first, kept):
        assert sc == drawn and sc.draws == drawn.draws and sc.draws >= 1
    assert json.loads(entry.read_text())["key"] == entry.stem


def test_a_kept_draw_is_read_without_casadi(panda, folder):
    spec, robot = panda
    make_scenario("ring", robot, 5, spec=spec)
    probe = ("import sys\nfrom fabgen.spec import load_spec, load_robot_for\n"
             "from fabgen.scenarios.scenario import make_scenario\n"
             "spec = load_spec('panda')\nsc = make_scenario('ring', load_robot_for(spec), 5, spec=spec)\n"
             "print(sc.draws, sc.goal, 'casadi' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    drawn = make_scenario("ring", robot, 5, spec=spec)
    assert out.stdout.strip() == f"{drawn.draws} {drawn.goal} False"


def test_every_input_of_the_draw_is_in_the_key(panda):
    spec, robot = panda
    base = cache.key("ring", 0, 10.0, robot, spec)
    assert base == cache.key("ring", 0, 10.0, robot, spec)
    wider = replace(spec, collision_spheres=(replace(spec.collision_spheres[0],
                                                     radius=spec.collision_spheres[0].radius + 0.01),
                                             *spec.collision_spheres[1:]))
    narrower = replace(robot, q_max=robot.q_max - 0.1)   # another robot model beside the same spec
    others = [cache.key("table", 0, 10.0, robot, spec), cache.key("ring", 1, 10.0, robot, spec),
              cache.key("ring", 0, 12.0, robot, spec), cache.key("ring", 0, 10.0, robot, wider),
              cache.key("ring", 0, 10.0, robot, spec, given=False), cache.key("ring", 0, 10.0, narrower, spec)]
    assert len({base, *others}) == 7


@pytest.mark.parametrize("damage", ["garbage", "foreign", "oversized", "bad draws"])
def test_a_damaged_entry_is_a_miss_that_is_drawn_and_rewritten(panda, folder, damage):
    spec, robot = panda
    drawn = make_scenario("ring", robot, 7, spec=spec)
    (entry,) = _entries(folder)
    good = json.loads(entry.read_text())
    if damage == "garbage":
        entry.write_text("{not json")
    elif damage == "foreign":
        entry.write_text(json.dumps({**good, "key": "0" * 64}))
    elif damage == "oversized":
        entry.write_text(json.dumps(good) + " " * cache.MAX_ENTRY_BYTES)
    else:
        entry.write_text(json.dumps({**good, "draws": 0}))
    assert cache.load(entry.stem, robot, spec) is None
    again = make_scenario("ring", robot, 7, spec=spec)
    assert again == drawn and again.draws == drawn.draws
    assert json.loads(entry.read_text()) == good


def test_a_scenario_whose_file_form_does_not_read_back_is_not_kept(panda, folder):
    spec, robot = panda
    drawn = make_scenario("ring", robot, 0, spec=spec)
    skewed = replace(drawn, direction=(0.0, 0.0, 2.0))   # the file form reads a non-unit axis back normalized
    assert not cache.store("0" * 64, skewed, robot, spec)
    assert not (folder / f"{'0' * 64}.json").exists()
    assert isinstance(drawn, Scenario) and cache.store("1" * 64, drawn, robot, spec)


def test_the_switch_keeps_and_reads_nothing(panda, folder, monkeypatch):
    spec, robot = panda
    drawn = make_scenario("ring", robot, 9, spec=spec)
    (entry,) = _entries(folder)
    monkeypatch.setenv(cache.SWITCH, "0")
    assert cache.load(entry.stem, robot, spec) is None
    assert not cache.store("2" * 64, drawn, robot, spec)
    assert _entries(folder) == [entry]


def test_a_folder_that_cannot_be_written_keeps_nothing_and_says_so_once(panda, tmp_path, monkeypatch):
    spec, robot = panda
    blocker = tmp_path / "a-file"
    blocker.write_text("not a folder")
    monkeypatch.setenv("FABGEN_CACHE_DIR", str(blocker))
    monkeypatch.setattr(cache, "_warned", False)
    with pytest.warns(RuntimeWarning, match=r"cannot keep drawn scenarios in .*a-file/scenarios.*FABGEN_CACHE_DIR"):
        drawn = make_scenario("ring", robot, 11, spec=spec)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        again = make_scenario("ring", robot, 11, spec=spec)   # drawn again, silently
    assert again == drawn and drawn.draws >= 1
