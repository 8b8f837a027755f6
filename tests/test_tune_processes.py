"""`fabgen tune` as real processes under real signals: interruption, killed workers, concurrent starts, and
outputs that cannot be written. Every study is checked afterwards by opening its storage with Optuna."""

from __future__ import annotations

import json
import math
import os
import shutil
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import optuna
import pytest
import sqlalchemy
from optuna.storages import JournalStorage, RetryHeartbeatStaleTrialCallback
from optuna.storages.journal import JournalFileBackend
from optuna.trial import FrozenTrial, TrialState

import _build
from fabgen.cli import main as fabgen_main
from fabgen.tune.storage import HEARTBEAT_ATTR, is_journal, open_storage, storage_url

ROOT = Path(__file__).resolve().parents[1]
STUDY = "s"

pytestmark = pytest.mark.filterwarnings("ignore::optuna.exceptions.ExperimentalWarning")  # retried_trial_number


@pytest.fixture(scope="module")
def planner() -> str:
    """A compiled Panda planner with the 10 obstacle slots of the ring scenario."""
    return str(_build.build("panda", 10).dir)


def _argv(planner: str, db: Path, trials: int, *extra: str, out: str = "out", duration: float = 10) -> list[str]:
    """``fabgen tune`` on a study of ``trials`` trials, heartbeats every second; 10 s episodes (200 steps,
    tens of ms) keep trials in flight long enough to be caught by a signal."""
    return ["tune", planner, "--duration", str(duration), "--storage", str(db), "--study", STUDY, "--trials", str(trials),
            "--heartbeat", "1", "--quiet", "--no-plots", "--out", str(db.parent / out), *extra]


def _start(argv: list[str]) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "fabgen.cli", *argv], cwd=ROOT, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)


def _finish(proc: subprocess.Popen, timeout: float = 120) -> tuple[int, str]:
    _, err = proc.communicate(timeout=timeout)
    assert "Traceback" not in err, err
    return proc.returncode, err


def _trials(db: Path | str) -> list[FrozenTrial]:
    if is_journal(db):
        return optuna.load_study(study_name=STUDY, storage=JournalStorage(JournalFileBackend(str(db)))).get_trials()
    return optuna.load_study(study_name=STUDY, storage=storage_url(db)).get_trials()


def _journal_trials(db: Path) -> list[FrozenTrial]:
    """The trials of a journal file while processes use it (none before the study exists)."""
    if not db.exists():
        return []
    storage = JournalStorage(JournalFileBackend(str(db)))
    studies = storage.get_all_studies()
    return storage.get_all_trials(studies[0]._study_id, deepcopy=False) if studies else []


def _states(trials: list[FrozenTrial]) -> dict[TrialState, int]:
    return {s: sum(t.state == s for t in trials) for s in TrialState}


def _proc_table() -> dict[int, tuple[int, str, str]]:
    """pid -> (parent pid, state letter, command line) of every process."""
    table = {}
    for d in os.listdir("/proc"):
        if not d.isdigit():
            continue
        try:
            stat = Path(f"/proc/{d}/stat").read_text()
            cmd = Path(f"/proc/{d}/cmdline").read_bytes().replace(b"\0", b" ").decode()
        except OSError:
            continue
        fields = stat.rsplit(")", 1)[1].split()
        table[int(d)] = (int(fields[1]), fields[0], cmd)
    return table


def _descendants(pid: int) -> dict[int, str]:
    """Live descendants of ``pid`` and their command lines."""
    table = _proc_table()
    found: dict[int, str] = {}
    frontier = [pid]
    while frontier:
        parent = frontier.pop()
        for child, (ppid, state, cmd) in table.items():
            if ppid == parent and child not in found and state != "Z":
                found[child] = cmd
                frontier.append(child)
    return found


def _alive(pid: int) -> bool:
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


def _wait_for(condition, timeout: float = 60, what: str = "condition"):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = condition()
        if value:
            return value
        time.sleep(0.05)
    raise AssertionError(f"timed out waiting for {what}")


