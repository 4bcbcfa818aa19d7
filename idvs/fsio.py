"""Crash-safe file writes: the one atomic-write helper of the project (results, manifests, shards).

    atomic_write_text(out / "results.json", text)
    with atomic_writer(root / "part.npy") as f: np.lib.format.write_array(f, a)

A write goes to a temporary file in the target's directory (``.tmp-<random>-<name>``), is flushed and
``os.fsync``-ed, gets the permissions ``open()`` would give it (the umask, not mkstemp's 0o600), is
``os.replace``-d onto the target and the directory is fsync-ed, so a reader (or a run resumed after
SIGKILL / power loss) sees the old or the new file, never a partial one. If the write raises, the
temporary file is removed and the target is untouched. A killed process can leave a temporary file;
``remove_temporaries`` deletes them (they never have the target's name, and every name starts with
``TMP_PREFIX``, so ``*.json`` / ``*.npy`` readers that skip dot files never see them).
"""

from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import IO, Any

TMP_PREFIX = ".tmp-"


def _current_umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


FILE_MODE = 0o666 & ~_current_umask()  # what open() would give; mkstemp alone gives 0o600
DIR_MODE = 0o777 & ~_current_umask()  # what mkdir() would give; mkdtemp alone gives 0o700


def fsync_dir(path: Path | str) -> None:
    """fsync a directory (its entries: a rename or a new file in it); a no-op where the OS refuses it."""
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:  # not supported on every platform / filesystem
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def temp_path(path: Path | str, kind: str = "") -> Path:
    """A fresh unique name beside `path` for a temporary (``.tmp-<random>-<kind><name>``); not created."""
    path = Path(path)
    return path.with_name(f"{TMP_PREFIX}{os.urandom(6).hex()}-{kind}{path.name}")


@contextmanager
def atomic_writer(path: Path | str, mode: str = "wb", encoding: str | None = None) -> Iterator[IO[Any]]:
    """Open a temporary file beside `path` for writing; on a clean exit it atomically becomes `path`.

    mode: "wb" or "w" (text; `encoding` defaults to UTF-8). The parent directory is created if missing.
    """
    if mode not in ("wb", "w"):
        raise ValueError(f"atomic_writer: mode must be 'wb' or 'w', got {mode!r}")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=TMP_PREFIX, suffix=f"-{path.name}")
    try:
        kw = {"encoding": encoding or "utf-8"} if mode == "w" else {}
        with os.fdopen(fd, mode, **kw) as fh:
            yield fh
            fh.flush()
            os.fchmod(fh.fileno(), FILE_MODE)
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    fsync_dir(path.parent)


def atomic_write_bytes(path: Path | str, data: bytes) -> None:
    """Write `data` to `path` so that readers see the old or the new file, never a partial one."""
    with atomic_writer(path, "wb") as fh:
        fh.write(data)


def atomic_write_text(path: Path | str, text: str, encoding: str = "utf-8") -> None:
    """Write `text` to `path` so that readers see the old or the new file, never a partial one."""
    with atomic_writer(path, "w", encoding) as fh:
        fh.write(text)


@contextmanager
def atomic_directory(path: Path | str) -> Iterator[Path]:
    """Yield a fresh temporary directory beside `path`; fill it, and on a clean exit it becomes `path`.

    Write the files inside with ``synced_file`` (each one fsync-ed); on exit this fsyncs the
    directory, renames it onto `path` (an existing `path` is first renamed aside and then deleted, so
    `path` is never a mix of old and new files) and fsyncs the parent. If the block raises, the
    temporary directory is deleted and `path` is untouched.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(dir=path.parent, prefix=TMP_PREFIX, suffix=f"-{path.name}"))
    try:
        os.chmod(tmp, DIR_MODE)
        yield tmp
        fsync_dir(tmp)
        old = None
        if path.exists() or path.is_symlink():
            old = temp_path(path, "old-")
            os.replace(path, old)
        os.replace(tmp, path)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    fsync_dir(path.parent)
    if old is not None:
        remove_path(old)


@contextmanager
def synced_file(path: Path | str) -> Iterator[IO[bytes]]:
    """Open `path` for binary writing (plain, not atomic: for files inside ``atomic_directory``); on a
    clean exit the file is flushed and fsync-ed before it is closed."""
    with open(path, "wb") as fh:
        yield fh
        fh.flush()
        os.fsync(fh.fileno())


def remove_path(path: Path | str) -> None:
    """Delete a file or a directory tree (missing is fine)."""
    path = Path(path)
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path, ignore_errors=True)
    else:
        path.unlink(missing_ok=True)


def remove_temporaries(root: Path | str) -> list[Path]:
    """Delete the temporaries (files or directories named ``TMP_PREFIX*``) a killed writer left in `root`."""
    gone = []
    for p in Path(root).glob(f"{TMP_PREFIX}*"):
        remove_path(p)
        gone.append(p)
    return gone
