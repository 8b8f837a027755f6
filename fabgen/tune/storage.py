"""The study storages: SQLite files, Optuna journal files with fabgen's heartbeats, and Optuna RDB URLs
(PostgreSQL), opened with the settings workers on one study need; every use of Optuna's private APIs is here.

Storage: a path ending in ``.journal`` or ``.log`` is Optuna's journal file with fabgen's heartbeats, lock and
check (:class:`FabgenJournalStorage`, :mod:`fabgen.tune.journal`), any other path an SQLite file (both created
on first use, so rerunning the same command resumes the study); anything with ``://`` is an Optuna RDB URL
(e.g. PostgreSQL, for workers on many machines). SQLite runs in WAL mode with a 30 s lock timeout, and once a storage is open every
transaction that may write begins with ``BEGIN IMMEDIATE``: a read followed by a write (claiming a waiting
trial) is atomic between processes, as ``SELECT ... FOR UPDATE`` makes it on a server database; a read-only
transaction begins deferred (:data:`READ_METHODS`), and a trial's sampled parameters are written in one
transaction (:meth:`FabgenStorage.batched_writes`). Several processes may open a new storage and a new
study at once: setting up the file, the schema or the study retries on the errors of a concurrent
creation, only the process that created the study enqueues the manual trial, and the others wait until
that is done.

Optuna's private APIs this module uses (:mod:`fabgen.tune.journal` names those of the journal's check and lock),
behind :func:`check_optuna`: the heartbeat base class of storages
(``optuna.storages._heartbeat.BaseHeartbeat``, for the journal's heartbeats), the RDB storage's session helper
and parameter writer without commit (``optuna.storages._rdb.storage._create_scoped_session``,
``RDBStorage._set_trial_param_without_commit``, for batched parameters; without them parameters are written one
at a time), and the storage methods :data:`READ_METHODS` names. An Optuna outside :data:`OPTUNA_VERSIONS` is
refused with the versions to install.
"""

from __future__ import annotations

import functools
import importlib.util
import logging
import math
import sqlite3
import sys
import threading
import time
import warnings
import weakref
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable, Iterator, TypeVar

import optuna
from optuna.exceptions import StorageInternalError
from optuna.storages import JournalStorage, RDBStorage, RetryHeartbeatStaleTrialCallback
from optuna.storages.journal._storage import JournalOperation
from optuna.trial import FrozenTrial, TrialState

from fabgen.tune.journal import FlockLock, JournalError, JournalFile, check_journal
from fabgen.tune.processes import known_dead, process_identity

if TYPE_CHECKING:
    import sqlalchemy

#: The Optuna major versions fabgen's storages support (their private APIs above; 5 for the trials' constraints,
#: ``Trial.set_constraint``), [first, last]; the project's dependency (pyproject.toml) allows the same
OPTUNA_VERSIONS = (5, 5)


class StudyError(RuntimeError):
    """A study that cannot be opened, resumed or run as asked (the message names the fix)."""


def check_optuna(version: str | None = None) -> None:
    """Raise :class:`StudyError` unless ``version`` [the installed Optuna's] is an Optuna of
    :data:`OPTUNA_VERSIONS` that has the private heartbeat class the journal's heartbeats subclass; the message
    names the versions to install."""
    version = optuna.__version__ if version is None else version
    first, last = OPTUNA_VERSIONS
    try:
        major = int(version.split(".")[0])
    except ValueError:
        major = -1
    if not first <= major <= last or _BaseHeartbeat is None:
        raise StudyError(f"fabgen's study storages use Optuna internals of Optuna {first}.x to {last}.x; this is "
                         f"Optuna {version}: install one of those (pip install 'optuna>={first},<{last + 1}')")


try:   # Optuna's heartbeat base class: the journal storage's heartbeats implement it
    from optuna.storages._heartbeat import BaseHeartbeat as _BaseHeartbeat
except ImportError:   # pragma: no cover - other Optuna versions (check_optuna refuses them)
    _BaseHeartbeat = None

#: Default seconds between two heartbeats of a running trial (``fabgen tune --heartbeat``).
HEARTBEAT_INTERVAL_S = 10
#: Default grace period: a trial silent for this many heartbeat intervals belongs to a dead worker.
GRACE_INTERVALS = 3
#: A trial whose worker died is retried at most this many times.
MAX_RETRY = 2
#: SQLite lock timeout [s] for concurrent workers.
SQLITE_TIMEOUT_S = 30
#: Attempts at opening a storage or a study that another process is creating at the same time.
OPEN_ATTEMPTS = 8

