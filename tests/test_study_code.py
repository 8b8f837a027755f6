"""Studies tied to the code (fabgen/sources.py, fabgen/tune/study.py): a study records the code that measures its
trials, resuming it with other code is refused with the fix, ``resume_anyway`` records where the code changed,
and the digest follows the sources a trial runs and not the others."""

from __future__ import annotations

import shutil

import optuna
import pytest

from fabgen.sources import PACKAGE, STUDY_SOURCES, code_identity, sources_digest
from fabgen.tune.storage import StudyError
from fabgen.tune.study import StudyConfig, run_study

from tune_fakes import QuadraticRecipe

OLD = {"fabgen": "0.0.9", "sources": "0" * 64, "from_trial": 0}


def _config(tmp_path, n: int, **changes) -> StudyConfig:
    return StudyConfig(storage=str(tmp_path / "c.db"), study_name="c", n_trials=n, seed=1, progress=False, **changes)


def _stored(tmp_path) -> optuna.Study:
    return optuna.load_study(study_name="c", storage=f"sqlite:///{tmp_path / 'c.db'}")


def test_a_new_study_records_the_code_that_measures_it(tmp_path):
    run_study(_config(tmp_path, 2), QuadraticRecipe())
    now = code_identity()
    assert now["sources"] == sources_digest(STUDY_SOURCES) and len(now["sources"]) == 64
    assert _stored(tmp_path).user_attrs["code"] == [{**now, "from_trial": 0}]
    run_study(_config(tmp_path, 4), QuadraticRecipe())   # the same code resumes it without a word
    assert len(_stored(tmp_path).trials) == 4 and len(_stored(tmp_path).user_attrs["code"]) == 1


def test_resuming_with_other_code_is_refused_and_resume_anyway_records_where_it_changed(tmp_path):
    run_study(_config(tmp_path, 3), QuadraticRecipe())
    _stored(tmp_path).set_user_attr("code", [OLD])   # the study as older code left it
    with pytest.raises(StudyError, match=r"measured by other code \(fabgen 0\.0\.9, sources 000000000000; this is "
                                         r"fabgen .*--resume-anyway"):
        run_study(_config(tmp_path, 5), QuadraticRecipe())
    assert len(_stored(tmp_path).trials) == 3   # refused before any trial ran
    outcome = run_study(_config(tmp_path, 5, resume_anyway=True), QuadraticRecipe())
    assert outcome.new_trials == 2
    assert _stored(tmp_path).user_attrs["code"] == [OLD, {**code_identity(), "from_trial": 3}]
    run_study(_config(tmp_path, 6), QuadraticRecipe())   # the last stretch is this code's: no flag needed
    assert len(_stored(tmp_path).trials) == 6


def test_a_study_that_recorded_no_code_needs_resume_anyway(tmp_path):
    run_study(_config(tmp_path, 2), QuadraticRecipe())
    _stored(tmp_path).set_user_attr("code", None)   # a study of a fabgen that did not record its code
    with pytest.raises(StudyError, match="code this fabgen did not record"):
        run_study(_config(tmp_path, 3), QuadraticRecipe())
    run_study(_config(tmp_path, 3, resume_anyway=True), QuadraticRecipe())
    assert _stored(tmp_path).user_attrs["code"] == [{"fabgen": None, "sources": None, "from_trial": 0},
                                                    {**code_identity(), "from_trial": 2}]


def test_the_digest_follows_what_a_trial_runs(tmp_path):
    copy = tmp_path / "fabgen"
    shutil.copytree(PACKAGE, copy, ignore=shutil.ignore_patterns("__pycache__"))
    assert sources_digest(STUDY_SOURCES, copy) == sources_digest(STUDY_SOURCES)
    for changed, counts in (("sim/episode.py", True), ("scenarios/arm.py", True), ("tune/objective.py", True),
                            ("world/sphere.py", True), ("tune/plots.py", False), ("ros/node.py", False)):
        before = sources_digest(STUDY_SOURCES, copy)
        path = copy / changed
        path.write_text(path.read_text() + "\n# changed\n")
        assert (sources_digest(STUDY_SOURCES, copy) != before) == counts, changed
