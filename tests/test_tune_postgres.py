"""Distributed tuning on a real PostgreSQL server: three ``fabgen tune`` processes (as on three machines) share one
study, one is killed with SIGKILL in the middle of a trial, and the study is checked afterwards with Optuna.

The fixture starts its own server from the PostgreSQL binaries (Debian's ``postgresql`` package, which
``.ci/run`` installs when missing) in a temporary folder, on a free port, and removes it at the end."""

from __future__ import annotations

import glob
import os
import shutil
import signal
import socket
import subprocess
import tempfile
import time
from pathlib import Path
from typing import Iterator

import pytest
from optuna.storages import RetryHeartbeatStaleTrialCallback
import optuna
from optuna.trial import TrialState

import _build
from fabgen.tune.storage import storage_url
from test_tune_processes import (STUDY, _assert_numbers_unique, _assert_retried, _descendants, _finish, _kill_in_a_trial,
                                 _start, _states, _trials)


def _has_study(url: str) -> bool:
    """Whether the storage at ``url`` holds the study yet (its creator may still be starting)."""
    try:
        return STUDY in optuna.get_all_study_names(storage_url(url))
    except Exception:   # no tables yet
        return False

pytestmark = pytest.mark.filterwarnings("ignore::optuna.exceptions.ExperimentalWarning")  # retried_trial_number

#: The server refuses to run as root; as root it runs as this system user (Debian's package creates it).
SERVER_USER = "postgres"


def _server_bin() -> Path | None:
    """The bin folder of the newest installed PostgreSQL server (Debian's layout), or None."""
    found = sorted(glob.glob("/usr/lib/postgresql/*/bin/initdb"), key=lambda p: int(Path(p).parts[-3]))
    return Path(found[-1]).parent if found else None


