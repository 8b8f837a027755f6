"""A study's journal file (fabgen/tune/journal.py, the journal storage of fabgen/tune/storage.py): a damaged
journal is refused with a one-line error that names the file and the fix, or, cut off at its end as a crash
leaves it, recovered with every complete trial; a writer killed in the middle of a record, holding the lock,
leaves neither a lock nor a lost trial; a trial is stale when its worker is dead, not when its heartbeat is
late; a heartbeat due as its trial finishes records nothing and warns of nothing."""

from __future__ import annotations

import json
import logging
import os
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path
from typing import Callable

import optuna
import pytest
from optuna.storages import JournalStorage
from optuna.storages.journal import JournalFileBackend
from optuna.trial import FrozenTrial, TrialState

from fabgen.tune.processes import process_identity
from fabgen.tune.storage import HEARTBEAT_ATTR, PROCESS_ATTR, StudyError, open_storage, storage_url
from fabgen.tune.study import StudyConfig, run_study
from fabgen.tune.workers import _Heartbeat
from tune_fakes import QuadraticRecipe

ROOT = Path(__file__).resolve().parents[1]
ENV = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), str(ROOT / "tests"), os.environ.get("PYTHONPATH", "")])}
STUDY = "s"
#: Trials of the journal a process writes (:func:`journal`) and of the run on it after the damage.
BEFORE, AFTER = 4, 6

pytestmark = [pytest.mark.filterwarnings("ignore::optuna.exceptions.ExperimentalWarning"),
              pytest.mark.filterwarnings("ignore:Heartbeat of storage:UserWarning")]   # study.ask with heartbeats

_WRITE = f"""
import sys
from fabgen.tune.study import StudyConfig, run_study
from tune_fakes import QuadraticRecipe
run_study(StudyConfig(storage=sys.argv[1], study_name="{STUDY}", n_trials={BEFORE}, heartbeat=1, progress=False),
          QuadraticRecipe())
"""


@pytest.fixture(scope="module")
def journal(tmp_path_factory) -> bytes:
    """The journal of a study of BEFORE trials, as a process that has ended wrote it."""
    path = tmp_path_factory.mktemp("journal") / "base.journal"
    subprocess.run([sys.executable, "-c", _WRITE, str(path)], env=ENV, check=True, timeout=120)
    return path.read_bytes()


def _config(path: Path) -> StudyConfig:
    return StudyConfig(storage=str(path), study_name=STUDY, n_trials=AFTER, heartbeat=1, progress=False)


def _lines(data: bytes) -> list[bytes]:
    return data.splitlines(keepends=True)


def _first(data: bytes, op_code: int) -> int:
    """The index of the first line of ``data`` with ``op_code``."""
    return next(i for i, line in enumerate(_lines(data)) if json.loads(line)["op_code"] == op_code)


def _readable(data: bytes, folder: Path) -> list[FrozenTrial]:
    """The trials Optuna's own reader gets from ``data`` (a copy, so the journal under test is not read)."""
    copy = folder / "readable-copy"
    copy.mkdir()
    (copy / "j.journal").write_bytes(data)
    storage = JournalStorage(JournalFileBackend(str(copy / "j.journal")))
    studies = storage.get_all_studies()
    return storage.get_all_trials(studies[0]._study_id) if studies else []