_T = TypeVar("_T")


#: PostgreSQL drivers for a ``postgresql://`` URL that names none, in order of preference: (module, dialect).
POSTGRES_DRIVERS = (("psycopg2", "psycopg2"), ("psycopg", "psycopg"))


#: A storage path with one of these suffixes is a journal file (:class:`FabgenJournalStorage`), any other path an
#: SQLite file.
JOURNAL_SUFFIXES = (".journal", ".log")
#: The scheme of :func:`storage_url` for a journal file (fabgen's own; Optuna knows no URL for one).
JOURNAL_SCHEME = "journal"


def is_journal(storage: str | Path) -> bool:
    """Whether ``storage`` (a path or a URL) names an Optuna journal file."""
    s = str(storage)
    return s.startswith(f"{JOURNAL_SCHEME}://") or ("://" not in s and s.endswith(JOURNAL_SUFFIXES))


def dashboard_argument(storage: str | Path) -> str:
    """What ``optuna-dashboard`` takes to open ``storage``: the URL, or a journal file's path."""
    url = storage_url(storage)
    return url.split("://", 1)[1] if url.startswith(f"{JOURNAL_SCHEME}://") else url


def storage_url(storage: str | Path) -> str:
    """An RDB URL from a URL or an SQLite file path (made absolute), ``journal:///ABSOLUTE/PATH`` for a journal
    file (:data:`JOURNAL_SUFFIXES`). A ``postgresql://`` URL without a driver gets the first installed one of
    :data:`POSTGRES_DRIVERS` (SQLAlchemy 2.1 would take psycopg 3 only, 2.0 psycopg2 only), so the same URL
    works with either driver."""
    s = str(storage)
    if "://" not in s:
        path = Path(s).expanduser().resolve()
        return f"{JOURNAL_SCHEME}://{path}" if is_journal(s) else f"sqlite:///{path}"
    scheme, rest = s.split("://", 1)
    if scheme != "postgresql":
        return s
    for module, dialect in POSTGRES_DRIVERS:
        if importlib.util.find_spec(module) is not None:
            return f"postgresql+{dialect}://{rest}"
    raise StudyError(f"the study storage {s!r} needs a PostgreSQL driver and none is installed; install one "
                     f"(pip install psycopg2-binary, or 'psycopg[binary]')")


#: Engines of SQLite storages whose transactions begin with BEGIN IMMEDIATE (added once the storage is open).
_IMMEDIATE_ENGINES: "weakref.WeakSet[sqlalchemy.engine.Engine]" = weakref.WeakSet()
#: The methods of Optuna's RDBStorage that only read (those :class:`_CachedStorage` and fabgen call); nothing
#: they call writes.
READ_METHODS = ("get_study_id_from_name", "get_study_name_from_id", "get_study_directions", "get_study_user_attrs",
                "get_study_system_attrs", "get_trial_user_attrs", "get_trial_system_attrs", "get_all_studies",
                "get_trial_param", "get_trial_id_from_study_id_trial_number", "get_trial", "get_all_trials",
                "_get_trials", "get_best_trial", "_get_best_trial_id", "_get_stale_trial_ids")
#: per thread: how many read methods of a storage are running (their transactions begin deferred)
_reading = threading.local()


def _begin_immediate(conn: "sqlalchemy.engine.Connection") -> None:
    """Begin every transaction of an opened SQLite study storage that may write with the write lock (other
    engines are left alone): sqlite3 would otherwise begin a transaction only at its first write, after the
    reads it depends on. A transaction of a read method (:data:`READ_METHODS`) begins deferred: in WAL mode it
    reads a consistent snapshot without the lock, so workers that read do not wait for each other (docs/tuning.md,
    *Faster trials*, has what that saves two workers on one study). Optuna's storage set-up nests connections,
    so it runs before the switch, in sqlite3's own mode."""
    if conn.engine in _IMMEDIATE_ENGINES:
        conn.connection.dbapi_connection.isolation_level = None  # sqlite3 emits no BEGIN of its own
        conn.exec_driver_sql("BEGIN" if getattr(_reading, "depth", 0) else "BEGIN IMMEDIATE")


