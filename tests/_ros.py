"""ROS domains for the tests that start ROS 2 nodes: each test claims a ``ROS_DOMAIN_ID`` no other test process of
this machine holds (an ``flock`` on a file per domain, released when the test ends or its process dies), so that
tests in parallel workers never hear each other's topics."""

from __future__ import annotations

import contextlib
import fcntl
import os
import signal
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Iterator

#: the domains the tests take (ROS 2 allows 0-101 on Linux; 0 is the default of everyone else)
DOMAINS = range(1, 102)
_DIR = Path(tempfile.gettempdir()) / "fabgen-ros-domains"
#: what keeps a node on loopback (the older and the newer variable); the tests' own nodes too
LOCAL_ONLY = {"ROS_LOCALHOST_ONLY": "1", "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}
os.environ.update(LOCAL_ONLY)


@contextlib.contextmanager
def claim_domain() -> Iterator[int]:
    """A free domain id, held for the block."""
    _DIR.mkdir(exist_ok=True)
    start = os.getpid() % len(DOMAINS)
    for i in range(len(DOMAINS)):
        domain = DOMAINS[(start + i) % len(DOMAINS)]
        fd = os.open(_DIR / f"{domain}.lock", os.O_CREAT | os.O_RDWR, 0o666)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            continue
        try:
            yield domain
        finally:
            fcntl.flock(fd, fcntl.LOCK_UN)
            os.close(fd)
        return
    raise RuntimeError(f"every ROS domain of {DOMAINS} is held by another test process")


def ros_env(domain: int) -> dict[str, str]:
    """The environment of a node in ``domain``, on loopback only (both the older and the newer variable), its log
    files under the temporary folder."""
    return {**os.environ, **LOCAL_ONLY, "ROS_DOMAIN_ID": str(domain), "ROS_LOG_DIR": str(_DIR / "logs"),
            "PYTHONUNBUFFERED": "1"}


def start_fabgen(args: list[str], domain: int, log: Path) -> subprocess.Popen:
    """``fabgen ARGS`` as a process in ``domain``, its output into ``log``."""
    return subprocess.Popen([sys.executable, "-m", "fabgen.cli", *args], env=ros_env(domain),
                            stdout=log.open("w"), stderr=subprocess.STDOUT, text=True)


def stop(p: subprocess.Popen) -> None:
    """Ctrl-C to a node, killed when it does not end within 10 s."""
    if p.poll() is None:
        p.send_signal(signal.SIGINT)
        try:
            p.wait(10)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()
