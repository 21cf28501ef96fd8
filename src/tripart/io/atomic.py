"""Atomic file output: write to temporary files in the same folder, then rename.

A failure part way (an exception, a full disk, a signal that the command line
turns into an exception) leaves nothing behind, and readers never see half a
file. Temporary names are short (``.tripart-PID-HOST-XXXXXXXX.SUFFIX``, HOST eight hex
digits of the host name) so that any name the file system accepts can be written.
A process killed outright (SIGKILL, a power cut) cannot remove its temporaries: the
next write into the same folder from the same host removes every temporary whose
process is gone (:func:`remove_stale`); those of live processes and of other hosts
(a folder shared with Dask workers) are kept. Several files written together
(XDMF's ``.xdmf`` and ``.h5``) are renamed only when all are complete, the
companions first and the main file last; if a rename fails, files that were
replaced are put back.
"""

from __future__ import annotations

import contextlib
import os
import re
import shutil
import signal
import socket
import tempfile
import threading
import zlib
from collections.abc import Iterator, Sequence
from pathlib import Path

#: prefix of every temporary file and folder; short, so long output names still fit
TMP_PREFIX = ".tripart-"
#: a temporary's name after the prefix: the pid and host of the process that made it
_OWNER = re.compile(r"(\d+)-([0-9a-f]{8})-")


def _host() -> str:
    return f"{zlib.crc32(socket.gethostname().encode()):08x}"


def temp_prefix() -> str:
    """``.tripart-PID-HOST-``: the start of this process's temporary names."""
    return f"{TMP_PREFIX}{os.getpid()}-{_host()}-"


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # another user's live process
        return True
    return True


def remove_stale(folder: str | os.PathLike) -> list[Path]:
    """Remove the temporaries in ``folder`` left by processes of this host that are gone
    (killed before they could clean up); returns what was removed. Quiet on errors: a
    temporary that cannot be removed stays, as before."""
    removed: list[Path] = []
    host = _host()
    try:
        entries = list(os.scandir(os.fspath(folder)))
    except OSError:
        return removed
    for entry in entries:
        if not entry.name.startswith(TMP_PREFIX):
            continue
        owner = _OWNER.match(entry.name, len(TMP_PREFIX))
        if owner is None or owner[2] != host or int(owner[1]) == os.getpid():
            continue
        if _alive(int(owner[1])):
            continue
        path = Path(entry.path)
        with contextlib.suppress(OSError):
            if entry.is_dir(follow_symlinks=False):
                shutil.rmtree(path)
            else:
                path.unlink()
            removed.append(path)
    return removed
#: signals whose default action ends the process and that Python can catch
#: (SIGPIPE and SIGXFSZ Python ignores); the command line turns them into exceptions
TERMINATING = tuple(
    getattr(signal, name)
    for name in (
        "SIGTERM", "SIGHUP", "SIGQUIT", "SIGUSR1", "SIGUSR2", "SIGALRM", "SIGVTALRM",
        "SIGPROF", "SIGXCPU", "SIGPWR", "SIGIO", "SIGSTKFLT",
    )
    if hasattr(signal, name)
)  # fmt: skip


class _Held:
    """State of :func:`_signals_held` (signal handlers run in the main thread)."""

    depth = 0
    pending: BaseException | None = None
    #: the exception of the last signal, kept even if the code it interrupted
    #: swallowed it (Python drops exceptions raised in weakref callbacks and
    #: finalizers, where h5py and meshio may be when the signal comes)
    received: BaseException | None = None


def received(exc: BaseException | None) -> None:
    """Record (or, with ``None``, forget) the exception of a signal that arrived:
    :func:`atomic_paths` then renames nothing, even if the exception was swallowed."""
    _Held.received = exc


def holding() -> bool:
    """Whether a temporary file is being created or the renames are running: a signal
    handler should then :func:`defer` its exception instead of raising it."""
    return _Held.depth > 0 and threading.current_thread() is threading.main_thread()


def defer(exc: BaseException) -> None:
    """Raise ``exc`` when the current :func:`_signals_held` block ends."""
    if _Held.pending is None:
        _Held.pending = exc


