"""Output folders of the command lines, checked before any work is done.

    from overtake_env.paths import check_writable_dir
    out = check_writable_dir(args.out, flag="--out")   # raises OutputDirError naming the path and why

A command that trains for an hour and then fails to write its results has wasted the hour:
:func:`check_writable_dir` finds out at once whether a folder exists and takes new files, or can be
created, by creating (and removing at once) a probe file in it, or a probe folder in its nearest
existing parent. Nothing is left behind, so a check that fails, or a command that fails for another
reason afterwards, leaves no empty folders.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

from overtake_env.config import ConfigError

__all__ = ["OutputDirError", "check_writable_dir"]


class OutputDirError(ConfigError):
    """An output folder cannot be created or written (the message names the path and the reason)."""


def _nearest_existing(path: Path) -> Path:
    """``path`` or its nearest parent that exists (``/`` at the latest)."""
    current = path
    while not current.exists() and current.parent != current:
        current = current.parent
    return current


def check_writable_dir(path: str | os.PathLike[str], *, flag: str = "--out") -> Path:
    """``path`` as a :class:`~pathlib.Path` when it is a folder that takes new files, or a folder
    that can be created; nothing is created.

    :param path: the output folder (need not exist yet).
    :param flag: the command-line option (or config key) it came from, named in the error.
    :raises OutputDirError: ``path`` (or a parent) is a file, or creating a file or folder there fails
        (permissions, a read-only or virtual file system such as ``/proc``); the message is
        ``<flag>: cannot write to <path>: <reason>``.
    """
    target = Path(path).expanduser()
    absolute = target.absolute()
    existing = _nearest_existing(absolute)

    def fail(reason: str) -> OutputDirError:
        return OutputDirError(f"cannot write to {target}: {reason}", source=flag,
                              expected="a folder that exists and takes new files, or can be created")

    if not existing.is_dir():
        raise fail("it is a file, not a folder" if existing == absolute
                   else f"{existing} is a file, not a folder")
    try:
        if existing == absolute:  # the folder exists: can a file be created in it?
            fd, probe = tempfile.mkstemp(prefix=".write-check-", dir=existing)
            os.close(fd)
            os.unlink(probe)
        else:  # it is to be created: can a folder be created in its nearest existing parent?
            os.rmdir(tempfile.mkdtemp(prefix=".write-check-", dir=existing))
    except OSError as err:
        where = "" if existing == absolute else f" (creating a folder in {existing})"
        raise fail(f"{err.strerror or err}{where}") from None
    return target
