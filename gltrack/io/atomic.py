"""Output files, written atomically as one consistent set per spec.

All files of a spec are staged in a hidden folder next to ``OUT/<name>`` and swapped in
with renames, so ``OUT/<name>`` holds either the complete old set or the complete new set,
never a mixture or a partial file.  Leftovers of an interrupted run are removed by the
next one.  Links in the output folder are never followed: a link where ``OUT/<name>``
should be is replaced, not written through.
"""

from __future__ import annotations

import hashlib
import itertools
import os
import queue
import shutil
import tempfile
import threading
from pathlib import Path
from typing import Callable, Iterable

from ..constants import STAGE_PREFIX
from ..errors import OutputError

__all__ = ["atomic_output_dir", "clean_stale", "write_durably"]


def clean_stale(out: Path) -> None:
    """Remove staging folders that an interrupted run left behind."""
    try:
        entries = list(out.iterdir())
    except OSError:
        return
    for e in entries:
        if e.name.startswith(STAGE_PREFIX) and not e.is_symlink() and e.is_dir():
            pid = e.name.rsplit("-", 1)[-1]
            if pid.isdigit() and _alive(int(pid)) and int(pid) != os.getpid():
                continue
            shutil.rmtree(e, ignore_errors=True)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def atomic_output_dir(out: Path, name: str, files: dict[str, str | bytes | Callable[[Path], None]]) -> Path:
    """Write ``files`` (file name -> content, or a function writing it to a path) into
    ``out/name`` as one atomic set."""
    out = Path(out)
    try:
        if out.is_symlink() and not out.exists():
            raise OutputError(f"{out}: output folder is a dangling link")
        out.mkdir(parents=True, exist_ok=True)
        if not out.is_dir():
            raise OutputError(f"{out}: not a folder")
    except FileExistsError:
        raise OutputError(f"{out}: exists and is not a folder") from None
    except PermissionError:
        raise OutputError(f"{out}: permission denied (cannot create the output folder)") from None
    except OSError as exc:
        if isinstance(exc, OutputError):
            raise
        raise OutputError(f"{out}: cannot create the output folder: {exc.strerror}") from None
    clean_stale(out)
    final = out / name
    try:
        stage = Path(tempfile.mkdtemp(prefix=f"{STAGE_PREFIX}{name}-new-", suffix=f"-{os.getpid()}", dir=out))
    except PermissionError:
        raise OutputError(f"{out}: permission denied (the output folder is not writable)") from None
    except OSError as exc:
        raise OutputError(f"{out}: cannot write: {exc.strerror}") from None
    try:
        for fname, content in files.items():
            path = stage / fname
            if callable(content):
                content(path)
            else:
                write_durably(path, content.encode("utf-8") if isinstance(content, str) else content)
        os.chmod(stage, 0o755)
        old = None
        if final.is_symlink() or final.exists():
            old = out / f"{STAGE_PREFIX}{name}-old-{os.getpid()}"
            os.rename(final, old)
        os.rename(stage, final)
        if old is not None:
            if old.is_symlink() or not old.is_dir():
                old.unlink()
            else:
                shutil.rmtree(old, ignore_errors=True)
        _fsync_dir(out)
    except OSError as exc:
        shutil.rmtree(stage, ignore_errors=True)
        if exc.errno == 28:
            raise OutputError(f"{out}: no space left on device") from None
        raise OutputError(f"{out}: cannot write outputs: {exc.strerror or exc}") from None
    except BaseException:
        shutil.rmtree(stage, ignore_errors=True)
        raise
    return final


def write_durably(path: Path, data: bytes | Iterable[bytes]) -> tuple[int, str]:
    """Write ``data`` (bytes, or its pieces in order) to ``path`` and ``fsync`` it (one file of
    an :func:`atomic_output_dir` set); returns its size and sha256 (hex), computed as written.

    Pieces are hashed and written by a second thread while the caller's iterator makes the
    next one (making a table's text holds the GIL; hashing, writing and the sync do not), at
    most :data:`PIECES_AHEAD` pieces ahead, so memory stays a few pieces."""
    if isinstance(data, bytes):
        data = (data,)
    digest = hashlib.sha256()
    with open(path, "wb") as fh:
        it = iter(data)
        first = next(it, None)
        if first is not None:
            second = next(it, None)
            if second is None:  # one piece: nothing to overlap
                fh.write(first)
                digest.update(first)
            else:
                _write_behind(fh, digest, itertools.chain((first, second), it))
        fh.flush()
        os.fsync(fh.fileno())
        size = fh.tell()
    return size, digest.hexdigest()


#: pieces made ahead of the writing thread (:func:`write_durably`)
PIECES_AHEAD = 2


def _write_behind(fh, digest, pieces: Iterable[bytes]) -> None:
    """Write and hash ``pieces`` in a thread while they are made in this one."""
    q: queue.Queue = queue.Queue(maxsize=PIECES_AHEAD)
    failed: list[BaseException] = []

    def consume() -> None:
        while True:
            piece = q.get()
            if piece is None:
                return
            if failed:
                continue  # drain: the maker must not block on a full queue
            try:
                fh.write(piece)
                digest.update(piece)
            except BaseException as exc:  # noqa: BLE001 - handed to the making thread
                failed.append(exc)

    worker = threading.Thread(target=consume, name="gltrack-write", daemon=True)
    worker.start()
    try:
        for piece in pieces:
            if failed:
                break
            q.put(piece)
    finally:
        q.put(None)
        worker.join()
    if failed:
        raise failed[0]


def _fsync_dir(path: Path) -> None:
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)