@contextlib.contextmanager
def _signals_held() -> Iterator[None]:
    """A block that signal handlers installed by the command line do not interrupt:
    their exception is raised when it ends, so a temporary file is always created
    and recorded, and the renames all done or all undone, before it propagates.
    (Masking the signals would not do: other threads, numpy's BLAS threads among
    them, would take them and Python would still run the handler here.)"""
    _Held.depth += 1
    try:
        yield
    finally:
        _Held.depth -= 1
        if _Held.depth == 0 and _Held.pending is not None:
            exc, _Held.pending = _Held.pending, None
            raise exc


def _folder(path: Path) -> Path:
    return path.parent if str(path.parent) else Path(".")


def _temp_beside(path: Path) -> Path:
    """A new empty file in ``path``'s folder, with a normal file's mode."""
    fd, tmp = tempfile.mkstemp(prefix=temp_prefix(), suffix=path.suffix[:16], dir=_folder(path))
    os.close(fd)
    os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes it private; give it a normal file's mode
    return Path(tmp)


@contextlib.contextmanager
def atomic_paths(paths: Sequence[str | os.PathLike]) -> Iterator[list[Path]]:
    """Yield one temporary path beside each of ``paths``; on success rename them all.

    ``paths[-1]`` is the main file and is renamed last; the others (companion
    files it refers to) before it. An existing target is kept under a
    temporary name until every rename has succeeded, and restored if one
    fails. On any exception (``BaseException``: interrupts too) every
    temporary file is removed and the targets are as they were.
    """
    targets = [Path(p) for p in paths]
    for folder in {_folder(t) for t in targets}:
        remove_stale(folder)
    temps: list[Path] = []
    try:
        for t in targets:
            with _signals_held():
                temps.append(_temp_beside(t))
        yield list(temps)
        with _signals_held():
            if _Held.received is not None:  # a signal came and its exception was lost
                raise _Held.received
            _commit(temps, targets)
    except BaseException:
        with _signals_held():
            for tmp in temps:
                with contextlib.suppress(OSError):
                    os.unlink(tmp)
        raise


def _commit(temps: list[Path], targets: list[Path]) -> None:
    """Rename ``temps`` onto ``targets`` in order, all or nothing."""
    backups: dict[Path, Path] = {}  # target -> a second name of the file it replaced
    done: list[Path] = []
    try:
        for tmp, target in zip(temps, targets):
            if len(targets) > 1 and target.exists():
                backups[target] = _backup(target)
            os.replace(tmp, target)
            done.append(target)
    except BaseException:
        for target in done:
            with contextlib.suppress(OSError):
                if target in backups:
                    os.replace(backups.pop(target), target)
                else:
                    os.unlink(target)
        for backup in backups.values():
            with contextlib.suppress(OSError):
                os.unlink(backup)
        raise
    for backup in backups.values():
        with contextlib.suppress(OSError):
            os.unlink(backup)


def _backup(target: Path) -> Path:
    """A second name (hard link) for ``target``, so it can be put back after a replace."""
    backup = _temp_beside(target)
    try:
        os.unlink(backup)
        os.link(target, backup)
    except OSError:  # no hard links here: a copy
        try:
            shutil.copy2(target, backup)
        except BaseException:
            with contextlib.suppress(OSError):
                os.unlink(backup)
            raise
    return backup


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; on success it is renamed to ``path``."""
    with atomic_paths([path]) as (tmp,):
        yield tmp


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def write_text_atomic(path: str | os.PathLike, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically; returns the path."""
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return Path(path)


def temp_bytes(folder: str | os.PathLike) -> int:
    """Bytes in this process's temporary files in ``folder`` now: how much of a write
    (:func:`atomic_paths`, by any writer) is on disk so far, for a progress display."""
    prefix, total = temp_prefix(), 0
    with os.scandir(os.fspath(folder)) as entries:
        for entry in entries:
            if entry.name.startswith(prefix):
                with contextlib.suppress(OSError):  # renamed or removed meanwhile
                    total += entry.stat(follow_symlinks=False).st_size
    return total