def _query(db: Path | str, sql: str) -> list[tuple]:
    """Rows of ``sql`` on the storage while processes use it (plain SQL: opening it with Optuna would create
    the schema of a storage that a process under test is about to create); none before the schema exists.
    ``db`` is an SQLite file or a database server's URL."""
    if isinstance(db, str):
        engine = sqlalchemy.create_engine(storage_url(db), poolclass=sqlalchemy.pool.NullPool)
        try:
            with engine.connect() as con:
                return [tuple(row) for row in con.execute(sqlalchemy.text(sql))]
        except sqlalchemy.exc.ProgrammingError as e:
            if "does not exist" in str(e):
                return []
            raise
        finally:
            engine.dispose()
    if not db.exists():
        return []
    con = sqlite3.connect(db, timeout=30)
    try:
        return con.execute(sql).fetchall()
    except sqlite3.OperationalError as e:
        if "no such table" in str(e):
            return []
        raise
    finally:
        con.close()


def _complete_count(db: Path | str) -> int:
    if is_journal(db):
        return sum(t.state == TrialState.COMPLETE for t in _journal_trials(Path(db)))
    rows = _query(db, "SELECT count(*) FROM trials WHERE state = 'COMPLETE'")
    return rows[0][0] if rows else 0


def _running_of(db: Path | str, pids: set[int]) -> list[tuple[int, int]]:
    """(trial number, worker pid) of the RUNNING trials of ``pids``."""
    if is_journal(db):
        found = [(t.number, int(t.user_attrs["worker"].rsplit(":", 1)[1])) for t in _journal_trials(Path(db))
                 if t.state == TrialState.RUNNING and "worker" in t.user_attrs]
        return [(number, pid) for number, pid in found if pid in pids]
    rows = _query(db, "SELECT t.number, a.value_json FROM trials t JOIN trial_user_attributes a "
                      "ON a.trial_id = t.trial_id WHERE t.state = 'RUNNING' AND a.key = 'worker'")
    found = [(number, int(json.loads(worker).rsplit(":", 1)[1])) for number, worker in rows]
    return [(number, pid) for number, pid in found if pid in pids]


def _kill_in_a_trial(db: Path | str, pids: set[int]) -> FrozenTrial:
    """Freeze (SIGSTOP) one of ``pids`` while a trial of it is RUNNING in the storage, kill -9 it, and return
    that trial as stored."""
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        number, pid = _wait_for(lambda: _running_of(db, pids), what="a running trial")[0]
        os.kill(pid, signal.SIGSTOP)
        if (number, pid) in _running_of(db, {pid}):
            os.kill(pid, signal.SIGKILL)
            _wait_for(lambda: not _alive(pid), 10, "the killed process to go")
            return next(t for t in _trials(db) if t.number == number)
        os.kill(pid, signal.SIGCONT)  # it finished that trial just before the stop: catch the next one
    raise AssertionError("no trial caught running")


def _workers(proc: subprocess.Popen) -> set[int]:
    """The two worker processes of a ``--jobs 2`` run: its descendants but multiprocessing's resource tracker
    (forked workers have the main process's command line, spawned ones ``spawn_main``)."""
    def two_workers() -> set[int] | None:
        workers = {p for p, cmd in _descendants(proc.pid).items() if "resource_tracker" not in cmd}
        return workers if len(workers) == 2 else None

    return _wait_for(two_workers, what="the worker processes")


def _assert_numbers_unique(trials: list[FrozenTrial]) -> None:
    assert sorted(t.number for t in trials) == list(range(len(trials)))


#: The storages of the process tests: SQLite, and the journal file with fabgen's heartbeats and lock.
SUFFIXES = [".db", ".journal"]


