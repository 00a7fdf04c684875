"""Ends the processes of a local Ray when the sweep driver that started it dies, even by SIGKILL.

    python agents/ray_reaper.py <driver pid> [<poll interval s>]   # started by agents.sweep (Linux)

Ray ties the processes it starts from the driver (GCS, raylet, dashboard, log monitor) to the driver's
life, and they die within a second of a SIGKILL of it. The raylet's own children do not: measured with
Ray 2.60.1 on a one-cell smoke sweep, the trial and idle workers ended within about 4 s, but
``ray::DashboardAgent`` and ``ray::RuntimeEnvAgent`` lived on for about 60 s (they notice the raylet's
death at once, then wait for the dead GCS to take their last report). No code in the driver runs on a
SIGKILL, so this watcher runs beside it, in its own session (a Ctrl-C or a ``kill`` of the driver's
process group does not reach it): every ``interval`` seconds it records the driver's descendants (pid
and start time, so a reused pid is never touched); once the driver is gone it sends SIGTERM to those
still alive, SIGKILL after 3 s, and exits. The driver stops it after ``ray.shutdown()``.

Standard library only, and nothing imported from the project: it is run as a script with ``python -I``.
Linux only (``/proc``); elsewhere the sweep does not start it.
"""

from __future__ import annotations

import contextlib
import os
import signal
import sys
import time

__all__ = ["descendants", "main", "process_start"]

#: Seconds between SIGTERM and SIGKILL of the processes left behind.
GRACE_S = 3.0


def _stat(pid: int) -> list[bytes] | None:
    """The fields of ``/proc/<pid>/stat`` after the command name (state first), None if gone."""
    try:
        with open(f"/proc/{pid}/stat", "rb") as f:
            data = f.read()
    except OSError:
        return None
    return data[data.rindex(b")") + 2:].split()


def process_start(pid: int) -> int | None:
    """The start time of process ``pid`` (clock ticks after boot); None if it is gone or a zombie."""
    fields = _stat(pid)
    if fields is None or fields[0] in (b"Z", b"X"):
        return None
    return int(fields[19])  # field 22 of proc(5); fields[0] is field 3


def descendants(root: int) -> list[int]:
    """The pids of every process below ``root`` (children, their children, ...)."""
    children: dict[int, list[int]] = {}
    for name in os.listdir("/proc"):
        if name.isdigit():
            fields = _stat(int(name))
            if fields is not None:
                children.setdefault(int(fields[1]), []).append(int(name))
    found, todo = [], [root]
    while todo:
        for child in children.get(todo.pop(), []):
            found.append(child)
            todo.append(child)
    return found


def _alive(known: dict[int, int]) -> list[int]:
    return [pid for pid, start in known.items() if process_start(pid) == start]


def main(argv: list[str] | None = None) -> int:
    """Watch the driver ``argv[0]``; end its recorded descendants once it is gone."""
    args = sys.argv[1:] if argv is None else argv
    driver = int(args[0])
    interval = float(args[1]) if len(args) > 1 else 1.0
    driver_start = process_start(driver)
    me = os.getpid()
    known: dict[int, int] = {}
    while driver_start is not None and process_start(driver) == driver_start:
        for pid in descendants(driver):
            start = process_start(pid)
            if pid != me and start is not None:
                known[pid] = start
        time.sleep(interval)
    left = _alive(known)
    for sig, wait in ((signal.SIGTERM, GRACE_S), (signal.SIGKILL, 0.0)):
        for pid in left:
            with contextlib.suppress(OSError):  # gone meanwhile
                os.kill(pid, sig)
        deadline = time.monotonic() + wait
        while (left := _alive({p: known[p] for p in left})) and time.monotonic() < deadline:
            time.sleep(0.1)
        if not left:
            break
    return 0


if __name__ == "__main__":
    sys.exit(main())
