"""MAVLink telemetry logs (``.tlog``), written and rotated in a directory.

The format is pymavlink's (``mavutil``, ``mavlogdump.py``, MAVProxy and QGroundControl read it):
for each frame, its time as an 8-byte big-endian unsigned integer of microseconds since 1970,
then the frame's bytes as they went over the wire (MAVLink 1 or 2, signature included). Frames
of every link attached (:meth:`TelemetryLog.record` as a link's ``recorder``) go into the same
file, in the order they were sent or received.

``LOG_DATA`` frames are left out (a download would write the log into itself).

Files are named ``NNNNNNNN.tlog`` (8 digits) in the directory; each start opens the next number,
and a file that reaches ``max_bytes`` is closed and the next one opened; only the ``keep`` newest
files are kept. The number is the log's id in ``LOG_ENTRY`` (:mod:`mavlink_bridge.log_protocol`).
Writes are buffered and flushed at most every ``flush_s`` (and before a file is read for a
download), so a crash loses at most that much.
"""
from __future__ import annotations

import logging
import os
import re
import struct
import time
from dataclasses import dataclass
from typing import Callable, List, Optional

_NAME = re.compile(r"^(\d{8})\.tlog$")
#: LOG_DATA (120) frames are not logged: a download of the log would write itself into it.
_NOT_LOGGED = 120
_MAGIC_V2, _MAGIC_V1 = 0xFD, 0xFE
_STAMP = struct.Struct(">Q")
_log = logging.getLogger(__name__)


@dataclass(frozen=True)
class LogFile:
    """One log in the directory: its number (the ``LOG_ENTRY`` id), path, size (bytes) and
    last modification time (s since 1970)."""

    number: int
    path: str
    size: int
    mtime: float


class TelemetryLog:
    """A rotating ``.tlog`` writer (see the module docstring).

    Parameters
    ----------
    directory : str
        Created if missing.
    max_bytes : int
        A file is closed and the next opened once it holds at least this many bytes (> 0).
    keep : int
        How many files are kept, the current one included (>= 1); older ones are deleted.
    clock : callable
        Unix time, s (the frames' time stamps).
    flush_s : float
        Longest time written frames stay in the buffer, s.

    Raises
    ------
    ValueError
        For a non-positive ``max_bytes`` or ``keep``.
    OSError
        If the directory or the file cannot be created.
    """

    def __init__(self, directory: str, max_bytes: int, keep: int,
                 clock: Callable[[], float] = time.time, flush_s: float = 1.0):
        if max_bytes <= 0 or keep < 1:
            raise ValueError(f"tlog: max_bytes must be > 0 and keep >= 1, got {max_bytes}, {keep}")
        self.directory = directory
        self.max_bytes = int(max_bytes)
        self.keep = int(keep)
        self.frames = 0
        self.bytes_written = 0
        self._clock = clock
        self._flush_s = float(flush_s)
        self._fh = None
        self._size = 0
        self._last_flush = 0.0
        os.makedirs(directory, exist_ok=True)
        existing = self.logs()
        self._open(existing[-1].number + 1 if existing else 1)

    @property
    def current_number(self) -> int:
        return self._number

    def _open(self, number: int) -> None:
        self._number = number
        self._fh = open(os.path.join(self.directory, f"{number:08d}.tlog"), "ab")
        self._size = self._fh.tell()
        self._prune()

    def _prune(self) -> None:
        logs = self.logs()
        for old in logs[:max(0, len(logs) - self.keep)]:
            self._remove(old.path)

    def record(self, frame: bytes) -> None:
        """Append one frame with the time now (a link's ``recorder`` callback)."""
        fh = self._fh
        if fh is None or len(frame) < 10:
            return
        msgid = frame[7] | frame[8] << 8 | frame[9] << 16 if frame[0] == _MAGIC_V2 else frame[5]
        if msgid == _NOT_LOGGED:
            return
        now = self._clock()
        fh.write(_STAMP.pack(int(now * 1e6)))
        fh.write(frame)
        n = 8 + len(frame)
        self._size += n
        self.bytes_written += n
        self.frames += 1
        if self._size >= self.max_bytes:
            fh.close()
            self._open(self._number + 1)
        elif now - self._last_flush >= self._flush_s:
            self._last_flush = now
            fh.flush()

    def flush(self) -> None:
        if self._fh is not None:
            self._fh.flush()

    def logs(self) -> List[LogFile]:
        """The logs in the directory, oldest (lowest number) first."""
        out = []
        try:
            names = os.listdir(self.directory)
        except OSError:
            return out
        for name in names:
            found = _NAME.match(name)
            if not found:
                continue
            path = os.path.join(self.directory, name)
            try:
                st = os.stat(path)
            except OSError:
                continue
            out.append(LogFile(int(found.group(1)), path, st.st_size, st.st_mtime))
        return sorted(out, key=lambda log: log.number)

    def erase(self) -> int:
        """Delete every log but the one being written (``LOG_ERASE``); how many were deleted."""
        deleted = 0
        for log in self.logs():
            if log.number != self._number and self._remove(log.path):
                deleted += 1
        return deleted

    @staticmethod
    def _remove(path: str) -> bool:
        """Delete one log file; whether this call deleted it. A file that cannot be deleted
        (permissions, a read-only medium) is kept and said in the log: logging goes on."""
        try:
            os.remove(path)
        except FileNotFoundError:
            return False                # already gone (another process, the user)
        except OSError as exc:
            _log.warning("onboard log: could not delete %s (%s); it is kept", path, exc)
            return False
        return True

    def close(self) -> None:
        if self._fh is not None:
            self._fh.close()
            self._fh = None


def find_log(logs: List[LogFile], number: int) -> Optional[LogFile]:
    """The log of ``number`` among ``logs``, or None."""
    return next((log for log in logs if log.number == number), None)