@pytest.mark.parametrize("suffix", SUFFIXES)
def test_sigint_stops_every_worker_and_a_resume_completes_exactly(planner, tmp_path, suffix):
    db = tmp_path / f"i{suffix}"
    proc = _start(_argv(planner, db, 16, "--jobs", "2"))
    workers = _workers(proc)
    _wait_for(lambda: _complete_count(db) >= 2, what="two complete trials")
    family = workers | set(_descendants(proc.pid))  # with multiprocessing's resource tracker
    os.kill(proc.pid, signal.SIGINT)  # to the main process only, not its process group
    rc, err = _finish(proc, 30)
    assert rc == 130
    _wait_for(lambda: not any(_alive(p) for p in family), 5, "every worker to exit")
    first = _trials(db)
    n_done = _states(first)[TrialState.COMPLETE]
    assert f"interrupted by SIGINT: {n_done} of 16 trials complete" in err
    assert 2 <= n_done < 16 and _states(first)[TrialState.RUNNING] == 0
    assert all(t.user_attrs.get("interrupted") for t in first if t.state == TrialState.FAIL)
    _assert_numbers_unique(first)

    rc, err = _finish(_start(_argv(planner, db, 16, "--jobs", "2")))
    assert rc == 0, err
    second = _trials(db)
    _assert_numbers_unique(second)
    assert _states(second)[TrialState.COMPLETE] == 16 and _states(second)[TrialState.RUNNING] == 0
    kept = {t.number: (t.value, t.params) for t in second if t.state == TrialState.COMPLETE}
    assert all(kept[t.number] == (t.value, t.params) for t in first if t.state == TrialState.COMPLETE)


@pytest.mark.parametrize("suffix", SUFFIXES)
def test_sigterm_exits_143_and_leaves_no_running_trial(planner, tmp_path, suffix):
    db = tmp_path / f"t{suffix}"
    proc = _start(_argv(planner, db, 200))
    _wait_for(lambda: _complete_count(db) >= 2, what="two complete trials")
    os.kill(proc.pid, signal.SIGTERM)
    rc, err = _finish(proc, 30)
    trials = _trials(db)
    assert rc == 143 and "interrupted by SIGTERM" in err
    assert _states(trials)[TrialState.RUNNING] == 0 and _states(trials)[TrialState.COMPLETE] < 200
    assert all(t.user_attrs.get("interrupted") for t in trials if t.state == TrialState.FAIL)


def _assert_retried(trials: list[FrozenTrial], lost: FrozenTrial, summary: Path, lost_trials: int = 1) -> None:
    """The lost trial is FAIL and a COMPLETE copy with its parameters records it as the retried trial; the
    command's summary counts the ``lost_trials`` trials the worker was running as lost with it."""
    assert json.loads(summary.read_text())["not_counted"]["lost_worker"] == lost_trials
    by_number = {t.number: t for t in trials}
    assert by_number[lost.number].state == TrialState.FAIL
    [copy] = [t for t in trials if RetryHeartbeatStaleTrialCallback.retried_trial_number(t) == lost.number]
    assert copy.state == TrialState.COMPLETE and copy.number > lost.number
    assert {k: copy.params[k] for k in lost.params} == lost.params
    assert copy.user_attrs.get("source") == lost.user_attrs.get("source")


@pytest.mark.parametrize("suffix", SUFFIXES)
def test_a_killed_worker_trial_is_retried_and_the_total_is_exact(planner, tmp_path, suffix):
    db = tmp_path / f"k{suffix}"
    proc = _start(_argv(planner, db, 16, "--jobs", "2"))
    lost = _kill_in_a_trial(db, _workers(proc))
    rc, err = _finish(proc)
    assert rc == 0 and "was killed by SIGKILL" in err
    trials = _trials(db)
    _assert_numbers_unique(trials)
    assert _states(trials)[TrialState.COMPLETE] == 16 and _states(trials)[TrialState.RUNNING] == 0
    _assert_retried(trials, lost, db.parent / "out" / "summary.json")