def _listen_for_sqlite() -> None:
    """Register :func:`_begin_immediate` with SQLAlchemy's engines, once, when the first RDB storage opens (a
    journal study never imports SQLAlchemy: docs/tuning.md, *The whole command*)."""
    import sqlalchemy

    if not sqlalchemy.event.contains(sqlalchemy.engine.Engine, "begin", _begin_immediate):
        sqlalchemy.event.listen(sqlalchemy.engine.Engine, "begin", _begin_immediate)


def database_errors() -> tuple[type[BaseException], ...]:
    """The exceptions of a failed storage operation: Optuna's, and SQLAlchemy's once an RDB storage has loaded
    it (none of its errors can arise before)."""
    if "sqlalchemy" not in sys.modules:
        return (StorageInternalError,)
    import sqlalchemy.exc

    return (sqlalchemy.exc.SQLAlchemyError, StorageInternalError)


def _read_only(method: Callable[..., _T]) -> Callable[..., _T]:
    """``method`` (a read method of a storage) marked as reading while it runs (:func:`_begin_immediate`)."""
    @functools.wraps(method)
    def read(*args: Any, **kwargs: Any) -> _T:
        _reading.depth = getattr(_reading, "depth", 0) + 1
        try:
            return method(*args, **kwargs)
        finally:
            _reading.depth -= 1

    return read


def _sqlite_connection(path: str) -> sqlite3.Connection:
    """A connection with the lock timeout and ``synchronous=NORMAL``: in WAL mode a commit then skips its
    fsync (checkpoints still sync), which halves the storage's cost per trial; a committed trial survives a
    crash or Ctrl-C of the process, only not a power loss of the machine."""
    con = sqlite3.connect(path, timeout=SQLITE_TIMEOUT_S, check_same_thread=False)
    con.execute("PRAGMA synchronous=NORMAL")
    return con


def _use_wal(path: str) -> None:
    """Switch an SQLite file to write-ahead logging (persistent in the file): concurrent readers do not block
    the writer and a trial's many small commits cost about half as much. Needs a local file system."""
    con = sqlite3.connect(path, timeout=SQLITE_TIMEOUT_S)
    try:
        con.execute("PRAGMA journal_mode=WAL")
    finally:
        con.close()


def _sqlite_error(path: Path, e: BaseException) -> StudyError:
    """A clear error for an SQLite file that cannot be opened or written."""
    text = str(e)
    if "not a database" in text:
        fix = "it is not an SQLite file; pass another --storage: a study file, or a path where one is created"
    else:
        fix = "the file and its folder must be writable; fix their permissions or pass another --storage"
    return StudyError(f"cannot use the study storage {path}: {text}; {fix}")


def _check_storage_file(path: Path, example: str) -> None:
    """A clear error for a storage file path that is a folder or whose folder does not exist (``example``: a
    file name to suggest in the folder)."""
    if path.is_dir():
        raise StudyError(f"the study storage {path} is a folder; pass another --storage, a file path "
                         f"(e.g. {path / example})")
    if not path.parent.is_dir():
        raise StudyError(f"the folder {path.parent} of the study storage does not exist or is not a folder; "
                         f"create it or pass another --storage")


def _check_sqlite_file(path: Path) -> None:
    """Fail with a clear error unless ``path`` is (or can become) a writable SQLite file; switch it to WAL."""
    _check_storage_file(path, "studies.db")
    try:
        retry_concurrent(lambda: _use_wal(str(path)))
    except (sqlite3.Error, OSError) as e:
        raise _sqlite_error(path, e) from None


def _chain(e: BaseException) -> Iterator[BaseException]:
    """``e`` and the exceptions it was raised from or while handling (each once)."""
    seen: set[int] = set()
    while e is not None and id(e) not in seen:
        seen.add(id(e))
        yield e
        e = e.__cause__ or e.__context__


def server_lost(storage: Storage | None, e: BaseException) -> bool:
    """Whether ``e`` says that the database server of ``storage`` (PostgreSQL, MySQL: not an SQLite file, not a
    journal) went away or cannot be reached: a connection the driver found closed, refused or reset (SQLAlchemy's
    ``OperationalError`` or ``InterfaceError``, or an error it marks ``connection_invalidated``), wherever it
    appears in ``e``'s chain (Optuna wraps a failed commit in ``StorageInternalError``)."""
    if not isinstance(storage, RDBStorage) or storage.url.startswith("sqlite"):
        return False
    import sqlalchemy.exc

    return any(isinstance(err, (sqlalchemy.exc.OperationalError, sqlalchemy.exc.InterfaceError))
               or getattr(err, "connection_invalidated", False) for err in _chain(e))


