"""The numba cache is dropped when any source of the package changed (overtake_env.kernel_cache)."""

from __future__ import annotations

import os

from overtake_env.kernel_cache import STAMP, drop_stale_kernels


def test_cached_kernels_are_dropped_when_a_source_changes_and_kept_otherwise(tmp_path):
    pkg = tmp_path / "pkg"
    (pkg / "sub" / "__pycache__").mkdir(parents=True)
    (pkg / "__pycache__").mkdir()
    (pkg / "a.py").write_text("x = 1\n")
    (pkg / "sub" / "b.py").write_text("y = 2\n")
    cached = [pkg / "__pycache__" / "a.f-1.py311.nbi", pkg / "sub" / "__pycache__" / "b.g-3.py311.1.nbc"]
    for path in cached:
        path.write_bytes(b"old machine code")
    assert drop_stale_kernels(pkg) == 2  # no stamp yet: built from unknown sources
    assert not any(p.exists() for p in cached) and (pkg / "__pycache__" / STAMP).is_file()
    for path in cached:  # numba compiles and caches again
        path.write_bytes(b"new machine code")
    assert drop_stale_kernels(pkg) == 0 and all(p.exists() for p in cached)  # nothing changed
    b = pkg / "sub" / "b.py"  # the callee's file changes: every cached kernel goes, the callers' too
    b.write_text("y = 3\n")
    os.utime(b, ns=(b.stat().st_atime_ns, b.stat().st_mtime_ns + 1_000_000))
    assert drop_stale_kernels(pkg) == 2 and not any(p.exists() for p in cached)
    (pkg / "__pycache__").chmod(0o500)  # a read-only install: nothing to do, no error
    try:
        (pkg / "a.py").write_text("x = 10\n")
        assert drop_stale_kernels(pkg) == 0
    finally:
        (pkg / "__pycache__").chmod(0o700)


def test_importing_the_package_leaves_a_current_stamp():
    import overtake_env

    root = os.path.dirname(overtake_env.__file__)
    from pathlib import Path

    assert drop_stale_kernels(Path(root)) == 0  # the import already recorded the current sources