def _cut_inside(data: bytes) -> tuple[bytes, str]:
    lines = _lines(data)
    k = len(lines) // 2   # an earlier record loses its second half and newline: it runs into the next one
    return b"".join(lines[:k] + [lines[k][:len(lines[k]) // 2]] + lines[k + 1:]), f"line {k + 1} is not JSON"


def _duplicated(data: bytes) -> tuple[bytes, str]:
    lines = _lines(data)
    k = _first(data, 4)   # the creation of the first trial, copied to the end (as a careless merge does)
    return data + lines[k], f"line {len(lines) + 1} repeats line {k + 1} exactly"


def _sqlite(path: Path) -> bytes:
    db = path.with_name("other.db")
    con = sqlite3.connect(db)
    con.execute("CREATE TABLE t (x)")
    con.commit()
    con.close()
    return db.read_bytes()


def _record(**fields) -> bytes:
    return json.dumps({"op_code": fields.pop("op_code"), "worker_id": "w", **fields}, separators=(",", ":")).encode() \
        + b"\n"


#: kind -> (what happens, the damaged file and a part of the message from the journal and its path)
DAMAGE: dict[str, tuple[str, Callable[[bytes, Path], tuple[bytes, str]]]] = {
    "cut inside the last record": ("recovered", lambda d, p: (d[:-7], "bytes after its last complete record (a record cut off)")),
    "cut inside an earlier record": ("refused", lambda d, p: _cut_inside(d)),
    "cut to zero bytes": ("new study", lambda d, p: (b"", "")),
    "garbage text appended": ("refused", lambda d, p: (d + b"some notes about the study\n",
                                                       f"line {len(_lines(d)) + 1} is not JSON")),
    "binary appended": ("refused", lambda d, p: (d + bytes(range(256)), f"line {len(_lines(d)) + 1} is not JSON")),
    "NUL bytes appended": ("recovered", lambda d, p: (d + b"\x00" * 512, "512 bytes after its last complete record (NUL bytes)")),
    "bad op code": ("refused", lambda d, p: (d + _record(op_code=42), "has the unknown op code 42")),
    "unknown study": ("refused", lambda d, p: (d + _record(op_code=2, study_id=7, user_attr={"a": 1}),
                                               "study id 7, which no earlier line creates")),
    "unknown trial": ("refused", lambda d, p: (d + _record(op_code=8, trial_id=99, user_attr={"a": 1}),
                                               "trial id 99, which no earlier line creates")),
    "duplicated record": ("refused", lambda d, p: _duplicated(d)),
    "JSON that is not a record": ("refused", lambda d, p: (d + b"[1, 2, 3]\n", "is JSON but not a journal record")),
    "a record missing a field": ("refused", lambda d, p: (d + _record(op_code=4, study_id=0),
                                                          "is not a record Optuna can replay (KeyError")),
    "an SQLite file named .journal": ("refused", lambda d, p: (_sqlite(p), "is an SQLite database, not a journal")),
    "a text file named .journal": ("refused", lambda d, p: (b"# my notes\nnot a journal at all\n",
                                                            "is not an Optuna journal file (its first line is not JSON)")),
    "a lock file left behind": ("lock left", lambda d, p: (d, "is a lock file of Optuna's own journal lock")),
}


def _warnings(caplog) -> list[str]:
    return [r.getMessage() for r in caplog.records if r.name == "fabgen.tune" and r.levelno >= logging.WARNING]


@pytest.mark.parametrize("kind", list(DAMAGE))
def test_a_damaged_journal_is_refused_with_the_fix_or_recovered_with_every_complete_trial(kind, journal, tmp_path,
                                                                                          caplog):
    path = tmp_path / "studies.journal"
    outcome, damage = DAMAGE[kind]
    data, fragment = damage(journal, path)
    for other in tmp_path.iterdir():
        other.unlink()
    path.write_bytes(data)
    if outcome == "lock left":   # what Optuna's symlink lock leaves when its holder is killed
        os.symlink(path, f"{path}.lock")
    if outcome == "refused":
        with pytest.raises(StudyError) as e:
            run_study(_config(path), QuadraticRecipe())
        message = str(e.value)
        assert "\n" not in message and str(path) in message and fragment in message, message
        assert "--storage" in message or "sed -i" in message, message   # the fix
        assert path.read_bytes() == data and list(tmp_path.iterdir()) == [path]   # untouched, no copy made
        return
    before = [t for t in _readable(data, tmp_path) if t.state == TrialState.COMPLETE]
    t0 = time.monotonic()
    outcome_ = run_study(_config(path), QuadraticRecipe())
    assert time.monotonic() - t0 < 20   # nothing waits for a lock
    after = {t.number: t for t in outcome_.study.get_trials()}
    assert outcome_.complete == AFTER and not any(t.state == TrialState.RUNNING for t in after.values())
    assert len(before) >= (0 if outcome == "new study" else BEFORE - 1)   # a cut may take the last completion
    for t in before:   # every complete trial is kept as it was
        assert after[t.number].state == TrialState.COMPLETE
        assert (after[t.number].value, after[t.number].params) == (t.value, t.params)
    warned = _warnings(caplog)
    backups = sorted(tmp_path.glob("studies.journal.cut-*"))
    if outcome == "recovered":
        assert len(backups) == 1 and backups[0].read_bytes() == data
        assert len(warned) == 1 and fragment in warned[0] and str(backups[0]) in warned[0], warned
    elif outcome == "lock left":
        assert not backups and Path(f"{path}.lock").is_symlink()   # left alone: its holder cannot be told
        assert len(warned) == 1 and fragment in warned[0], warned
    else:
        assert not backups and not warned, warned
        assert [t.number for t in after.values() if t.user_attrs.get("source") == "manual"] == [0]


_WRITER = """
import fcntl, json, os, sys, time
fd = os.open(sys.argv[1], os.O_WRONLY | os.O_APPEND)
fcntl.flock(fd, fcntl.LOCK_EX)   # the journal's lock, as fabgen's writers take it
for i in range(3):
    record = json.dumps({"op_code": 2, "worker_id": "writer", "study_id": 0, "user_attr": {f"note{i}": i}},
                        separators=(",", ":")).encode() + b"\\n"
    for byte in record[:len(record) // 2] if i == 2 else record:   # byte by byte; the last record half
        os.write(fd, bytes([byte]))
print("ready", flush=True)
time.sleep(600)
"""


def test_a_writer_killed_mid_record_holding_the_lock_leaves_every_complete_trial(journal, tmp_path, caplog):
    path = tmp_path / "studies.journal"
    path.write_bytes(journal)
    writer = subprocess.Popen([sys.executable, "-c", _WRITER, str(path)], stdout=subprocess.PIPE, text=True)
    assert writer.stdout.readline().strip() == "ready"
    writer.kill()
    assert writer.wait(10) == -signal.SIGKILL
    damaged = path.read_bytes()
    assert not damaged.endswith(b"\n")   # it died inside a record
    before = [t for t in _readable(damaged, tmp_path) if t.state == TrialState.COMPLETE]
    t0 = time.monotonic()
    outcome = run_study(_config(path), QuadraticRecipe())
    assert time.monotonic() - t0 < 10   # the kernel released the dead writer's lock
    after = {t.number: t for t in outcome.study.get_trials()}
    assert len(before) == BEFORE and outcome.complete == AFTER
    assert all((after[t.number].value, after[t.number].params) == (t.value, t.params) for t in before)
    assert {k: v for k, v in outcome.study.user_attrs.items() if k.startswith("note")} == {"note0": 0, "note1": 1}
    [backup] = tmp_path.glob("studies.journal.cut-*")
    assert backup.read_bytes() == damaged
    assert [w for w in _warnings(caplog) if "(a record cut off)" in w and str(backup) in w]


def test_a_trial_is_stale_when_its_worker_is_dead_not_when_its_heartbeat_is_late(tmp_path):
    storage = open_storage(storage_url(tmp_path / "h.journal"), heartbeat=1)   # a grace period of 3 s
    study = optuna.create_study(storage=storage, study_name="h")
    live, ended = subprocess.Popen(["sleep", "60"]), subprocess.Popen(["sleep", "60"])
    try:
        identities = {"live": process_identity(live.pid), "ended": process_identity(ended.pid)}
        ended.kill()
        ended.wait()
        now = time.time()
        cases = {"live, late heartbeat": ("live", now - 60), "ended, fresh heartbeat": ("ended", now),
                 "elsewhere, late heartbeat": ("elsewhere", now - 60), "elsewhere, fresh": ("elsewhere", now),
                 "none recorded, late heartbeat": (None, now - 60)}
        ids = {}
        for case, (process, beat) in cases.items():
            trial = study.ask()
            ids[trial._trial_id] = case
            if process is not None:
                identity = identities.get(process, "another-host:1:boot:1:1")
                storage.set_trial_system_attr(trial._trial_id, PROCESS_ATTR, identity)
            storage.set_trial_system_attr(trial._trial_id, HEARTBEAT_ATTR, beat)
        stale = {ids[i] for i in storage._get_stale_trial_ids(study._study_id)}
        assert stale == {"ended, fresh heartbeat", "elsewhere, late heartbeat", "none recorded, late heartbeat"}
    finally:
        live.kill()
        live.wait()


def test_a_heartbeat_due_as_its_trial_finishes_records_nothing_and_warns_of_nothing(tmp_path, caplog):
    path = tmp_path / "f.journal"
    storage = open_storage(storage_url(path), heartbeat=1)
    study = optuna.create_study(storage=storage, study_name="f")
    trial = study.ask()
    storage.record_heartbeat(trial._trial_id)
    assert storage.get_trial(trial._trial_id).system_attrs[PROCESS_ATTR] == process_identity()
    study.tell(trial, 1.0)
    size = path.stat().st_size
    with _Heartbeat(storage, trial._trial_id, 1):   # a first beat at once, another after 1 s
        time.sleep(1.3)
    assert path.stat().st_size == size and not _warnings(caplog)


def test_appends_are_synced_out_of_the_lock_by_the_writing_process(tmp_path):
    """An append is in the file when it returns (another process reads it) and on disk once ``sync_all`` returns:
    the syncer's count of synced appends reaches the count written; a forked child syncs its own appends (its own thread) before it exits; an fsync that fails is
    an error naming the journal."""
    import multiprocessing as mp

    from fabgen.tune.journal import FlockLock, JournalError, JournalFile, _Syncer, sync_all

    path = tmp_path / "j.journal"
    backend = JournalFile(str(path), FlockLock(str(path)))
    syncer = backend._syncer
    before = syncer._written if syncer._pid == os.getpid() else 0
    for i in range(50):
        backend.append_logs([{"op_code": 0, "worker_id": "w", "study_name": f"s{i}", "directions": [1]}])
    assert len(path.read_text().splitlines()) == 50
    sync_all()
    assert syncer._synced == syncer._written == before + 50
    assert JournalFile(str(path), FlockLock(str(path)))._syncer is syncer   # one per file and process

    def child() -> None:
        backend.append_logs([{"op_code": 0, "worker_id": "c", "study_name": "child", "directions": [1]}])
        sync_all()
        os._exit(0 if backend._syncer._synced == backend._syncer._written == 1 else 3)   # its own count

    p = mp.get_context("fork").Process(target=child)
    p.start()
    p.join(30)
    assert p.exitcode == 0
    assert json.loads(path.read_text().splitlines()[-1])["study_name"] == "child"
    broken = _Syncer(str(tmp_path / "gone.journal"))
    broken.written()
    with pytest.raises(JournalError, match="gone.journal could not be written to disk"):
        broken.wait()
    broken.wait()   # reported once
    stopped = _Syncer(str(path))   # a thread that is gone: the wait syncs itself instead of waiting for ever
    stopped.written()
    stopped._thread = None
    with stopped._cv:
        stopped._written += 1
    stopped.wait()
    assert stopped._synced == stopped._written
