"""A study's journal file: the lock that orders its appends, the recovery of a record cut off by a crash, and
the check of the whole file before a process appends to it.

Optuna's journal file (``JournalFileBackend``) holds one JSON record per line; a writer appends a record and
its newline in one write under the lock, and every process replays the file into memory, whole lines only.

* Lock (:class:`FlockLock`): an exclusive ``flock(2)`` on the journal file itself. The kernel releases it
  when its holder dies, however it dies, so a lock is never left behind and no process waits for a dead
  holder or takes a lock over from a live one; a waiting writer sleeps in the kernel until the holder
  releases (an append, microseconds: the fsync is not under the lock, below). Every writer of a journal must
  take this lock: fabgen
  processes do, Optuna's own writers (``JournalFileSymlinkLock``, ``JournalFileOpenLock``: a lock file next
  to the journal) do not; readers (``optuna-dashboard``, ``optuna.load_study``) take no lock.
* Durability (:class:`JournalFile`): Optuna's backend fsyncs each append while it holds the lock, so every
  other writer waited for the disk (4 ms an append on this project's machines, 6 appends a trial). fabgen's
  writes under the lock and leaves the fsync to a thread of the writing process, which syncs the file after
  each burst of appends while the process runs on. A record is in the file (for every reader, and safe from
  the writer's death, SIGKILL included) once its append returns, and on disk a few milliseconds later; a
  process's records are all on disk once :func:`sync_all` returns, which a worker calls when its trials end
  and every process at exit. Only a crash of the machine itself in those milliseconds loses a record (the
  recovery below then drops a cut-off end), as with SQLite's ``synchronous=NORMAL`` that fabgen uses.
* Recovery: with the lock held no writer is in the middle of an append, so bytes after the last newline are
  what a writer killed in its write or stopped by a full disk left, or the NUL bytes a file system leaves
  after a crash; no reader ever counted them. When they look like that (the start of a record, NUL bytes),
  the lock drops them before the holder appends: the original is first copied next to the journal
  (:func:`backup_path`) and one warning says what was dropped. Other bytes there are a
  :class:`JournalError`, and the file is left as it is.
* Check (:func:`check_journal`): every line must be a record Optuna replays (a JSON object with a known op
  code, a writer id and the fields of its operation) of a study and a trial that earlier lines create; a
  record that is written once appears once: a trial's creation (a copy would be another trial, and every
  later record would apply to the trial after the one it names) and a change of a trial's state that carries
  its time (other records, e.g. a trial put back in the queue, may repeat and replay the same). A damaged line
  is a :class:`JournalError` naming the line and the fix, nothing is changed, and no trial is lost: only a
  cut-off end is repaired.

Optuna internals used here: ``JournalOperation`` and ``JournalStorageReplayResult`` (the replay of records,
``optuna.storages.journal._storage``) and ``BaseJournalFileLock`` (``optuna.storages.journal._file``).
"""

from __future__ import annotations

import atexit
import fcntl
import json
import logging
import os
import shutil
import threading
import time
from pathlib import Path
from typing import Any, BinaryIO

from optuna.exceptions import StorageInternalError
from optuna.storages.journal import JournalFileBackend
from optuna.storages.journal._file import BaseJournalFileLock
from optuna.storages.journal._storage import JournalOperation, JournalStorageReplayResult

#: How every record of Optuna's journal begins (``json.dumps`` of a dict whose first key is the op code).
RECORD_START = b'{"op_code":'
#: How an SQLite database begins (such a file named ``.journal`` is refused with the name it needs).
SQLITE_START = b"SQLite format 3\x00"
#: Operations on a study given by ``study_id``.
STUDY_OPS = frozenset({JournalOperation.DELETE_STUDY, JournalOperation.SET_STUDY_USER_ATTR,
                       JournalOperation.SET_STUDY_SYSTEM_ATTR, JournalOperation.CREATE_TRIAL})
#: Operations on a trial given by ``trial_id``.
TRIAL_OPS = frozenset({JournalOperation.SET_TRIAL_PARAM, JournalOperation.SET_TRIAL_STATE_VALUES,
                       JournalOperation.SET_TRIAL_INTERMEDIATE_VALUE, JournalOperation.SET_TRIAL_USER_ATTR,
                       JournalOperation.SET_TRIAL_SYSTEM_ATTR})
