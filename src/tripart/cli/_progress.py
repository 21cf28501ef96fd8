"""Phase lines and a progress bar on stderr, and signals turned into a clean exit.

:class:`Phases` prints one line per phase of a long command (read, refine
level k, write) with sizes and seconds, flushed as soon as the phase ends, so
a batch log shows where the time went; on a terminal a progress bar over the
phases shows which one is running. ``quiet`` silences both.

:func:`signals_as_exceptions` makes every catchable termination signal
(SIGTERM, SIGHUP, SIGQUIT, SIGUSR1, SIGUSR2, SIGALRM, SIGXCPU, ...) raise
:class:`Terminated` in the main thread, like SIGINT raises
``KeyboardInterrupt``: the ``finally`` blocks of the file writers run and
remove their temporary files, and the command exits with ``128 + signal``.
A second signal during that cleanup is ignored, and a signal that comes while
a temporary file is created or the files are renamed takes effect right after.
Signals set to be ignored (``nohup``) stay ignored.
"""

from __future__ import annotations

import contextlib
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterator

from ..io import atomic as _files
from ..io.atomic import TERMINATING

class Terminated(BaseException):
    """The process got a termination signal (a ``BaseException``, like
    ``KeyboardInterrupt``, so that no ``except Exception`` swallows it)."""

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