class _NoFallbackNotes(logging.Filter):
    """Drops Optuna's multi-line note that a failed query falls back to a slower one: when the server went away
    the fallback fails too, and :func:`server_lost_error` says what happened in one line."""

    def filter(self, record: logging.LogRecord) -> bool:
        return not str(record.msg).startswith("Caught an error from sqlalchemy")


logging.getLogger("optuna.storages._rdb.storage").addFilter(_NoFallbackNotes())


def server_lost_error(url: str, e: BaseException) -> StudyError:
    """The one-line error of a database server that went away mid-run (:func:`server_lost`): where it was, what
    the driver said, and that a rerun resumes (the trial that was running is retried: its heartbeat stops)."""
    import sqlalchemy.engine
    import sqlalchemy.exc

    where = sqlalchemy.engine.make_url(url)
    driver = next((err for err in _chain(e) if isinstance(err, sqlalchemy.exc.DBAPIError)), e)
    said = str(getattr(driver, "orig", driver)).strip().splitlines()
    return StudyError(f"the database server at {where.host or 'localhost'}:{where.port or 'its default port'} went "
                      f"away ({said[0] if said else type(driver).__name__}); the finished trials are kept and the "
                      f"trial that was running is retried: rerun the same command once the server is back")


def _concurrent_creation(e: BaseException) -> bool:
    """Whether ``e`` (or its cause) is what a process gets when another one creates the same file, schema or
    study at the same time."""
    integrity = sys.modules["sqlalchemy.exc"].IntegrityError if "sqlalchemy.exc" in sys.modules else ()
    for err in (e, e.__cause__):
        text = str(err).lower()
        if isinstance(err, integrity) or any(
                s in text for s in ("already exists", "unique constraint", "duplicate", "database is locked")):
            return True
    return False


def retry_concurrent(fn: Callable[[], _T]) -> _T:
    """``fn()``, tried up to OPEN_ATTEMPTS times with a doubling pause while it fails as a concurrent creation
    would (sqlite3 reports some lock conflicts at once instead of waiting for the lock timeout)."""
    for attempt in range(OPEN_ATTEMPTS - 1):
        try:
            return fn()
        except Exception as e:
            if not _concurrent_creation(e):
                raise
        time.sleep(0.05 * 2 ** attempt)
    return fn()


class _Retry(RetryHeartbeatStaleTrialCallback):
    """Optuna's retry of a trial whose worker died, minus that worker's ``user_attrs["worker"]``: the copy
    has no worker until one takes it (see :func:`_fail_orphans`)."""

    def __call__(self, study: optuna.Study, trial: FrozenTrial) -> None:
        trial.user_attrs = {k: v for k, v in trial.user_attrs.items() if k != "worker"}
        trial.system_attrs = {k: v for k, v in trial.system_attrs.items() if k not in WORKER_ATTRS}
        super().__call__(study, trial)


#: per thread: the writes a ``batched_writes`` block (of either storage) has not made yet
_pending = threading.local()


@contextmanager
def _thread_batch(storage: Any, batchable: bool, flush: Callable[[list], None]) -> Iterator[None]:
    """A block in which ``storage``'s writes of this thread are kept in ``_pending.batch`` (the storage's write
    methods look there) and given to ``flush`` at its end, also when it ends by an exception; a nested block, or
    a storage that cannot batch, writes as it goes."""
    if not batchable or getattr(_pending, "batch", None) is not None:
        yield
        return
    _pending.batch = (storage, [])
    try:
        yield
    finally:
        items = _pending.batch[1]
        _pending.batch = None
        if items:
            flush(items)


try:   # Optuna's internal transaction helper; without it parameters are written one at a time
    from optuna.storages._rdb.storage import _create_scoped_session as _scoped_session
except ImportError:   # pragma: no cover - other Optuna versions
    _scoped_session = None