#: The writer id of the check's replay: no record has it, so the replay raises on no one's behalf.
_CHECK_WORKER = "fabgen-journal-check-"

_log = logging.getLogger("fabgen.tune")


class JournalError(StorageInternalError):
    """A journal file that is damaged or not a journal (the message names the file, the place and the fix)."""


def backup_path(path: Path) -> Path:
    """A free name next to ``path`` for a copy of it before a repair: ``NAME.cut-YYYYMMDDTHHMMSS`` (``-2``,
    ``-3``, ... when taken)."""
    base = path.with_name(f"{path.name}.cut-{time.strftime('%Y%m%dT%H%M%S')}")
    candidate, n = base, 1
    while candidate.exists():
        n += 1
        candidate = base.with_name(f"{base.name}-{n}")
    return candidate


def _fixed_name(path: Path) -> Path:
    return path.with_name(f"{path.stem}-fixed{path.suffix}")


def _not_a_journal(path: Path, start: bytes, problem: str) -> JournalError:
    if start.startswith(SQLITE_START):
        return JournalError(f"the study storage {path} is an SQLite database, not a journal file; pass it as "
                            f"--storage under a name ending in .db, or pass another --storage")
    return JournalError(f"the study storage {path} is not an Optuna journal file ({problem}); pass another "
                        f"--storage: a journal file, or a path where one is created")


class FlockLock(BaseJournalFileLock):
    """The journal's lock (module docstring): ``flock(LOCK_EX)`` on the journal file, reentrant within this
    process (a block of several appends holds it across them; threads wait for each other). Taking it first
    drops a cut-off end of the file (module docstring, *Recovery*)."""

    def __init__(self, path: str) -> None:
        self.path = Path(path)
        self._mutex = threading.RLock()
        self._depth = 0
        self._fd: int | None = None

    def acquire(self) -> bool:
        self._mutex.acquire()
        try:
            if self._depth == 0:
                fd = os.open(self.path, os.O_RDONLY)
                try:
                    fcntl.flock(fd, fcntl.LOCK_EX)
                    _drop_cut_end(self.path, fd)
                except BaseException:
                    os.close(fd)   # closing the descriptor releases its lock
                    raise
                self._fd = fd
            self._depth += 1
            return True
        except BaseException:
            self._mutex.release()
            raise

    def release(self) -> None:
        if self._depth == 0:
            raise RuntimeError(f"the journal lock of {self.path} is not held")
        self._depth -= 1
        if self._depth == 0 and self._fd is not None:
            os.close(self._fd)
            self._fd = None
        self._mutex.release()

    def __enter__(self) -> "FlockLock":
        self.acquire()
        return self

    def __exit__(self, *exc: Any) -> None:
        self.release()


class _Syncer:
    """The thread of this process that fsyncs a journal file after its appends (module docstring,
    *Durability*): one per file and process (:func:`_syncer_for`). Counts appends written and synced; a forked
    child starts its own thread on its first append (a fork copies no thread), and where no thread can run the
    append syncs the file itself."""

    #: seconds :meth:`wait` waits between two looks at whether its thread is still there
    LOOK_S = 1.0

    def __init__(self, path: str) -> None:
        self.path = path
        self._pid: int | None = None
        self._thread: threading.Thread | None = None

    def _start(self) -> None:
        """This process's state and thread (under :data:`_GUARD`); without a thread, appends sync inline."""
        self._cv = threading.Condition()
        self._written = self._synced = 0
        self._error: Exception | None = None
        thread = threading.Thread(target=self._run, name="fabgen-journal-sync", daemon=True)
        try:
            thread.start()
        except RuntimeError:   # no thread left to this process: every append syncs itself
            thread = None
        self._thread, self._pid = thread, os.getpid()

    def written(self) -> None:
        """One more append is in the file."""
        with _GUARD:
            if self._pid != os.getpid():
                self._start()
        with self._cv:
            self._written += 1
            self._cv.notify_all()
        if self._thread is None:
            self._sync_now()

    def _fsync(self) -> None:
        """fsync the file on a descriptor of its own (it flushes the file's data whoever wrote it); an error is
        kept for :meth:`wait`."""
        try:
            fd = os.open(self.path, os.O_RDONLY)
            try:
                os.fsync(fd)
            finally:
                os.close(fd)
        except Exception as e:   # noqa: BLE001 - reported by wait(), in the thread that asks
            with self._cv:
                self._error = self._error or e

    def _sync_now(self) -> None:
        with self._cv:
            target = self._written
        self._fsync()
        with self._cv:
            self._synced = max(self._synced, target)
            self._cv.notify_all()

    def _run(self) -> None:
        while True:
            with self._cv:
                while self._synced >= self._written:
                    self._cv.wait()
            self._sync_now()

    def wait(self) -> None:
        """Until every append of this process so far is on disk (synced here if the thread is gone); raises
        :class:`JournalError` when an fsync failed."""
        if self._pid != os.getpid():
            return   # nothing appended in this process
        with self._cv:
            while self._synced < self._written:
                if self._thread is None or not self._thread.is_alive():
                    break
                self._cv.wait(self.LOOK_S)
        if self._synced < self._written:
            self._sync_now()
        with self._cv:
            error, self._error = self._error, None
        if error is not None:
            reason = getattr(error, "strerror", None) or error
            raise JournalError(f"the study journal {self.path} could not be written to disk (fsync: {reason}); the "
                               "trials are in the file, but a crash of the machine may lose the last ones: check "
                               "the disk")