@contextlib.contextmanager
def signals_as_exceptions() -> Iterator[None]:
    """Within the block, a termination signal raises :class:`Terminated` once."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    fired: list[int] = []

    def handler(signum, frame):
        if fired:  # already unwinding: let the cleanup finish
            return
        fired.append(signum)
        exc = KeyboardInterrupt() if signum == signal.SIGINT else Terminated(signum)
        _files.received(exc)
        if _files.holding():  # creating a temporary file or renaming: raise right after
            _files.defer(exc)
            return
        raise exc

    def unraisable(info) -> None:  # our own signal's exception, lost in a callback
        if not isinstance(info.exc_value, (KeyboardInterrupt, Terminated)):
            hook(info)

    hook, sys.unraisablehook = sys.unraisablehook, unraisable
    previous = {}
    for s in (signal.SIGINT, *TERMINATING):
        with contextlib.suppress(OSError, ValueError):
            old = signal.getsignal(s)
            if old is signal.SIG_IGN:
                continue
            previous[s] = old
            signal.signal(s, handler)
    try:
        yield
    finally:
        _files.received(None)
        sys.unraisablehook = hook
        for s, old in previous.items():
            with contextlib.suppress(OSError, ValueError, TypeError):
                signal.signal(s, old if old is not None else signal.SIG_DFL)
    if fired:  # the block ended normally although a signal came: its exception was lost
        raise KeyboardInterrupt() if fired[0] == signal.SIGINT else Terminated(fired[0])


def human_bytes(n: float) -> str:
    """Bytes in binary units (KiB, MiB, GiB), the one unit style of every message."""
    for unit in ("B", "KiB", "MiB", "GiB"):
        if n < 1024 or unit == "GiB":
            return f"{n:.0f} {unit}" if unit == "B" else f"{n:.1f} {unit}"
        n /= 1024
    return f"{n:.1f} GiB"  # pragma: no cover


#: seconds between updates of the bar within a phase (on a terminal)
TICK = 0.5


class Phases:
    """Phase lines ``tripart COMMAND: PHASE: DETAILS (S s)`` on stderr, and a bar.

    ``lines``: print the phase lines (``False`` for small jobs, where they are
    noise); ``quiet``: print nothing. The bar shows only on a terminal (stderr a
    tty), and moves within a phase: every ``tick`` seconds (:data:`TICK`) a thread
    shows the seconds the phase has run and, for a phase given ``watch`` (the
    write), the bytes ``watch()`` counts so far. Off a terminal there is no bar and
    no carriage return: one line per phase, as it ends.
    """

    def __init__(self, command: str, total: int, lines: bool = True, quiet: bool = False,
                 tick: float | None = None):  # fmt: skip
        self.command = command
        self.lines = lines and not quiet
        self.times: dict[str, float] = {}
        self.tick = TICK if tick is None else tick
        #: set after each update of the bar within a phase (tests wait for it)
        self.ticked = threading.Event()
        self._bar = None
        self._lock = threading.Lock()  # a tick and the end of its phase, one at a time
        self._running: tuple[str, float, threading.Event, bool] | None = None
        if not quiet and sys.stderr.isatty():
            from tqdm import tqdm

            self._bar = tqdm(total=total, file=sys.stderr, leave=False, unit="phase",
                             bar_format="{desc} {n_fmt}/{total_fmt} phases |{bar}| "
                             "[{elapsed}{postfix}]")  # fmt: skip

    def start(self, name: str, watch: Callable[[], int] | None = None,
              line: bool = True) -> None:  # fmt: skip
        """Begin phase ``name`` (ending the one running, if any); ``watch``: bytes
        written so far, shown on the bar; ``line=False``: a step shown on the bar
        only (no line, no time, not counted), such as a quality summary."""
        if self._running is not None:
            self.end()
        stop = threading.Event()
        self._running = (name, time.perf_counter(), stop, line)
        if self._bar is not None:
            self._bar.set_description_str(f"{self.command}: {name}", refresh=False)
            self._bar.set_postfix_str("", refresh=True)
            threading.Thread(target=self._ticks, args=(name, watch, stop), daemon=True,
                             name=f"tripart {name} progress").start()  # fmt: skip

    def _ticks(self, name: str, watch: Callable[[], int] | None, stop: threading.Event) -> None:
        begun = time.perf_counter()
        while not stop.wait(self.tick):
            seconds = time.perf_counter() - begun
            text = f"{seconds:.{1 if seconds < 10 else 0}f} s in this phase"
            if watch is not None:
                with contextlib.suppress(OSError):
                    text += f", {human_bytes(watch())} so far"
            with self._lock:
                if stop.is_set() or self._bar is None:
                    return
                self._bar.set_postfix_str(text)
            self.ticked.set()

    def end(self, details: str = "") -> None:
        """End the running phase; its line ``... : DETAILS (S s)`` on stderr."""
        if self._running is None:
            return
        name, begun, stop, line = self._running
        self._running = None
        with self._lock:
            stop.set()
        if not line:
            return
        seconds = time.perf_counter() - begun
        self.times[name] = round(seconds, 4)
        text = f"tripart {self.command}: {name}: {details} ({seconds:.2f} s)"
        if self._bar is not None:
            self._bar.set_postfix_str("", refresh=False)
            self._bar.update(1)
            if self.lines:
                self._bar.write(text, file=sys.stderr)
        elif self.lines:
            print(text, file=sys.stderr, flush=True)

    @contextlib.contextmanager
    def phase(self, name: str, watch: Callable[[], int] | None = None,
              line: bool = True) -> Iterator[list[str]]:  # fmt: skip
        """Time the block (see :meth:`start`); the details it appends to the yielded
        list go in its line. An exception ends it without a line."""
        details: list[str] = []
        self.start(name, watch, line)
        try:
            yield details
        except BaseException:
            self._stop()
            raise
        self.end("; ".join(details))

    def _stop(self) -> None:
        """Stop the running phase's updates, without a line."""
        if self._running is not None:
            with self._lock:
                self._running[2].set()
            self._running = None

    def close(self) -> None:
        self._stop()
        if self._bar is not None:
            self._bar.close()
            self._bar = None


class Pieces:
    """Progress over the pieces of a block refinement: a bar of pieces done on a terminal,
    else (with ``lines``) a line ``tripart COMMAND: pieces K/N (S s)`` at every tenth of
    them; ``quiet``: nothing. Call it with ``(done, total)`` as each piece is written."""

    def __init__(self, command: str, total: int, lines: bool = True, quiet: bool = False):
        self.command, self.total = command, total
        self.lines = lines and not quiet
        self.start = time.perf_counter()
        self._next = 0
        self._bar = None
        if not quiet and sys.stderr.isatty():
            from tqdm import tqdm

            self._bar = tqdm(total=total, file=sys.stderr, leave=False, unit="piece",
                             desc=f"{command}: pieces")  # fmt: skip

    def __call__(self, done: int, total: int) -> None:
        if self._bar is not None:
            self._bar.update(done - self._bar.n)
        elif self.lines and (done >= self._next or done == total):
            seconds = time.perf_counter() - self.start
            print(f"tripart {self.command}: pieces {done}/{total} ({seconds:.2f} s)",
                  file=sys.stderr, flush=True)  # fmt: skip
            self._next = done + max(1, total // 10)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()
