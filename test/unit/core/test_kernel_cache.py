"""The kernel-cache guard (sap_leg.core.kernel_cache): numba's caches of a kernel whose callee changed in
another file are removed before they load, and only then."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
from numba.core.caching import InTreeCacheLocator, UserProvidedCacheLocator, UserWideCacheLocator

from sap_leg.core import kernel_cache
from sap_leg.core.kernel_cache import STAMP_NAME, cache_dirs, refresh, sources_stamp

CORE = Path(kernel_cache.__file__).parent


def _tree(root: Path, files: dict[str, str]) -> Path:
    for name, text in files.items():
        (root / name).parent.mkdir(parents=True, exist_ok=True)
        (root / name).write_text(text)
    return root


def test_the_stamp_changes_with_any_file_below_and_only_then(tmp_path: Path) -> None:
    root = _tree(tmp_path / "pkg", {"a.py": "x = 1\n", "sub/b.py": "y = 2\n", "notes.txt": "n"})
    before = sources_stamp(root)
    assert sources_stamp(root) == before
    (root / "notes.txt").write_text("other")  # not a source
    assert sources_stamp(root) == before
    (root / "sub/b.py").write_text("y = 3\n")
    assert sources_stamp(root) != before
    (root / "sub/b.py").write_text("y = 2\n")
    assert sources_stamp(root) == before
    (root / "sub/b.py").rename(root / "b.py")  # the same bytes under another name
    assert sources_stamp(root) != before


def test_the_guard_looks_where_numba_keeps_the_caches(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Each directory is the one numba's own locator picks for a kernel of sap_leg.core."""
    from sap_leg.core import coordinator

    py_func = coordinator.coordinator_kernel.py_func
    source = coordinator.__file__
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "numba_dir"))
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    monkeypatch.setattr("numba.core.config.CACHE_DIR", str(tmp_path / "numba_dir"))
    expected = [
        UserProvidedCacheLocator(py_func, source).get_cache_path(),
        InTreeCacheLocator(py_func, source).get_cache_path(),
        UserWideCacheLocator(py_func, source).get_cache_path(),
    ]
    assert [str(d) for d in cache_dirs(CORE)] == expected
    monkeypatch.delenv("NUMBA_CACHE_DIR")
    assert [str(d) for d in cache_dirs(CORE)] == expected[1:]


def test_refresh_removes_caches_of_other_sources_and_keeps_its_own(tmp_path: Path) -> None:
    root = _tree(tmp_path / "pkg", {"a.py": "x = 1\n"})
    env = {"HOME": str(tmp_path / "home")}
    cache = root / "__pycache__"
    cache.mkdir()
    files = [cache / "a.f-1.py311.nbi", cache / "a.f-1.py311.1.nbc"]
    for f in [*files, cache / "a.cpython-311.pyc"]:
        f.write_bytes(b"old")
    assert sorted(refresh(root, env)) == sorted(files)  # no stamp: made from unknown sources
    assert (cache / STAMP_NAME).read_text() == sources_stamp(root)
    assert (cache / "a.cpython-311.pyc").exists()  # Python's own cache is Python's business
    for f in files:
        f.write_bytes(b"new")
    assert refresh(root, env) == []  # the same sources: kept
    assert all(f.exists() for f in files)
    (root / "a.py").write_text("x = 2\n")
    assert sorted(refresh(root, env)) == sorted(files)
    assert not any(f.exists() for f in files)


def test_refresh_stamps_the_trees_cache_and_leaves_other_directories_that_do_not_exist(tmp_path: Path) -> None:
    root = _tree(tmp_path / "pkg", {"a.py": "x = 1\n"})
    env = {"HOME": str(tmp_path / "home"), "NUMBA_CACHE_DIR": str(tmp_path / "nowhere")}
    assert refresh(root, env) == []
    assert (root / "__pycache__" / STAMP_NAME).read_text() == sources_stamp(root)
    assert not (tmp_path / "nowhere").exists() and not (tmp_path / "home").exists()


_CALLER = """
from numba import njit
from {pkg}.callee import g

@njit(cache=True)
def f():
    return g() + 0
"""
_CALLEE = """
from numba import njit

@njit(cache=True)
def g():
    return {value}
"""
_GUARD = """
from pathlib import Path
from sap_leg.core import kernel_cache
kernel_cache.refresh(Path(__file__).parent)
"""


def _run(tmp_path: Path, pkg: str) -> int:
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    env.update(PYTHONPATH=str(tmp_path), HOME=str(tmp_path / "home"), XDG_CACHE_HOME=str(tmp_path / "xdg"))
    out = subprocess.run(
        [sys.executable, "-c", f"import {pkg}.caller as c; print(c.f())"],
        env=env,
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=120,
        check=True,
    )
    return int(out.stdout.strip())


@pytest.mark.parametrize(("guarded", "after_the_change"), [(True, 2), (False, 1)])
def test_a_kernel_runs_its_callees_new_code_after_the_callees_file_changed(
    tmp_path: Path, guarded: bool, after_the_change: int
) -> None:
    """Two processes, as two runs before and after a git pull that changed only the callee's file. Without
    the guard numba's cache keeps the old callee (1): the hazard this guard is for, shown on this numba."""
    pkg = "guarded" if guarded else "plain"
    root = _tree(
        tmp_path / pkg,
        {
            "__init__.py": _GUARD if guarded else "",
            "caller.py": _CALLER.format(pkg=pkg),
            "callee.py": _CALLEE.format(value=1),
        },
    )
    assert _run(tmp_path, pkg) == 1
    callee = root / "callee.py"
    callee.write_text(_CALLEE.format(value=2))
    stat = callee.stat()
    os.utime(callee, (stat.st_atime + 10.0, stat.st_mtime + 10.0))  # a later mtime, as a pull writes it
    assert _run(tmp_path, pkg) == after_the_change


def test_sap_leg_core_is_guarded() -> None:
    """Importing sap_leg.core stamped its caches with its sources as they are."""
    assert (CORE / "__pycache__" / STAMP_NAME).read_text() == sources_stamp(CORE)