@pytest.mark.parametrize("suffix", SUFFIXES)
def test_a_run_killed_mid_trial_resumes_with_the_trial_retried(planner, tmp_path, suffix):
    db = tmp_path / f"r{suffix}"
    proc = _start(_argv(planner, db, 12))
    _wait_for(lambda: _complete_count(db) >= 2, what="two complete trials")
    lost = _kill_in_a_trial(db, {proc.pid})
    assert proc.wait(10) == -signal.SIGKILL
    assert next(t for t in _trials(db) if t.number == lost.number).state == TrialState.RUNNING  # as it died
    # the trial it ran, and the next one where it had sampled it ahead (one worker samples while it runs)
    running = [t for t in _trials(db) if t.state == TrialState.RUNNING]
    assert 1 <= len(running) <= 2   # (a trial claimed an instant before the kill may not name its worker yet)
    assert all(t.user_attrs.get("worker", f":{proc.pid}").endswith(f":{proc.pid}") for t in running)

    rc, err = _finish(_start(_argv(planner, db, 12)))
    assert rc == 0, err
    trials = _trials(db)
    _assert_numbers_unique(trials)
    assert _states(trials)[TrialState.COMPLETE] == 12 and _states(trials)[TrialState.RUNNING] == 0
    _assert_retried(trials, lost, db.parent / "out" / "summary.json", len(running))


def test_a_multi_objective_study_is_interrupted_resumed_and_survives_a_killed_worker(planner, tmp_path):
    """The same machinery with Optuna's multi-objective study: SIGINT stops it with no trial RUNNING, a resume
    with two workers, one of them killed mid-trial, ends with exactly the total, the lost trial retried with
    its parameters and every trial three values."""
    db, mo = tmp_path / "m.db", ("--objectives", "dist,path,clear")
    proc = _start(_argv(planner, db, 14, *mo))
    _wait_for(lambda: _complete_count(db) >= 2, what="two complete trials")
    os.kill(proc.pid, signal.SIGINT)
    rc, err = _finish(proc, 30)
    first = _trials(db)
    assert rc == 130 and "interrupted by SIGINT" in err and _states(first)[TrialState.RUNNING] == 0
    assert (db.parent / "out" / "pareto.json").is_file()   # the front so far

    proc = _start(_argv(planner, db, 14, *mo, "--jobs", "2"))
    lost = _kill_in_a_trial(db, _workers(proc))
    rc, err = _finish(proc)
    assert rc == 0 and "was killed by SIGKILL" in err
    trials = _trials(db)
    _assert_numbers_unique(trials)
    assert _states(trials)[TrialState.COMPLETE] == 14 and _states(trials)[TrialState.RUNNING] == 0
    assert all(len(t.values) == 3 for t in trials if t.state == TrialState.COMPLETE)
    kept = {t.number: (t.values, t.params) for t in trials if t.state == TrialState.COMPLETE}
    assert all(kept[t.number] == (t.values, t.params) for t in first if t.state == TrialState.COMPLETE)
    _assert_retried(trials, lost, db.parent / "out" / "summary.json")


def _assert_none_lost(trials: list[FrozenTrial]) -> None:
    """No trial was taken for a dead worker's: every FAIL trial is a surplus one (given up by a worker that
    found the study full) and none is a retry."""
    assert all(t.user_attrs.get("surplus") for t in trials if t.state == TrialState.FAIL)
    assert not [t.number for t in trials if RetryHeartbeatStaleTrialCallback.retried_trial_number(t) is not None]


@pytest.mark.parametrize("suffix", SUFFIXES)
def test_processes_started_together_on_a_new_storage_all_succeed(planner, tmp_path, suffix):
    db = tmp_path / f"c{suffix}"
    procs = [_start(_argv(planner, db, 9, out=f"out-{i}", duration=0.5)) for i in range(3)]
    results = [_finish(p) for p in procs]
    assert [rc for rc, _ in results] == [0, 0, 0], [err for _, err in results]
    trials = _trials(db)
    _assert_numbers_unique(trials)
    assert _states(trials)[TrialState.COMPLETE] == 9 and _states(trials)[TrialState.RUNNING] == 0
    assert [t.number for t in trials if t.user_attrs.get("source") == "manual"] == [0]
    _assert_none_lost(trials)


