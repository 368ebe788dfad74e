"""Stopping a run on request: SIGINT (Ctrl-C), SIGTERM and SIGHUP.

The first signal asks the run to stop at the end of the current output interval, with a final
dump at an output time (so a restart from it continues bit for bit as the uninterrupted run
would). A second signal asks it to stop now: the core's evolution polls an interrupt flag
(integrate/evolve.f90) and returns within one step.

Python runs its signal handlers only between bytecodes, so not while the main thread is inside
the core. The core releases the GIL (f2py ``threadsafe``), and Python's C-level handler writes
every signal's number to the wake-up file descriptor as it arrives (``signal.set_wakeup_fd``);
a watcher thread reading that descriptor counts the signals and sets the flag on the second.
"""

from __future__ import annotations

import os
import signal
import threading

import numpy as np

from grsph.core import no_interrupt

SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)


class StopRequests:
    """Context manager catching SIGNALS for a run. ``first`` names the first signal received;
    ``interrupt`` is the core's flag, set on the second."""

    def __init__(self) -> None:
        self.first: str | None = None
        self.count = 0
        self.interrupt: np.ndarray = no_interrupt()
        self._lock = threading.Lock()
        self._old: dict = {}

    @property
    def now(self) -> bool:
        """True once a second signal asked the run to stop at once."""
        return bool(self.interrupt[0])

    def _received(self, signum: int) -> None:
        with self._lock:
            self.count += 1
            if self.first is None:
                self.first = signal.Signals(signum).name
            if self.count >= 2:
                self.interrupt[0] = 1

    def _handler(self, signum, frame) -> None:
        # Python's handler runs in the main thread, between bytecodes: the watcher counts the
        # signal; this only makes sure its name is there when the loop next looks
        if self.first is None:
            self.first = signal.Signals(signum).name

    def _watch(self) -> None:
        while True:
            data = os.read(self._rfd, 64)
            for signum in data:
                if signum == 0:  # our own end-of-run byte
                    return
                self._received(signum)

    def __enter__(self) -> StopRequests:
        self._active = threading.current_thread() is threading.main_thread()
        if (
            not self._active
        ):  # signals reach the main thread only: a run in another one ignores them
            return self
        self._rfd, self._wfd = os.pipe()
        os.set_blocking(self._wfd, False)
        self._old_wakeup = signal.set_wakeup_fd(self._wfd, warn_on_full_buffer=False)
        self._old = {s: signal.signal(s, self._handler) for s in SIGNALS}
        # the run writes files whose size a limit (ulimit -f) may cap: without this, reaching the
        # limit kills the process (SIGXFSZ) instead of failing the write with a message
        self._old[signal.SIGXFSZ] = signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        self._thread = threading.Thread(target=self._watch, name="grsph-signals", daemon=True)
        self._thread.start()
        return self

    def __exit__(self, *exc) -> None:
        if not self._active:
            return
        for s, h in self._old.items():
            signal.signal(s, h)
        signal.set_wakeup_fd(self._old_wakeup)
        os.set_blocking(self._wfd, True)
        os.write(self._wfd, b"\0")
        self._thread.join()
        os.close(self._rfd)
        os.close(self._wfd)
