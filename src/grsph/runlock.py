"""One run per output prefix: the lock file ``PREFIX.lock``.

grsph-run holds an exclusive ``flock`` on ``PREFIX.lock`` for as long as it writes dumps and the
``.ev`` of that prefix, and writes its pid, host, start time and ``.in`` file into it, so that a
second run on the same prefix can name the first. The kernel drops a ``flock`` when its process
dies, however it dies (kill -9 included), so a lock file left behind by a dead run is recognised
as stale: it is taken over and reported, never obeyed. The file is removed when the run ends.
"""

from __future__ import annotations

import datetime
import errno
import fcntl
import os
import socket
from pathlib import Path


class LockError(RuntimeError):
    """The output prefix is in use by another run (or its lock file cannot be made)."""


class PrefixLock:
    """Context manager: hold ``PREFIX.lock`` for the duration of a run. ``stale`` is the text of a
    lock file a dead run left behind (taken over), or None."""

    def __init__(self, prefix: Path, infile: Path):
        self.path = prefix.with_name(prefix.name + ".lock")
        self.infile = infile
        self.stale: str | None = None
        #: why the prefix could not be locked on this file system (None: it is locked)
        self.unlocked: str | None = None
        self._fd: int | None = None

    def __enter__(self) -> PrefixLock:
        while True:  # retry if the holder removed the file between our open and our flock
            try:
                fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
            except OSError as exc:
                raise LockError(
                    f"{self.path}: cannot create the run's lock file ({exc.strerror})"
                ) from exc
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError as exc:
                if exc.errno not in (errno.EAGAIN, errno.EWOULDBLOCK, errno.EACCES):
                    # a file system without locks (some network mounts): run, and say so
                    self.unlocked = os.strerror(exc.errno or 0)
                    break
                owner = os.read(fd, 4096).decode(errors="replace").strip() or "another process"
                os.close(fd)
                raise LockError(
                    f"{self.path}: another run is writing this output prefix ({owner}); wait for it "
                    f"to end, or give this run another &run dumpfile prefix"
                ) from None
            if _same_file(fd, self.path):
                break
            os.close(fd)
        left = os.read(fd, 4096).decode(errors="replace").strip()
        self.stale = (left or None) if self.unlocked is None else None  # unlocked: cannot tell
        stamp = datetime.datetime.now().isoformat(timespec="seconds")
        text = f"grsph-run pid {os.getpid()} on {socket.gethostname()} since {stamp}, {self.infile}"
        os.ftruncate(fd, 0)
        os.pwrite(fd, text.encode() + b"\n", 0)
        self._fd = fd
        return self

    def __exit__(self, *exc) -> None:
        if self._fd is not None:
            try:
                self.path.unlink()
            except OSError:
                pass  # the directory became read-only or was removed: the flock still ends below
            os.close(self._fd)
            self._fd = None


def _same_file(fd: int, path: Path) -> bool:
    """True if ``path`` still names the open file ``fd`` (not removed or replaced meanwhile)."""
    try:
        st = path.stat()
    except FileNotFoundError:
        return False
    fst = os.fstat(fd)
    return (st.st_dev, st.st_ino) == (fst.st_dev, fst.st_ino)