#: guards the start of a syncer's thread and the registry; a new one in a forked child (the parent's may be
#: held by a thread that the fork did not copy)
_GUARD = threading.Lock()
#: this process's syncers by the journal's resolved path (:func:`sync_all`)
_SYNCERS: dict[str, _Syncer] = {}


def _after_fork() -> None:
    global _GUARD
    _GUARD = threading.Lock()


os.register_at_fork(after_in_child=_after_fork)


def _syncer_for(path: str) -> _Syncer:
    """The syncer of the journal file ``path`` (one per file, whatever the number of storages on it)."""
    key = str(Path(path).resolve())
    with _GUARD:
        syncer = _SYNCERS.get(key)
        if syncer is None:
            syncer = _SYNCERS[key] = _Syncer(path)
        return syncer


def sync_all() -> None:
    """Until every journal append of this process is on disk (module docstring, *Durability*); run at exit.
    Every journal is waited for; the first failure is raised after."""
    first: JournalError | None = None
    for syncer in list(_SYNCERS.values()):
        try:
            syncer.wait()
        except JournalError as e:
            first = first or e
    if first is not None:
        raise first


atexit.register(sync_all)


class JournalFile(JournalFileBackend):
    """Optuna's journal file backend, its appends synced to disk out of the lock (module docstring,
    *Durability*): the records of an append are written in one buffered write under the lock, as Optuna's, and
    this process's syncer fsyncs them after the lock is released. ``lock``: the journal's :class:`FlockLock`."""

    def __init__(self, path: str, lock: "FlockLock") -> None:
        super().__init__(path, lock_obj=lock)
        self._syncer = _syncer_for(path)

    def append_logs(self, logs: list[dict[str, Any]]) -> None:
        text = "\n".join(json.dumps(log, separators=(",", ":")) for log in logs) + "\n"
        with self._lock:
            with open(self._file_path, "ab") as f:
                f.write(text.encode("utf-8"))
                f.flush()
            self._syncer.written()

    def sync(self) -> None:
        """Until this process's appends are on disk."""
        self._syncer.wait()


def _last_newline_end(fd: int, size: int) -> int:
    """The offset just after the last newline of the first ``size`` bytes (0 if none)."""
    end = size
    while end > 0:
        start = max(0, end - 65536)
        chunk = os.pread(fd, end - start, start)
        i = chunk.rfind(b"\n")
        if i >= 0:
            return start + i + 1
        end = start
    return 0


def _drop_cut_end(path: Path, fd: int) -> None:
    """With the lock held: drop bytes after the last newline that a crash leaves (a record's start, NUL
    bytes), keeping a copy of the original; a :class:`JournalError` for other bytes there."""
    size = os.fstat(fd).st_size
    if size == 0 or os.pread(fd, 1, size - 1) == b"\n":
        return
    cut = _last_newline_end(fd, size)
    tail = os.pread(fd, size - cut, cut)
    text = tail.rstrip(b"\x00")
    if text and not (text.startswith(RECORD_START) or RECORD_START.startswith(text)):
        if cut == 0:
            raise _not_a_journal(path, tail[:len(SQLITE_START)], "no line of it is a journal record")
        raise JournalError(f"the journal {path} is damaged: its last {len(tail)} bytes (from byte {cut}) are not "
                           f"a journal record; restore it from a backup, or keep the records before them "
                           f"(head -c {cut} {path} > {_fixed_name(path)}) and pass --storage {_fixed_name(path)}")
    backup = backup_path(path)
    shutil.copyfile(path, backup)
    with open(path, "r+b") as f:
        f.truncate(cut)
        f.flush()
        os.fsync(f.fileno())
    what = "NUL bytes" if not text else "a record cut off" + (" and NUL bytes" if len(text) < len(tail) else "")
    _log.warning("the journal %s ended in %d bytes after its last complete record (%s), as a crash or a full disk "
                 "leaves them; they are dropped, the original is kept as %s", path, len(tail), what, backup)