class FabgenStorage(RDBStorage):
    """Optuna's RDB storage, whose trial parameters can be written in one transaction.

    A sampled parameter is one ``set_trial_param`` call, one transaction each (18 for Table 1; docs/tuning.md
    has their cost on SQLite); inside :meth:`batched_writes` the calls of this thread are collected and
    written together when the block ends, with the same checks (the trial is still running, each distribution is
    compatible with the study's). Other workers see the parameters when the block ends instead of one by one;
    a sampler sees a running trial's parameters only to assume it its constant liar's value anyway. Storages of
    Optuna versions without the internal calls this needs (``_set_trial_param_without_commit``) write each
    parameter at once, as before.
    """

    _batchable = (hasattr(RDBStorage, "_set_trial_param_without_commit") and hasattr(RDBStorage, "_set_trial_param")
                  and _scoped_session is not None)

    def _set_trial_param(self, trial_id: int, param_name: str, param_value_internal: float,
                         distribution: Any, previous_distribution: Any) -> None:
        batch = getattr(_pending, "batch", None)
        if batch is None or batch[0] is not self:
            super()._set_trial_param(trial_id, param_name, param_value_internal, distribution, previous_distribution)
            return
        batch[1].append((trial_id, param_name, param_value_internal, distribution, previous_distribution))

    def batched_writes(self) -> Any:
        """A block whose ``set_trial_param`` calls (in this thread) are written in one transaction at its end,
        also when it ends by an exception."""
        def flush(calls: list[tuple]) -> None:
            with _scoped_session(self.scoped_session, True) as session:
                for call in calls:
                    self._set_trial_param_without_commit(session, *call)

        return _thread_batch(self, self._batchable, flush)

    @contextmanager
    def exclusive(self) -> Iterator[None]:
        """A plain block: an RDB storage has no lock across transactions (:meth:`FabgenJournalStorage.exclusive`
        has one); where that matters, only the process that created the study writes."""
        yield


#: The system attribute of a journal study's running trial that holds its last heartbeat (Unix time [s]).
HEARTBEAT_ATTR = "fabgen:heartbeat"
#: The system attribute of a journal study's running trial that holds its worker's process identity
#: (:func:`fabgen.tune.processes.process_identity`), recorded with its first heartbeat.
PROCESS_ATTR = "fabgen:process"
#: The system attributes of a running trial's worker, which a retry of the trial does not inherit.
WORKER_ATTRS = (HEARTBEAT_ATTR, PROCESS_ATTR)

_log = logging.getLogger("fabgen.tune")
#: Journal files whose left-behind lock file of Optuna's own lock this process has warned about.
_noted_lock_files: set[Path] = set()