def _free_port() -> int:
    """A TCP port on 127.0.0.1 that nothing listens on now."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class _Server:
    """A PostgreSQL server of its own (a data folder in a temporary folder, a free port, the database ``fabgen``),
    which a test may stop and start again."""

    def __init__(self, bin_dir: Path) -> None:
        self.bin_dir, self.port = bin_dir, _free_port()
        self.as_user: list[str] = []
        if os.geteuid() == 0:
            assert shutil.which("runuser"), "runuser(1) is needed to start PostgreSQL as a non-root user"
            self.as_user = ["runuser", "-u", SERVER_USER, "--"]
        self.folder = Path(tempfile.mkdtemp(prefix="fabgen-pg-"))  # not under pytest's tmp_path: root-only folders
        self.data = self.folder / "data"
        if self.as_user:
            shutil.chown(self.folder, user=SERVER_USER)
        self.pg_ctl = [*self.as_user, str(bin_dir / "pg_ctl"), "-D", str(self.data)]
        self.url = f"postgresql://fab@127.0.0.1:{self.port}/fabgen"

    def create(self) -> None:
        subprocess.run([*self.as_user, str(self.bin_dir / "initdb"), "-D", str(self.data), "-A", "trust", "-U", "fab"],
                       check=True, capture_output=True)
        self.start()
        subprocess.run([str(self.bin_dir / "createdb"), "-h", "127.0.0.1", "-p", str(self.port), "-U", "fab", "fabgen"],
                       check=True, capture_output=True, timeout=30)

    def start(self) -> None:
        # the strictest default isolation a server may have: fabgen's connections ask for READ COMMITTED
        options = (f"-p {self.port} -k {self.folder} -c listen_addresses=127.0.0.1 "
                   f"-c default_transaction_isolation=serializable")
        subprocess.run([*self.pg_ctl, "-l", str(self.folder / "server.log"), "-w", "-o", options, "start"],
                       check=True, capture_output=True, timeout=60)

    def stop(self) -> None:
        """Stop at once, as a crash or a lost network would: open connections are cut."""
        subprocess.run([*self.pg_ctl, "-m", "immediate", "-w", "stop"], capture_output=True, timeout=60)

    def remove(self) -> None:
        if (self.data / "postmaster.pid").exists():
            self.stop()
        shutil.rmtree(self.folder, ignore_errors=True)


def _server() -> Iterator[_Server]:
    bin_dir = _server_bin()
    if bin_dir is None:
        pytest.skip("needs the PostgreSQL server binaries (/usr/lib/postgresql/*/bin/initdb); .ci/run installs "
                    "Debian's postgresql package, so in CI this test runs")
    server = _Server(bin_dir)
    try:
        server.create()
        yield server
    finally:
        server.remove()


@pytest.fixture(scope="module")
def postgres_url() -> Iterator[str]:
    """The URL of a database on a PostgreSQL server started for this module (stopped and removed afterwards)."""
    for server in _server():
        yield server.url


@pytest.fixture
def own_server() -> Iterator[_Server]:
    """A PostgreSQL server for one test, which it may stop and start."""
    yield from _server()


def test_a_postgresql_url_without_a_driver_gets_an_installed_one():
    assert storage_url("postgresql://fab@host:5432/db") == "postgresql+psycopg2://fab@host:5432/db"  # the test extra
    assert storage_url("postgresql+psycopg://fab@host/db") == "postgresql+psycopg://fab@host/db"  # named: kept
    assert storage_url("mysql://fab@host/db") == "mysql://fab@host/db"


def test_three_workers_on_postgresql_with_one_killed_complete_exactly(postgres_url, tmp_path):
    """Heartbeats every 2 s (a grace of 6 s): at 1 s, three workers beside the suite's other process on 2 cores
    once left a live worker silent for the 3 s grace, and its trial was retried as a lost one too."""
    planner, n = str(_build.build("panda", 10).dir), 30
    procs = [_start(["tune", planner, "--duration", "0.5", "--storage", postgres_url, "--study", STUDY,
                     "--sampler-seed", str(i), "--trials", str(n), "--heartbeat", "2", "--quiet", "--no-plots",
                     "--out", str(tmp_path / f"out-{i}")]) for i in range(3)]
    lost = _kill_in_a_trial(postgres_url, {p.pid for p in procs})
    killed = next(i for i, p in enumerate(procs) if p.poll() is not None)
    assert procs[killed].returncode == -signal.SIGKILL
    survivors = [i for i in range(3) if i != killed]
    results = {i: _finish(procs[i]) for i in survivors}
    assert all(rc == 0 for rc, _ in results.values()), results

    trials = _trials(postgres_url)
    _assert_numbers_unique(trials)  # every trial, each completed one included, is stored once
    assert _states(trials)[TrialState.COMPLETE] == n and _states(trials)[TrialState.RUNNING] == 0
    manual = [t.number for t in trials if t.user_attrs.get("source") == "manual"]
    assert manual == [0] + [t.number for t in trials if RetryHeartbeatStaleTrialCallback.retried_trial_number(t) == 0]
    for i in survivors:  # both saw the lost trial, FAIL and retried by a COMPLETE copy with its parameters
        _assert_retried(trials, lost, tmp_path / f"out-{i}" / "summary.json")
    workers = {t.user_attrs["worker"].rsplit(":", 1)[1] for t in trials if t.state == TrialState.COMPLETE}
    assert {str(procs[i].pid) for i in survivors} <= workers  # both survivors ran trials of the one study
    assert lost.user_attrs["worker"].endswith(f":{procs[killed].pid}")


@pytest.mark.parametrize("jobs", [1, 2])
def test_a_server_gone_mid_run_is_said_in_one_line_and_the_resume_retries_the_trial(own_server, tmp_path, jobs):
    """The server stops (immediately, as a crash would) while a trial runs: ``fabgen tune`` exits 2 with one line
    naming the server's host and port and the rerun, no traceback and none of Optuna's misleading commit message;
    with the server back, the same command resumes: the trial that was running is failed and retried, none is
    left RUNNING, and the total is exact."""
    planner, url = str(_build.build("panda", 10).dir), own_server.url
    argv = ["tune", planner, "--duration", "2", "--storage", url, "--study", STUDY, "--heartbeat", "1", "--quiet",
            "--no-plots", "--jobs", str(jobs), "--out", str(tmp_path / "out")]
    proc = _start([*argv, "--trials", "100000"])
    deadline = time.monotonic() + 60
    while True:   # a few trials done, and the processes frozen while one runs (so that it is running at the stop)
        assert time.monotonic() < deadline, "no trial caught running"
        trials = _trials(url) if _has_study(url) else []
        if _states(trials)[TrialState.COMPLETE] < 3:
            time.sleep(0.1)
            continue
        pids = [proc.pid, *_descendants(proc.pid)]
        for pid in pids:
            os.kill(pid, signal.SIGSTOP)
        if _states(_trials(url))[TrialState.RUNNING]:
            break
        for pid in pids:
            os.kill(pid, signal.SIGCONT)
    own_server.stop()
    for pid in pids:
        os.kill(pid, signal.SIGCONT)
    rc, err = _finish(proc, timeout=60)
    lines = [line for line in err.splitlines() if not line.startswith("fabgen tune worker ")]
    assert rc == 2 and lines == [lines[0]], err
    assert lines[0].startswith(f"fabgen tune: error: the database server at 127.0.0.1:{own_server.port} went away ("), err
    assert lines[0].endswith("rerun the same command once the server is back") and "max length" not in err, err
    assert all("went away" in line for line in err.splitlines()), err   # each worker's line says the same

    own_server.start()
    trials = _trials(url)
    running = [t for t in trials if t.state == TrialState.RUNNING]
    assert running, "the trial in flight stays RUNNING in the stopped server"
    total = _states(trials)[TrialState.COMPLETE] + 2
    rc, err = _finish(_start([*argv, "--trials", str(total)]))
    assert rc == 0, err
    trials = _trials(url)
    assert _states(trials)[TrialState.RUNNING] == 0 and _states(trials)[TrialState.COMPLETE] == total
    by_number = {t.number: t for t in trials}
    for lost in running:
        assert by_number[lost.number].state == TrialState.FAIL
        assert any(RetryHeartbeatStaleTrialCallback.retried_trial_number(t) == lost.number for t in trials)
