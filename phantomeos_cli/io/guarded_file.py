"""The file object libhdf5 writes an HDF5 output through (:class:`GuardedFile`, h5py's 'fileobj' driver):
a failed write or a signal's exception is held back from libhdf5 and raised by the writer afterwards."""
from __future__ import annotations

import io
import os
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from typing_extensions import Buffer  # collections.abc.Buffer from Python 3.12 on


class GuardedFile(io.RawIOBase):
    """The temporary file an HDF5 output is written to, handed to h5py as a Python file object
    (h5py's 'fileobj' driver).  libhdf5 does not survive a failed write: after 'No space left on
    device' its close fails and the process segfaults on exit (h5py issue 914, a libhdf5 bug), so
    every write error is caught here and never reaches libhdf5: the first one is kept
    (:attr:`failed`), the bytes of that and every later write are held in memory (so reads of them
    stay consistent), and the writer stops at its next check and removes the file.  Exceptions
    raised by signal handlers while libhdf5 is calling us (Ctrl-C, SIGTERM) are held the same way
    (:attr:`pending`) and raised by the writer once libhdf5 has returned."""

    def __init__(self, path):
        super().__init__()
        self.path = str(path)
        self.fd = os.open(self.path, os.O_RDWR | getattr(os, "O_CLOEXEC", 0))
        self.pos = 0
        self.size = 0  # logical end of file (what libhdf5 sees), preallocated space aside
        self.failed = None  # the first OSError of a write
        self.pending = None  # a BaseException raised by a signal handler inside a callback
        self._held = []  # (offset, bytes) written after a failure, newest last

    # --- io.RawIOBase
    def readable(self) -> bool:
        return True

    def writable(self) -> bool:
        return True

    def seekable(self) -> bool:
        return True

    def _guarded(self, func, *args):
        while True:
            try:
                return func(*args)
            except OSError:
                raise
            except BaseException as exc:  # noqa: BLE001 - a signal handler's exception; redo the (idempotent) call
                if self.pending is None:
                    self.pending = exc

    def seek(self, offset: int, whence: int = 0) -> int:
        def go():
            if whence == 0:
                self.pos = offset
            elif whence == 1:
                self.pos += offset
            else:
                self.pos = self.size + offset
            return self.pos
        return self._guarded(go)

    def tell(self) -> int:
        return self.pos

    def _pread_into(self, view, at):
        got = 0
        while got < len(view):
            n = os.preadv(self.fd, [view[got:]], at + got)
            if n <= 0:
                break
            got += n
        return got

    def readinto(self, b: Buffer) -> int:
        view = memoryview(b).cast("B")
        at = self.pos

        def go():
            n = min(len(view), max(self.size - at, 0))
            try:
                got = self._pread_into(view[:n], at)
            except OSError as exc:
                self.failed = self.failed or exc
                got = 0
            view[got:] = bytes(len(view) - got)  # past the end reads as zeros, as libhdf5's own driver does
            for off, data in self._held:  # bytes held after a failed write win
                a, z = max(off, at), min(off + len(data), at + len(view))
                if a < z:
                    view[a - at:z - at] = data[a - off:z - off]
            self.pos = at + len(view)
            return len(view)
        return self._guarded(go)

    def write(self, b: Buffer) -> int:
        data = memoryview(b).cast("B")
        at = self.pos

        def go():
            if self.failed is None:
                done = 0
                try:
                    while done < len(data):
                        n = os.pwrite(self.fd, data[done:], at + done)
                        if n <= 0:
                            raise OSError(28, "No space left on device")
                        done += n
                except OSError as exc:
                    self.failed = exc
            if self.failed is not None:
                self._held.append((at, bytes(data)))
            self.pos = at + len(data)
            self.size = max(self.size, self.pos)
            return len(data)
        return self._guarded(go)

    def truncate(self, size: int | None = None) -> int:
        size = self.pos if size is None else int(size)

        def go():
            self.size = size
            return size
        return self._guarded(go)

    def flush(self) -> None:
        pass

    def finish(self) -> None:
        """Cut the file to what libhdf5 wrote (preallocated space beyond it released); fsync-free."""
        if self.failed is None:
            try:
                os.ftruncate(self.fd, self.size)
            except OSError as exc:
                self.failed = exc

    def close(self) -> None:
        if self.fd is not None:
            try:
                os.close(self.fd)
            except OSError as exc:
                self.failed = self.failed or exc
            self.fd = None
        super().close()
