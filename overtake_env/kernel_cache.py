"""Keep numba's on-disk kernel cache consistent with the package's sources.

Numba's cache (``cache=True``) checks only the source file of each compiled function: a kernel that
calls a kernel of another file (``envs/kernels.py`` calls the traffic step of ``traffic/kernels.py``)
keeps the old callee's machine code after that other file changed, and runs it silently. Importing
the package calls :func:`drop_stale_kernels`, which removes every cached kernel of the package when
any of its sources changed since the last import (sizes and modification times, as numba itself
compares them), so a changed kernel is always recompiled in every caller.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

__all__ = ["STAMP", "drop_stale_kernels"]

#: File (in the package's top ``__pycache__``) holding the digest of the sources the cache was built from.
STAMP = "kernel_sources.sha1"

_ROOT = Path(__file__).resolve().parent


def _digest(root: Path) -> str:
    h = hashlib.sha1()
    for path in sorted(root.rglob("*.py")):
        st = path.stat()
        h.update(f"{path.relative_to(root).as_posix()}:{st.st_size}:{st.st_mtime_ns};".encode())
    return h.hexdigest()


def drop_stale_kernels(root: Path = _ROOT) -> int:
    """Remove numba's cache files (``*.nbi``, ``*.nbc`` in ``__pycache__`` folders) under ``root`` if
    its ``.py`` sources differ from those the cache was built from, and record the new digest.

    :return: number of files removed (0 when the cache is current, or cannot be written: an installed
        package in a read-only location, where numba keeps its own cache elsewhere).
    """
    stamp = root / "__pycache__" / STAMP
    digest = _digest(root)
    try:
        if stamp.is_file() and stamp.read_text().strip() == digest:
            return 0
        removed = 0
        for pattern in ("*.nbi", "*.nbc"):
            for path in root.rglob(f"__pycache__/{pattern}"):
                try:
                    path.unlink()
                    removed += 1
                except FileNotFoundError:  # another process removed it first
                    pass
        stamp.parent.mkdir(exist_ok=True)
        tmp = stamp.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_text(digest + "\n")
        os.replace(tmp, stamp)
        return removed
    except OSError:  # read-only install
        return 0