_RACE = """
import sys, time
from fabgen.tune.study import StudyConfig, run_study
from tune_fakes import QuadraticRecipe
config = StudyConfig(storage=sys.argv[1], study_name="{study}", n_trials=int(sys.argv[2]), progress=False)
time.sleep(max(0.0, float(sys.argv[3]) - time.time()))
outcome = run_study(config, QuadraticRecipe())
print(outcome.new_trials)
""".format(study=STUDY)


ENV = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), str(ROOT / "tests"), os.environ.get("PYTHONPATH", "")])}


@pytest.mark.parametrize("suffix", SUFFIXES)
def test_processes_started_at_the_same_instant_create_one_study_and_an_exact_total(tmp_path, suffix):
    # fast trials from four processes released at once: the schema, the study and the last slots are contended
    db, start = tmp_path / f"x{suffix}", time.time() + 4
    procs = [subprocess.Popen([sys.executable, "-c", _RACE, str(db), "25", str(start)], env=ENV, text=True,
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE) for _ in range(4)]
    outs = [p.communicate(timeout=120) for p in procs]
    assert [p.returncode for p in procs] == [0] * 4, [err for _, err in outs]
    trials = _trials(db)
    _assert_numbers_unique(trials)
    assert _states(trials)[TrialState.COMPLETE] == 25 == sum(int(out) for out, _ in outs)
    assert _states(trials)[TrialState.RUNNING] == 0
    assert [t.number for t in trials if t.user_attrs.get("source") == "manual"] == [0]


_SLEEPY = """
import sys, time
from fabgen.tune.study import StudyConfig, run_study
from tune_fakes import SleepRecipe
config = StudyConfig(storage=sys.argv[1], study_name="{study}", n_trials=int(sys.argv[2]), heartbeat=1,
                     jobs=int(sys.argv[3]), progress=False)
print(run_study(config, SleepRecipe(0.3)).new_trials, flush=True)
""".format(study=STUDY)


def _sleepy(db: Path, trials: int, jobs: int = 1, **popen) -> subprocess.Popen:
    """A process that runs ``trials`` trials of 0.3 s each on ``db`` with heartbeats every second."""
    return subprocess.Popen([sys.executable, "-c", _SLEEPY, str(db), str(trials), str(jobs)], env=ENV, text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, **popen)


#: Times the three processes of the busy-lock test start together on a new journal (about 6 s each).
BUSY_LOCK_REPEATS = 5
#: Seconds the busy-lock test holds the journal's lock: longer than the grace period of heartbeats every second.
BUSY_LOCK_S = 3.5

_TOGETHER = """
import sys, time
from pathlib import Path
from fabgen.tune.study import StudyConfig, run_study
from tune_fakes import SleepRecipe
folder = Path(sys.argv[1])
for repeat in range(int(sys.argv[2])):   # each study from the time in its go file on
    go = folder / f"go-{{repeat}}"
    while not go.exists():
        time.sleep(0.02)
    time.sleep(max(0.0, float(go.read_text()) - time.time()))
    config = StudyConfig(storage=str(folder / f"{{repeat}}.journal"), study_name="{study}", n_trials=6, heartbeat=1,
                         progress=False)
    print(run_study(config, SleepRecipe(0.3)).new_trials, flush=True)
""".format(study=STUDY)


