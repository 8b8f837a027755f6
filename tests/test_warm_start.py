"""Warm starts (fabgen.tune.warm_start): a new study runs exactly the given sets first, after the manual trial,
and a resumed one gets none; a file that cannot start a study is refused with its name and the fix; the closest
shipped set follows the stated ranking within the planner's parameter table; every shipped set is there, loads
in its table and lies in the search space; ``fabgen tune`` starts from the closest shipped set, from --init's,
or from none."""

from __future__ import annotations

import argparse
import json

import numpy as np
import pytest
import yaml

from fabgen.codegen.build import build_planner
from fabgen.params import ARM_TABLE, MOBILE_TABLE
from fabgen.params_file import save_params_file
from fabgen.scenarios.names import BUILTIN_NAMES, MOBILE_SCENARIOS
from fabgen.spec import load_spec
from fabgen.tune import cli
from fabgen.tune.objective import planner_table
from fabgen.tune.search_space import random_vector, tuned_values
from fabgen.tune.study import StudyConfig, run_study
from fabgen.tune.warm_start import (NOT_SHIPPED, SHIPPED_DIR, WarmStart, WarmStartError, closest, given_sets,
                                    shipped_sets)
from tune_fakes import QuadraticRecipe


def _set_file(path, vec, table=ARM_TABLE, **meta):
    save_params_file(path, vec, meta or None, table)
    return path


def test_a_new_study_runs_exactly_the_given_sets_first_and_a_resumed_one_none(tmp_path):
    rng = np.random.default_rng(4)
    files = [_set_file(tmp_path / f"set{i}.yaml", random_vector(rng)) for i in range(3)]
    starts = tuple(given_sets(files, ARM_TABLE))
    config = StudyConfig(storage=str(tmp_path / "w.journal"), study_name="w", n_trials=6, seed=1, progress=False,
                         initial=starts)
    trials = sorted(run_study(config, QuadraticRecipe()).study.get_trials(), key=lambda t: t.number)
    assert trials[0].user_attrs["source"] == "manual"
    assert trials[0].params == tuned_values(ARM_TABLE.manual_vector())
    for trial, start, path in zip(trials[1:4], starts, files):
        assert trial.params == tuned_values(start.vector)
        assert trial.user_attrs == {**trial.user_attrs, "source": "warm start", "warm_start": str(path)}
    assert all("source" not in t.user_attrs for t in trials[4:])   # sampled by TPE
    more = StudyConfig(storage=config.storage, study_name="w", n_trials=9, seed=1, progress=False,
                       initial=(WarmStart("again", random_vector(rng)),))
    resumed = run_study(more, QuadraticRecipe()).study.get_trials()
    assert len(resumed) == 9 and sum(t.user_attrs.get("source") == "warm start" for t in resumed) == 3
    # a set equal to the manual one (a shipped set whose validation kept the manual set) does not run twice
    again = StudyConfig(storage=config.storage, study_name="m", n_trials=3, seed=1, progress=False,
                        initial=(WarmStart("manual", ARM_TABLE.manual_vector()), starts[0]))
    m = sorted(run_study(again, QuadraticRecipe()).study.get_trials(), key=lambda t: t.number)
    assert [t.user_attrs.get("warm_start") for t in m[:2]] == [None, str(files[0])]


def test_a_file_that_cannot_start_a_study_is_refused_with_its_name(tmp_path):
    with pytest.raises(WarmStartError, match=r"--init: parameter file .*missing.yaml does not exist"):
        given_sets([tmp_path / "missing.yaml"], ARM_TABLE)
    unknown = tmp_path / "unknown.yaml"
    unknown.write_text("params: {no_such_parameter: 1.0}\n")
    with pytest.raises(WarmStartError, match=r"--init: parameter file .*unknown.yaml: .*no_such_parameter"):
        given_sets([unknown], ARM_TABLE)
    outside = tmp_path / "outside.yaml"
    outside.write_text("params: {k_geo_col: 1000.0}\n")
    with pytest.raises(WarmStartError, match=r"--init .*outside.yaml: .*k_geo_col.*search space"):
        given_sets([outside], ARM_TABLE)


