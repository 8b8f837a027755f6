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
from pathlib import Path
from typing import Iterator

import pytest
from optuna.storages import RetryHeartbeatStaleTrialCallback
from optuna.trial import TrialState

import _build
from fabgen.tune.storage import storage_url
from test_tune_processes import (STUDY, _assert_numbers_unique, _assert_retried, _finish, _kill_in_a_trial, _start,
                                 _states, _trials)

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


@pytest.fixture(scope="module")
def postgres_url() -> Iterator[str]:
    """The URL of a database on a PostgreSQL server started for this module (stopped and removed afterwards)."""
    bin_dir = _server_bin()
    if bin_dir is None:
        pytest.skip("needs the PostgreSQL server binaries (/usr/lib/postgresql/*/bin/initdb); .ci/run installs "
                    "Debian's postgresql package, so in CI this test runs")
    as_user: list[str] = []
    if os.geteuid() == 0:
        assert shutil.which("runuser"), "runuser(1) is needed to start PostgreSQL as a non-root user"
        as_user = ["runuser", "-u", SERVER_USER, "--"]
    folder = Path(tempfile.mkdtemp(prefix="fabgen-pg-"))  # not under pytest's tmp_path: root-only folders
    data, port = folder / "data", _free_port()
    if as_user:
        shutil.chown(folder, user=SERVER_USER)
    pg_ctl = [*as_user, str(bin_dir / "pg_ctl"), "-D", str(data)]
    try:
        subprocess.run([*as_user, str(bin_dir / "initdb"), "-D", str(data), "-A", "trust", "-U", "fab"],
                       check=True, capture_output=True)
        # the strictest default isolation a server may have: fabgen's connections ask for READ COMMITTED
        options = f"-p {port} -k {folder} -c listen_addresses=127.0.0.1 -c default_transaction_isolation=serializable"
        subprocess.run([*pg_ctl, "-l", str(folder / "server.log"), "-w", "-o", options, "start"], check=True,
                       capture_output=True, timeout=60)
        subprocess.run([str(bin_dir / "createdb"), "-h", "127.0.0.1", "-p", str(port), "-U", "fab", "fabgen"],
                       check=True, capture_output=True, timeout=30)
        yield f"postgresql://fab@127.0.0.1:{port}/fabgen"
    finally:
        if (data / "postmaster.pid").exists():
            subprocess.run([*pg_ctl, "-m", "immediate", "-w", "stop"], capture_output=True, timeout=60)
        shutil.rmtree(folder, ignore_errors=True)


def test_a_postgresql_url_without_a_driver_gets_an_installed_one():
    assert storage_url("postgresql://fab@host:5432/db") == "postgresql+psycopg2://fab@host:5432/db"  # the test extra
    assert storage_url("postgresql+psycopg://fab@host/db") == "postgresql+psycopg://fab@host/db"  # named: kept
    assert storage_url("mysql://fab@host/db") == "mysql://fab@host/db"


def test_three_workers_on_postgresql_with_one_killed_complete_exactly(postgres_url, tmp_path):
    planner, n = str(_build.build("panda", 10).dir), 30
    procs = [_start(["tune", planner, "--duration", "0.5", "--storage", postgres_url, "--study", STUDY,
                     "--sampler-seed", str(i), "--trials", str(n), "--heartbeat", "1", "--quiet", "--no-plots",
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