def test_three_processes_on_one_journal_lose_no_live_trial_while_its_lock_is_busy(tmp_path):
    """Three processes start a study together on a new journal with heartbeats every second, and the lock is
    held past the grace period while their trials run, BUSY_LOCK_REPEATS times: heartbeats a busy lock holds
    back are not deaths (no trial is stale while the lock is held, none is failed or retried after, nothing is
    printed) and the manual set runs once."""
    procs = [subprocess.Popen([sys.executable, "-c", _TOGETHER, str(tmp_path), str(BUSY_LOCK_REPEATS)], env=ENV,
                              text=True, stdout=subprocess.PIPE, stderr=subprocess.PIPE) for _ in range(3)]
    try:
        for repeat in range(BUSY_LOCK_REPEATS):
            db = tmp_path / f"{repeat}.journal"
            go = tmp_path / f"go-{repeat}"
            go.with_suffix(".tmp").write_text(str(time.time() + (2.5 if repeat == 0 else 0.2)))  # imports first
            go.with_suffix(".tmp").rename(go)
            _wait_for(lambda: _complete_count(db) >= 1, what="a complete trial")
            storage = open_storage(storage_url(db), heartbeat=1)
            study_id = storage.get_all_studies()[0]._study_id
            with storage.exclusive():   # every append waits, every heartbeat is late
                time.sleep(BUSY_LOCK_S)
                running = storage.get_all_trials(study_id, states=(TrialState.RUNNING,))
                late = [t for t in running if time.time() - t.system_attrs.get(HEARTBEAT_ATTR, math.inf)
                        > storage.grace_period]
                assert late and storage._get_stale_trial_ids(study_id) == []
            new = [int(p.stdout.readline()) for p in procs]   # each process ended this study
            trials = _trials(db)
            assert _states(trials)[TrialState.COMPLETE] == 6 == sum(new)
            assert [t.number for t in trials if t.user_attrs.get("source") == "manual"] == [0]
            _assert_none_lost(trials)
        outs = [p.communicate(timeout=60) for p in procs]
        assert [p.returncode for p in procs] == [0] * 3 and not any(err for _, err in outs), outs
    finally:
        for p in procs:
            p.kill()
            p.wait()


def test_workers_stop_when_their_main_process_is_killed(tmp_path):
    db = tmp_path / "o.journal"
    main = _sleepy(db, 200, jobs=2)
    workers = _workers(main)
    _wait_for(lambda: _complete_count(db) >= 2 and _running_of(db, workers), what="trials of the workers")
    main.kill()
    main.wait(10)
    _wait_for(lambda: not any(_alive(p) for p in workers), 5, "the orphaned workers to exit")
    trials = _trials(db)
    assert _states(trials)[TrialState.RUNNING] == 0 and _states(trials)[TrialState.COMPLETE] < 200
    assert all(t.user_attrs.get("interrupted") for t in trials if t.state == TrialState.FAIL)


def test_a_resume_after_the_whole_group_was_killed_completes_at_once(tmp_path):
    db = tmp_path / "g.journal"
    group = _sleepy(db, 8, jobs=2, start_new_session=True)
    workers = _workers(group)
    _wait_for(lambda: _complete_count(db) >= 2 and _running_of(db, workers), what="trials of the workers")
    while True:   # frozen at a moment when every running trial has recorded its worker, then killed
        os.killpg(group.pid, signal.SIGSTOP)
        if all("worker" in t.user_attrs for t in _journal_trials(db) if t.state == TrialState.RUNNING):
            break
        os.killpg(group.pid, signal.SIGCONT)
        time.sleep(0.05)
    os.killpg(group.pid, signal.SIGKILL)
    group.wait(10)
    _wait_for(lambda: not any(_alive(p) for p in workers), 5, "the killed workers to go")
    lost = [t for t in _trials(db) if t.state == TrialState.RUNNING]
    assert lost   # left as they died
    t0 = time.monotonic()
    resume = _sleepy(db, 8)
    out, err = resume.communicate(timeout=60)
    assert resume.returncode == 0, err
    assert time.monotonic() - t0 < 20   # no lock to wait for, no grace period for the dead workers' trials
    trials = _trials(db)
    assert _states(trials)[TrialState.COMPLETE] == 8 and _states(trials)[TrialState.RUNNING] == 0
    retried = {RetryHeartbeatStaleTrialCallback.retried_trial_number(t) for t in trials}
    assert all(t.number in retried for t in lost)


# ------------------------------------------------------------------------- outputs that cannot be written

@pytest.fixture()
def a_file(tmp_path) -> Path:
    f = tmp_path / "a_file"
    f.write_text("not a folder, not a database\n")
    return f


@pytest.mark.parametrize("case", ["storage under a file", "storage is a folder", "storage not sqlite",
                                  "storage not a journal", "out is a file", "out under a file",
                                  "evaluate out is a file"])