class FabgenJournalStorage(JournalStorage, _BaseHeartbeat or object):
    """Optuna's journal storage on a file, with the heartbeats Optuna implements for RDB storages only, and
    the journal's check and lock (:mod:`fabgen.tune.journal`).

    The journal is one append-only log of operations, read back into memory by every process; a file lock
    (``flock``, released by the kernel when its holder dies) orders the appends, so several processes on one
    machine (a local file system) share a study safely, and a waiting trial goes to the first process whose
    claim is in the log. The file is checked (and a record cut off by a crash dropped) before this storage
    reads it.

    A heartbeat is the system attribute :data:`HEARTBEAT_ATTR` of the running trial, set to the machine's
    clock (``time.time()``) every ``heartbeat`` seconds; the first one also records the worker's process
    (:data:`PROCESS_ATTR`). A RUNNING trial is stale, and is failed and retried as on an RDB storage
    (:func:`optuna.storages.fail_stale_trials`, the retry callback), when its worker is known to be dead
    (:func:`fabgen.tune.processes.known_dead`: exact on the machine it ran on), whatever its heartbeat; a trial
    of a live worker never is, however late its heartbeat (a busy lock delays heartbeats, it kills no one).
    Only where the worker cannot be told (another machine, no ``/proc``, none recorded) does a last heartbeat
    older than ``grace_period`` seconds make the trial stale; a wait for the lock lasts as long as the others'
    appends in the queue (each a write; the fsync follows out of the lock), far below a grace period of several
    heartbeat intervals.
    A heartbeat is a log entry, so the
    file grows by one line per trial every interval.
    """

    #: whether :meth:`batched_writes` batches (a test compares with one append per write)
    _batchable = True

    def __init__(self, path: str, heartbeat: int, grace_period: int,
                 callback: Callable[[optuna.Study, FrozenTrial], None]) -> None:
        self._lock = FlockLock(path)
        if not Path(path).exists():
            open(path, "ab").close()
        check_journal(Path(path), self._lock)
        super().__init__(JournalFile(path, self._lock))
        self._thread_lock = threading.RLock()   # reentrant: exclusive() holds it around storage calls
        self.heartbeat_interval, self.grace_period, self.callback = heartbeat, grace_period, callback

    @contextmanager
    def exclusive(self) -> Iterator[None]:
        """A block in which no other thread or process writes to the journal, so a read and the writes it
        decides are one step (the manual trial is enqueued only into a study without trials)."""
        with self._thread_lock, self._lock:
            yield

    def record_heartbeat(self, trial_id: int) -> None:
        """The trial's heartbeat (its first one with this process's identity); none for a trial that has
        finished meanwhile."""
        with self.exclusive():
            trial = self.get_trial(trial_id)
            if trial.state.is_finished():
                return
            identity = process_identity()
            if PROCESS_ATTR not in trial.system_attrs and identity is not None:
                self.set_trial_system_attr(trial_id, PROCESS_ATTR, identity)
            self.set_trial_system_attr(trial_id, HEARTBEAT_ATTR, time.time())

    def _get_stale_trial_ids(self, study_id: int) -> list[int]:
        limit = time.time() - self.grace_period
        stale = []
        for t in self.get_all_trials(study_id, deepcopy=False, states=(TrialState.RUNNING,)):
            identity = t.system_attrs.get(PROCESS_ATTR)
            dead = known_dead(identity) if isinstance(identity, str) else None
            if dead or (dead is None and t.system_attrs.get(HEARTBEAT_ATTR, math.inf) < limit):
                stale.append(t._trial_id)
        return stale

    def get_heartbeat_interval(self) -> int | None:
        return self.heartbeat_interval

    def get_heartbeat_stale_trial_callback(self) -> Callable[[optuna.Study, FrozenTrial], None] | None:
        return self.callback

    def batched_writes(self) -> Any:
        """A block whose ``set_trial_param``, ``set_trial_user_attr`` and ``set_trial_system_attr`` calls (in this
        thread) are appended to the journal as one write (one ``fsync`` instead of one each) at its end, also when
        it ends by an exception. The trial knows its parameters meanwhile (Optuna's ``Trial`` caches them, and
        its constraints); a read of the storage inside the block does not see them yet (fabgen's blocks read
        nothing they write). The journal's replay checks them as it would one by one; the first it refuses
        raises at the block's end, after the rest was replayed (:meth:`_drain`)."""
        def flush(logs: list[dict[str, Any]]) -> None:
            with self._thread_lock:
                self._backend.append_logs(logs)
                self._drain()

        return _thread_batch(self, self._batchable, flush)

    def _drain(self) -> None:
        """Replay the journal to its end. The replay stops at the first record of this worker it refuses (one
        past it is read); the rest of a batch is replayed on here, so that only the first refusal raises, now,
        as one write of its own would, and none is left for a later read."""
        refused: Exception | None = None
        while True:
            read = self._replay_result.log_number_read
            try:
                self._sync_with_backend()
                break
            except Exception as e:
                if self._replay_result.log_number_read == read:   # not a refusal (nothing was read): as it is
                    raise
                refused = refused or e   # each refusal consumes its record: this ends
        if refused is not None:
            raise refused

    def _batched(self, op: JournalOperation, fields: dict[str, Any]) -> bool:
        """Keep the log record JournalStorage writes for ``op`` for the block's one write; False outside one."""
        batch = getattr(_pending, "batch", None)
        if batch is None or batch[0] is not self:
            return False
        batch[1].append({"op_code": op, "worker_id": self._replay_result.worker_id, **fields})
        return True

    def set_trial_param(self, trial_id: int, param_name: str, param_value_internal: float,
                        distribution: optuna.distributions.BaseDistribution) -> None:
        if not self._batched(JournalOperation.SET_TRIAL_PARAM, {
                "trial_id": trial_id, "param_name": param_name, "param_value_internal": param_value_internal,
                "distribution": optuna.distributions.distribution_to_json(distribution)}):
            super().set_trial_param(trial_id, param_name, param_value_internal, distribution)

    def set_trial_user_attr(self, trial_id: int, key: str, value: Any) -> None:
        if not self._batched(JournalOperation.SET_TRIAL_USER_ATTR, {"trial_id": trial_id, "user_attr": {key: value}}):
            super().set_trial_user_attr(trial_id, key, value)

    def set_trial_system_attr(self, trial_id: int, key: str, value: Any) -> None:
        if not self._batched(JournalOperation.SET_TRIAL_SYSTEM_ATTR,
                             {"trial_id": trial_id, "system_attr": {key: value}}):
            super().set_trial_system_attr(trial_id, key, value)