class _Checker:
    """Replays the journal's lines one by one (with Optuna's replay, as no writer) and finds the first that
    is not a record of it (module docstring, *Check*)."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self.replay = JournalStorageReplayResult(_CHECK_WORKER)
        self.lines = 0         # complete lines checked
        self.offset = 0        # bytes checked
        self.first = b""       # the file's first bytes
        self.once: dict[int, int] = {}   # hash of a record written once -> its line number

    def read(self, f: BinaryIO) -> None:
        """Check the complete lines after those already checked, up to the end of ``f``."""
        f.seek(self.offset)
        while True:
            line = f.readline()
            if not line.endswith(b"\n"):   # the end (an append in progress, or a cut-off end the lock drops)
                return
            if self.lines == 0:
                self.first = line[:len(SQLITE_START)]
            self.lines += 1
            problem = self._problem(line)
            if problem is not None:
                raise self._error(problem, line)
            self.offset += len(line)

    def _problem(self, line: bytes) -> str | None:
        try:
            record = json.loads(line)
        except ValueError:   # not JSON, not UTF-8
            return "is not JSON"
        if not isinstance(record, dict) or not isinstance(record.get("op_code"), int) \
                or not isinstance(record.get("worker_id"), str):
            return "is JSON but not a journal record (an object with an op_code and a worker_id)"
        try:
            op = JournalOperation(record["op_code"])
        except ValueError:
            return f"has the unknown op code {record['op_code']}"
        if op in STUDY_OPS and not self._known(record.get("study_id"), self.replay._next_study_id):
            return f"is a record of study id {record.get('study_id')!r}, which no earlier line creates"
        if op in TRIAL_OPS and not self._known(record.get("trial_id"), len(self.replay._trials)):
            return f"is a record of trial id {record.get('trial_id')!r}, which no earlier line creates"
        if op == JournalOperation.CREATE_TRIAL or (op == JournalOperation.SET_TRIAL_STATE_VALUES and (
                record.get("datetime_start") or record.get("datetime_complete"))):
            first = self.once.setdefault(hash(line), self.lines)
            if first != self.lines:
                return f"repeats line {first} exactly (a record that is written once, copied)"
        try:
            self.replay.apply_logs([record])
        except Exception as e:   # a field missing or of the wrong kind
            return f"is not a record Optuna can replay ({type(e).__name__}: {e})"
        return None

    @staticmethod
    def _known(index: Any, count: int) -> bool:
        return isinstance(index, int) and 0 <= index < count

    def _error(self, problem: str, line: bytes) -> JournalError:
        n, path = self.lines, self.path
        if n == 1 and not line.startswith(RECORD_START):
            return _not_a_journal(path, self.first, f"its first line {problem}")
        if problem.startswith("repeats"):
            fix = f"remove that line (sed -i '{n}d' {path}) after keeping a copy of the file"
        else:
            fixed = _fixed_name(path)
            fix = (f"restore it from a backup, or keep the {n - 1} records before that line "
                   f"(head -n {n - 1} {path} > {fixed}) and pass --storage {fixed}")
        return JournalError(f"the journal {path} is damaged: line {n} {problem}; {fix}")


def check_journal(path: Path, lock: FlockLock) -> None:
    """Check the journal file ``path`` (module docstring): its lines up to the end, most of them without the
    lock (the others' appends go on), then, with ``lock`` taken (which drops a cut-off end), the lines
    appended meanwhile. Raises :class:`JournalError` for a damaged journal or a file that is not one."""
    checker = _Checker(path)
    with open(path, "rb") as f:
        checker.read(f)
        with lock:
            checker.read(f)
