"""numba's kernel caches kept true to the source: a guard that sap_leg.core runs once, at its import.

numba's ``cache=True`` keys a kernel's cached machine code on the stamp (mtime, size) of the kernel's own
file. A kernel that calls kernels of other modules (the robot's compiled tick calls the coordinator's, the
controller's and the valve loop's; the bench's compiled loop calls the same) keeps running the old callee
when only the callee's file changed: after a ``git pull`` or an edit, the in-process reference run would
use last week's coordinator while the graph's nodes, which call the coordinator's kernel itself, compile
the new one, and the two would differ without a word.

The guard stamps the whole of sap_leg.core (every ``.py`` file's name and bytes; numba also freezes the
module-level constants a kernel reads) beside the caches, and removes the cached kernels wherever numba
may keep them when that stamp differs or is missing. It runs before any kernel module is imported, so
numba compiles them again from the sources as they are, once, and caches them. It imports nothing beyond
the standard library (the tools that read only the config do not pay for numba).
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import tempfile
from pathlib import Path

__all__ = ["STAMP_NAME", "cache_dirs", "refresh", "sources_stamp"]

STAMP_NAME = "sap_leg_kernels.sha256"
"""The stamp file's name, in each cache directory: the sha256 of the sources its kernels were made from."""
_CACHE_SUFFIXES = (".nbi", ".nbc")
"""numba's cache files: the index of a kernel's overloads and their machine code."""


def sources_stamp(root: Path) -> str:
    """The sha256 of every ``.py`` file under ``root`` (its path relative to ``root`` and its bytes), in a
    fixed order: it changes when any of them does."""
    digest = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        digest.update(path.relative_to(root).as_posix().encode())
        digest.update(b"\0")
        digest.update(path.read_bytes())
        digest.update(b"\0")
    return digest.hexdigest()


def cache_dirs(root: Path, environ: dict[str, str] | None = None) -> list[Path]:
    """The directories where numba may keep the caches of the kernels in ``root`` (its modules' own
    directory, not its subpackages'), in numba's order of choice: under NUMBA_CACHE_DIR when that is set,
    the tree's ``__pycache__``, the user-wide cache (numba's appdirs: XDG_CACHE_HOME or ~/.cache, then
    ``numba``). ``environ``: the environment (default: this process's)."""
    env = os.environ if environ is None else environ
    parent = os.path.abspath(root)
    subpath = f"{os.path.basename(parent)}_{hashlib.sha1(parent.encode()).hexdigest()}"  # numba's cache subpath
    dirs = []
    if env.get("NUMBA_CACHE_DIR"):
        dirs.append(Path(env["NUMBA_CACHE_DIR"]) / subpath)
    dirs.append(Path(parent) / "__pycache__")
    user_cache = Path(env.get("XDG_CACHE_HOME") or Path(env.get("HOME", "~")) / ".cache").expanduser()
    dirs.append(user_cache / "numba" / subpath)
    return dirs


def refresh(root: Path, environ: dict[str, str] | None = None) -> list[Path]:
    """Remove the cached kernels of ``root`` (:func:`cache_dirs`) that were not made from its present
    sources (their directory's stamp differs or is missing), then stamp each such directory with them.

    Returns:
        The cache files removed. The tree's ``__pycache__`` is made when missing (Python writes none under
        PYTHONDONTWRITEBYTECODE); another directory that does not exist, or one that this process may not
        write, is left as it is (numba does not use one it cannot write either).
    """
    stamp = sources_stamp(root)
    removed: list[Path] = []
    with contextlib.suppress(OSError):  # the tree's own: made here, so that numba's first caches are stamped
        (root / "__pycache__").mkdir(exist_ok=True)
    for directory in cache_dirs(root, environ):
        if not directory.is_dir():
            continue
        with contextlib.suppress(OSError):
            if (directory / STAMP_NAME).read_text() == stamp:
                continue
        try:
            for path in directory.iterdir():
                if path.suffix in _CACHE_SUFFIXES:
                    with contextlib.suppress(FileNotFoundError):  # another process removed it first
                        path.unlink()
                        removed.append(path)
            _write_atomically(directory / STAMP_NAME, stamp)
        except PermissionError:
            continue
    return removed


def _write_atomically(path: Path, text: str) -> None:
    """``text`` into ``path`` by a rename, so that a process starting beside this one reads the old stamp or
    the new one, never half of one."""
    fd, temporary = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.")
    try:
        with os.fdopen(fd, "w") as out:
            out.write(text)
        os.replace(temporary, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(temporary)
        raise