def test_unwritable_outputs_name_the_path(planner, tmp_path, a_file, case, capsys):
    storage, out, named = tmp_path / "ok.db", tmp_path / "out", None
    if case == "storage under a file":
        storage, named = a_file / "studies.db", a_file  # the error names the part that is a file
    elif case == "storage is a folder":
        storage = named = tmp_path
    elif case == "storage not sqlite":
        storage = named = a_file
    elif case == "storage not a journal":
        storage = named = a_file.rename(tmp_path / "notes.journal")
    elif case in ("out is a file", "evaluate out is a file"):
        out = named = a_file
    else:
        out, named = a_file / "out", a_file
    if case.startswith("evaluate"):
        argv = ["evaluate", planner, "--params", "manual", "--seeds", "1", "--duration", "0.5", "--out", str(out)]
    else:
        argv = ["tune", planner, "--duration", "0.5", "--trials", "1", "--quiet", "--storage", str(storage),
                "--out", str(out)]
    assert fabgen_main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"fabgen {argv[0]}: error: ") and err.count("\n") == 1 and str(named) in err, err
    assert "pass another --" in err
    if case.startswith("out"):
        assert not (tmp_path / "ok.db").exists()  # the outputs are checked before any tuning


def _read_only_run(target: Path, argv: list[str]) -> subprocess.CompletedProcess:
    """``fabgen ARGV`` in a mount namespace where the file or folder ``target`` is mounted read-only (read-only
    even for root, who ignores permission bits)."""
    if shutil.which("unshare") is None:
        pytest.skip("needs unshare(1) for a read-only bind mount")
    probe = subprocess.run(["unshare", "-m", "sh", "-c", f'mount --bind "{target}" "{target}"'], capture_output=True)
    if probe.returncode != 0:
        pytest.skip(f"mount namespaces are not available here: {probe.stderr.decode().strip()}")
    script = (f'mount --bind "{target}" "{target}" && mount -o remount,bind,ro "{target}" "{target}" && '
              f'exec "{sys.executable}" -m fabgen.cli "$@"')
    return subprocess.run(["unshare", "-m", "sh", "-c", script, "sh", *argv], cwd=ROOT, capture_output=True,
                          text=True, timeout=120)


@pytest.mark.parametrize("case", ["storage folder", "storage file", "out folder"])
def test_read_only_storage_and_outputs_name_the_path(planner, tmp_path, case):
    ro = tmp_path / "ro"
    ro.mkdir()
    storage, out = tmp_path / "ok.db", tmp_path / "out"
    if case == "storage folder":
        storage, target = ro / "studies.db", ro
    elif case == "storage file":  # an existing SQLite file that cannot be written (as after chmod 444)
        storage = target = tmp_path / "studies.db"
        sqlite3.connect(storage).execute("CREATE TABLE t (x)").connection.close()
    else:
        out = target = ro
    res = _read_only_run(target, ["tune", planner, "--duration", "0.5", "--trials", "1", "--quiet",
                                  "--storage", str(storage), "--out", str(out)])
    assert res.returncode == 2 and "Traceback" not in res.stderr, res.stderr
    assert res.stderr.startswith("fabgen tune: error: ") and res.stderr.count("\n") == 1, res.stderr
    assert str(target) in res.stderr and "pass another --" in res.stderr, res.stderr


def _exit_at_once() -> None:
    os._exit(7)


def test_a_forked_call_gives_its_result_raises_its_error_and_names_a_silent_death():
    """ForkedCall (the validation's parts, the plots): a forked helper's return value and exception come back as
    they are; one that dies without a word is a HelperError naming its exit code."""
    from fabgen.tune.processes import ForkedCall, HelperError

    assert ForkedCall(divmod, 17, 5).result() == (3, 2)
    with pytest.raises(ZeroDivisionError):
        ForkedCall(divmod, 1, 0).result()
    with pytest.raises(HelperError, match="exit code 7"):
        ForkedCall(_exit_at_once).result()
