"""Local processes: who a process is (exactly, on one machine), whether it is known to be dead, and a worker
that ends with its parent.

A process's identity is ``host:pid-namespace:boot:pid:start`` (:func:`process_identity`): the start time
(``/proc/PID/stat``, clock ticks since boot) tells a process from a later one that got the same pid, the boot
id a process from one of an earlier boot, the pid namespace one of another container on the same host. Whether
the process of an identity is dead (:func:`known_dead`) is then exact on the machine that recorded it, and
unknown elsewhere (another host or container, a system without ``/proc``).
"""

from __future__ import annotations

import ctypes
import os
import signal
import socket
import sys
import threading
import time
from pathlib import Path
from typing import Any, Callable

#: Whether fabgen forks helper and worker processes: on Linux; elsewhere fork is unsafe (macOS: system
#: libraries that do not survive a fork) and workers are spawned, helpers not used.
FORKS = sys.platform.startswith("linux")
#: ``prctl`` option: the signal a process gets when its parent dies (Linux, ``<linux/prctl.h>``).
PR_SET_PDEATHSIG = 1
#: Seconds between two looks at the parent where the kernel cannot signal its death (not Linux).
PARENT_POLL_S = 1.0


def _read(path: str) -> str | None:
    try:
        return Path(path).read_text().strip()
    except OSError:
        return None


def _stat(pid: int) -> tuple[str, str] | None:
    """(state letter, start time in clock ticks since boot) of process ``pid``, None when there is none."""
    stat = _read(f"/proc/{pid}/stat")
    if stat is None:
        return None
    fields = stat.rsplit(")", 1)[1].split()   # after the command name, which may hold spaces and parentheses
    return fields[0], fields[19]


def _machine() -> tuple[str, str, str] | None:
    """(host, pid namespace, boot id) of this process, None without ``/proc`` (no exact identity)."""
    boot = _read("/proc/sys/kernel/random/boot_id")
    try:
        namespace = os.readlink("/proc/self/ns/pid")   # pid:[INODE]
    except OSError:
        return None
    return None if boot is None else (socket.gethostname(), namespace.strip("pid:[]"), boot)


def process_identity(pid: int | None = None) -> str | None:
    """The identity ``host:pid-namespace:boot:pid:start`` of process ``pid`` (default this one) on this
    machine, None where it cannot be told exactly (no ``/proc``, or no such process)."""
    pid = os.getpid() if pid is None else pid
    machine, stat = _machine(), _stat(pid)
    return None if machine is None or stat is None else ":".join((*machine, str(pid), stat[1]))


def known_dead(identity: str) -> bool | None:
    """Whether the process of ``identity`` (:func:`process_identity`) has ended: True or False on the machine
    (and in the container) that recorded it, None elsewhere or for a malformed identity (unknown). A zombie is
    dead."""
    machine, fields = _machine(), identity.split(":")
    if machine is None or len(fields) != 5 or not fields[3].isdigit() or tuple(fields[:2]) != machine[:2]:
        return None
    if fields[2] != machine[2]:   # recorded before this machine's last boot
        return True
    stat = _stat(int(fields[3]))
    return stat is None or stat[0] in ("Z", "X") or stat[1] != fields[4]


def die_with_parent(parent: int) -> None:
    """Make this process (a worker of process ``parent``) get SIGTERM when its parent dies: the kernel's
    parent-death signal on Linux (``prctl(PR_SET_PDEATHSIG)``), then a check that the parent did not die
    before it was set; elsewhere a thread that looks at the parent pid every :data:`PARENT_POLL_S` seconds.
    SIGTERM stops a worker as ``fabgen tune`` stops it on a signal (its running trial recorded as interrupted)."""
    if sys.platform.startswith("linux"):
        libc = ctypes.CDLL(None, use_errno=True)
        if libc.prctl(PR_SET_PDEATHSIG, int(signal.SIGTERM), 0, 0, 0) == 0:
            if os.getppid() != parent:   # it died before the signal was set
                os.kill(os.getpid(), signal.SIGTERM)
            return
    threading.Thread(target=_watch_parent, args=(parent,), name="parent-watch", daemon=True).start()


def forked_helper(parent: int) -> None:
    """Set up a process forked to help process ``parent`` with one task (:class:`ForkedCall`): SIGINT and SIGTERM
    end it at once (their default actions, not the tuner's handlers it inherited), and so does its parent's death
    (:func:`die_with_parent`)."""
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, signal.SIG_DFL)
    die_with_parent(parent)


class HelperError(RuntimeError):
    """A helper process (:class:`ForkedCall`) ended without giving its result back."""


def _forked_call(fn: Callable[..., Any], args: tuple, conn: Any, parent: int) -> None:
    forked_helper(parent)
    try:
        out: tuple[bool, Any] = (True, fn(*args))
    except BaseException as e:
        out = (False, e)
    try:
        conn.send(out)
    except Exception:   # a result or an exception that cannot be pickled: its words
        conn.send((False, HelperError(f"{type(out[1]).__name__}: {out[1]}")))
    finally:
        conn.close()


class ForkedCall:
    """``fn(*args)`` run in a process forked now (fork only: where :data:`FORKS`), a helper of this one with one task
    (the validation's parts, the plots: ``fabgen.tune``): it sees this process's memory as it was at the fork, ends
    with this process and on SIGINT or SIGTERM (:func:`forked_helper`). :meth:`result` waits for it and gives
    what ``fn`` returned or raises what it raised (:class:`HelperError` where it died without a word);
    :meth:`stop` ends it where it still runs."""

    def __init__(self, fn: Callable[..., Any], *args: Any) -> None:
        import multiprocessing as mp

        ctx = mp.get_context("fork")
        self._conn, child = ctx.Pipe(duplex=False)
        self._process = ctx.Process(target=_forked_call, args=(fn, args, child, os.getpid()), daemon=True)
        self._process.start()
        child.close()

    def result(self) -> Any:
        try:
            ok, value = self._conn.recv()
        except EOFError:
            self._process.join()
            ok, value = False, HelperError(f"a helper process ended with exit code {self._process.exitcode}")
        self.stop()
        if not ok:
            raise value
        return value

    def stop(self) -> None:
        if self._process.is_alive():
            self._process.terminate()
        self._process.join()
        self._conn.close()


def _watch_parent(parent: int) -> None:
    while os.getppid() == parent:
        time.sleep(PARENT_POLL_S)
    os.kill(os.getpid(), signal.SIGTERM)