#: The storages fabgen opens (:func:`open_storage`).
Storage = FabgenStorage | FabgenJournalStorage


def _open_journal(path: Path, heartbeat: int, grace: int) -> FabgenJournalStorage:
    """The journal file ``path`` (created on first use, checked, a cut-off last record dropped); a clear error
    for a folder, a missing folder, a file that cannot be written, a damaged journal or a file that is not
    one. A lock file that Optuna's own journal lock left next to it is ignored (fabgen does not use one), with
    a warning once per process."""
    _check_storage_file(path, "studies.journal")
    left = Path(f"{path}.lock")
    if (left.exists() or left.is_symlink()) and path not in _noted_lock_files:
        _noted_lock_files.add(path)
        _log.warning("%s is a lock file of Optuna's own journal lock, left behind; fabgen locks the journal "
                     "itself and ignores it (delete it once no other program writes to %s)", left, path)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
            return FabgenJournalStorage(str(path), heartbeat, grace, _Retry(max_retry=MAX_RETRY))
    except JournalError as e:
        raise StudyError(str(e)) from None
    except OSError as e:
        raise StudyError(f"cannot use the study storage {path}: {e.strerror or e}; the file and its folder must "
                         f"be writable; fix their permissions or pass another --storage") from None


def open_storage(url: str, heartbeat: int = HEARTBEAT_INTERVAL_S, grace_period: int | None = None) -> Storage:
    """The storage at ``url``: an RDB storage (:class:`FabgenStorage`, with the SQLite settings above) or a
    journal file (``journal://PATH``, :class:`FabgenJournalStorage`), with heartbeats every ``heartbeat``
    seconds and retries of trials silent for ``grace_period`` seconds (default ``GRACE_INTERVALS *
    heartbeat``); :func:`check_optuna` first."""
    check_optuna()
    if url.startswith(f"{JOURNAL_SCHEME}://"):
        return _open_journal(Path(url.split("://", 1)[1]), heartbeat,
                             GRACE_INTERVALS * heartbeat if grace_period is None else grace_period)
    engine_kwargs: dict[str, Any] = {}
    sqlite_path: Path | None = None
    if url.startswith("sqlite"):
        path = url.split(":///", 1)[-1]
        if path and path != ":memory:":
            sqlite_path = Path(path)
            _check_sqlite_file(sqlite_path)
            engine_kwargs["creator"] = functools.partial(_sqlite_connection, path)
        else:
            engine_kwargs["connect_args"] = {"timeout": SQLITE_TIMEOUT_S}
    elif url.startswith("postgresql"):
        # whatever the server's default_transaction_isolation: claiming a trial relies on SELECT ... FOR UPDATE
        # re-reading the row another worker just changed, where REPEATABLE READ or SERIALIZABLE would abort
        engine_kwargs["isolation_level"] = "READ COMMITTED"
    grace = GRACE_INTERVALS * heartbeat if grace_period is None else grace_period
    _listen_for_sqlite()

    def create() -> RDBStorage:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
            return FabgenStorage(url, engine_kwargs=engine_kwargs, heartbeat_interval=heartbeat, grace_period=grace,
                              heartbeat_stale_trial_callback=_Retry(max_retry=MAX_RETRY))

    try:
        storage = retry_concurrent(create)
    except Exception as e:  # sqlalchemy / driver errors: bad URL, missing driver, unreachable server, ...
        if sqlite_path is not None:
            raise _sqlite_error(sqlite_path, e) from None
        raise StudyError(f"cannot open the study storage {url!r}: {e}; pass an SQLite file path or a valid "
                         f"Optuna RDB URL (e.g. postgresql://user:pass@host/db)") from None
    if sqlite_path is not None:
        _IMMEDIATE_ENGINES.add(storage.engine)
        for name in READ_METHODS:
            setattr(storage, name, _read_only(getattr(storage, name)))
    return storage
