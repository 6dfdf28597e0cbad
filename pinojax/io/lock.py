"""One writer per run folder: an exclusive OS file lock on `<run>/.lock`.

A new run, a resume and `show` (which writes videos and replays) take the lock before they
write anything and give it back when they end; the operating system releases it when the process
dies, however it dies, so a lock left by a killed process never blocks the next one. The file
holds the holder's pid, for the message a second writer gets; it is removed on release, so a
finished run folder holds no trace of it. It is never opened through a link: a link at its name
is replaced by a file of its own.

POSIX `flock` (Linux, macOS); where `fcntl` is missing (Windows) the lock is a no-op.
"""

from __future__ import annotations

import errno
import os
from pathlib import Path

try:
    import fcntl
except ImportError:  # pragma: no cover - not POSIX
    fcntl = None

LOCK = ".lock"


class RunFolderBusy(OSError):
    """Another process holds the run folder's lock (one line, naming its pid)."""


class RunFolderLock:
    """The exclusive lock of the run folder `folder` (a context manager, or acquire/release)."""

    def __init__(self, folder):
        self.folder = Path(folder)
        self.path = self.folder / LOCK
        self._fd: int | None = None

    @property
    def held(self) -> bool:
        return self._fd is not None

    def acquire(self) -> "RunFolderLock":
        """Take the lock without waiting; RunFolderBusy if another process holds it."""
        if fcntl is None or self._fd is not None:
            return self
        while True:
            fd = self._open()
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError as error:
                holder = _read_pid(fd)
                os.close(fd)
                if error.errno not in (errno.EWOULDBLOCK, errno.EAGAIN, errno.EACCES):
                    raise
                raise RunFolderBusy(
                    f"{self.folder} is in use by process {holder or '(unknown)'} (a run, resume "
                    "or show writing it); wait for it to end") from None
            # The holder before us may have removed the file after we opened it: then our lock
            # is on a file nobody else will see, and we take the lock of the file now there.
            try:
                same = os.fstat(fd).st_ino == os.stat(self.path).st_ino
            except FileNotFoundError:
                same = False
            if same:
                break
            os.close(fd)
        os.ftruncate(fd, 0)
        os.write(fd, f"{os.getpid()}\n".encode())
        self._fd = fd
        return self

    def _open(self) -> int:
        """A descriptor of the lock file, never through a link: a link at its name, or a
        name with another link to its file (a hard link), is replaced by a file of its own,
        so that the pid is never written into a file outside the folder."""
        for _ in range(100):
            try:
                fd = os.open(self.path, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW, 0o644)
            except OSError as error:
                if error.errno != errno.ELOOP:
                    raise
                self.path.unlink(missing_ok=True)  # a symbolic link: removed as a link
                continue
            if os.fstat(fd).st_nlink <= 1:
                return fd
            os.close(fd)
            self.path.unlink(missing_ok=True)
        raise OSError(f"cannot create the lock file {self.path}")

    def release(self) -> None:
        """Give the lock back and remove the lock file (a no-op when not held)."""
        if self._fd is None:
            return
        try:
            self.path.unlink(missing_ok=True)
        except OSError:
            pass
        os.close(self._fd)  # closing the descriptor releases the flock
        self._fd = None

    def __enter__(self) -> "RunFolderLock":
        return self.acquire()

    def __exit__(self, *exc) -> None:
        self.release()


def _read_pid(fd: int) -> int | None:
    try:
        text = os.pread(fd, 32, 0).decode().strip()
        return int(text) if text else None
    except (OSError, ValueError):
        return None