def test_the_closest_shipped_set_follows_the_ranking(tmp_path):
    rng = np.random.default_rng(5)
    mobile = MOBILE_TABLE

    def ship(robot, scenario, dof, table=ARM_TABLE, **meta):
        _set_file(tmp_path / f"{robot}-{scenario}.yaml", random_vector(rng, table), table, planner=robot,
                  scenario=scenario, dof=dof, **meta)

    ship("panda", "ring", 7)
    ship("panda", "table", 7)
    ship("ur5", "table", 6, spec_hash="ur5-spec-hash")
    ship("iiwa7", "shelf", 7)
    ship("boxer_panda", "mobile_reach", 10, mobile)

    def pick(robot, scenario, dof, table=ARM_TABLE, spec_hash=None):
        found = closest(robot, scenario, dof, table, tmp_path, spec_hash=spec_hash)
        return None if found is None else found.label

    assert pick("ur5", "table", 6) == "shipped:ur5-table"            # the same robot and scenario
    assert pick("my_arm", "table", 7, spec_hash="ur5-spec-hash") == "shipped:ur5-table"   # its spec, renamed
    assert pick("ur10", "table", 6) == "shipped:ur5-table"           # the same scenario and joint count
    assert pick("xarm7", "table", 7) == "shipped:panda-table"
    assert pick("kuka", "shelf", 6) == "shipped:iiwa7-shelf"         # the same scenario
    assert pick("ur5", "dynamic", 6) == "shipped:panda-ring"         # the Panda's, its ring set
    assert pick("ur5", "my_world.yaml", 6) == "shipped:panda-ring"   # a scenario file
    assert pick("boxer_panda", "mobile_picking", 10, mobile) == "shipped:boxer_panda-mobile_reach"
    assert [s.robot for s in shipped_sets(mobile, tmp_path)] == ["boxer_panda"]   # tables never mix
    assert len(shipped_sets(ARM_TABLE, tmp_path)) == 4
    found = closest("ur5", "table", 6, ARM_TABLE, tmp_path)
    assert np.array_equal(found.vector, given_sets([tmp_path / "ur5-table.yaml"], ARM_TABLE)[0].vector)
    assert closest("panda", "ring", 7, ARM_TABLE, tmp_path / "empty") is None


def test_every_shipped_set_is_there_loads_in_its_table_and_lies_in_the_search_space():
    expected = set()
    for spec_file in sorted((SHIPPED_DIR.parent / "specs").glob("*.yaml")):
        spec = load_spec(spec_file.stem)
        kind = [s for s in BUILTIN_NAMES if (s in MOBILE_SCENARIOS) == (spec.base is not None)
                and (spec_file.stem, s) not in NOT_SHIPPED]
        expected |= {f"{spec_file.stem}-{s}" for s in kind}
        table = ARM_TABLE if spec.base is None else MOBILE_TABLE
        for s in kind:
            path = SHIPPED_DIR / f"{spec_file.stem}-{s}.yaml"
            meta = yaml.safe_load(path.read_text())["meta"]
            assert (meta["planner"], meta["scenario"]) == (spec_file.stem, s)
            (start,) = given_sets([path], table)   # in its table and its bounds
            assert np.all(np.isfinite(start.vector))
    assert {p.stem for p in SHIPPED_DIR.glob("*.yaml")} == expected


@pytest.fixture(scope="module")
def planner_dir(tmp_path_factory) -> str:
    return str(build_planner("panda", out_dir=tmp_path_factory.mktemp("planner") / "panda", max_obstacles=10).dir)


def _tune(planner_dir, tmp_path, *extra) -> dict:
    p = argparse.ArgumentParser(prog="fabgen")
    cli.add_tune_parser(p.add_subparsers(dest="command"))
    args = p.parse_args(["tune", planner_dir, "--trials", "3", "--duration", "1", "--validation-episodes", "0",
                         "--no-plots", "--quiet", "--json", "--storage", str(tmp_path / "s.journal"), "--out",
                         str(tmp_path / "out"), *extra])
    assert args.func(args) == 0
    return json.loads((tmp_path / "out" / "summary.json").read_text())


def test_fabgen_tune_starts_from_the_closest_shipped_set_or_the_given_or_none(planner_dir, tmp_path, capsys):
    _tune(planner_dir, tmp_path / "auto")
    out = json.loads(capsys.readouterr().out)
    assert [(w["set"], w["trial"]) for w in out["warm_starts"]] == [("shipped:panda-ring", 1)]
    _tune(planner_dir, tmp_path / "none", "--no-warm-start")
    assert json.loads(capsys.readouterr().out)["warm_starts"] == []
    given = _set_file(tmp_path / "given.yaml", random_vector(np.random.default_rng(6), planner_table(planner_dir)))
    _tune(planner_dir, tmp_path / "given", "--init", str(given))
    assert [w["set"] for w in json.loads(capsys.readouterr().out)["warm_starts"]] == [str(given)]
    other = _set_file(tmp_path / "other.yaml", random_vector(np.random.default_rng(7), planner_table(planner_dir)))
    _tune(planner_dir, tmp_path / "given", "--trials", "4", "--init", str(other))   # the study exists
    captured = capsys.readouterr()
    assert json.loads(captured.out)["warm_starts"] == [{"set": str(other), "trial": None, "values": None}]
    assert f"so {other} did not run: --init enqueues into a new study only" in captured.err
    manual = _set_file(tmp_path / "manual.yaml", planner_table(planner_dir).manual_vector())
    _tune(planner_dir, tmp_path / "manual", "--init", str(manual))   # the manual set again: its trial is trial 0
    captured = capsys.readouterr()
    assert [(w["set"], w["trial"]) for w in json.loads(captured.out)["warm_starts"]] == [(str(manual), 0)]
    assert "did not run" not in captured.err
