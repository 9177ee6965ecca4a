"""The MAVLink log protocol, vehicle side: list, download and erase the onboard logs.

Served from a :class:`mavlink_bridge.tlog.TelemetryLog` (the logs are ``.tlog`` files), as
ArduPilot serves its dataflash logs (``GCS_MAVLINK::handle_log_message``), so that MAVProxy's
``log list`` / ``log download N`` and QGroundControl's log download work:

| request | answer |
| --- | --- |
| ``LOG_REQUEST_LIST`` (start, end; end 0xFFFF = the last) | one ``LOG_ENTRY`` per log in the range (id = the file's number, ``num_logs``, ``last_log_num``, ``time_utc`` its modification time, ``size``); with no logs one ``LOG_ENTRY`` of zeros, as ArduPilot |
| ``LOG_REQUEST_DATA`` (id, ofs, count) | ``LOG_DATA`` of 90 bytes from ``ofs`` until ``ofs + count`` or the size the log had at the request, at most 400 a second (a few per :meth:`LogServer.poll`); then, when the last one was full, one with ``count`` 0 (the end); an unknown id: one ``LOG_DATA`` with ``count`` 0 |
| ``LOG_REQUEST_END`` | the transfer stops |
| ``LOG_ERASE`` | every log but the one being written is deleted |

Requests are served in order: MAVProxy asks for the pieces it missed with a burst of up to 20
``LOG_REQUEST_DATA``, each of which is queued (a repeat of a queued one is dropped).
"""
from __future__ import annotations

import collections
import logging
import time
from dataclasses import dataclass
from typing import Callable, Optional

from .dialect import sailboat as mavlink
from .tlog import TelemetryLog, find_log

LOG_DATA_BYTES = 90                  # LOG_DATA.data
LIST_END = 0xFFFF                    # LOG_REQUEST_LIST.end: "the last log"
LOG_MESSAGE_TYPES = frozenset({"LOG_REQUEST_LIST", "LOG_REQUEST_DATA", "LOG_REQUEST_END",
                               "LOG_ERASE"})


@dataclass
class _Transfer:
    peer: tuple
    number: int
    path: str
    ofs: int
    end: int                         # exclusive
    sent_full_last: bool = False


class LogServer:
    """Answers the log messages (see the module docstring).

    Parameters
    ----------
    log : TelemetryLog
    send : callable
        ``send(peer, message)``: deliver a reply to ``peer`` (system, component).
    messages_per_poll : int
        At most this many ``LOG_DATA`` per :meth:`poll`.
    messages_per_s : float
        ``LOG_DATA`` per second at most (a token bucket on the ``now`` given to :meth:`poll`),
        default 400 (36 kB/s): a reader that falls behind loses datagrams, and MAVProxy takes
        the end marker for the end even with pieces missing (a 149 kB log sent at the loop's
        rate arrived 5 kB short).
    """

    def __init__(self, log: TelemetryLog, send: Callable, messages_per_poll: int = 10,
                 logger: Optional[logging.Logger] = None, messages_per_s: float = 400.0):
        if messages_per_s <= 0.0:
            raise ValueError(f"messages_per_s must be positive, got {messages_per_s!r}")
        self.log = log
        self._send = send
        self.messages_per_poll = int(messages_per_poll)
        self.messages_per_s = float(messages_per_s)
        self._tokens = float(self.messages_per_poll)
        self._last_poll: Optional[float] = None
        self._log = logger or logging.getLogger(__name__)
        self._queue: collections.deque = collections.deque()

    def handle_message(self, message, sender: tuple) -> None:
        mtype = message.get_type()
        if mtype == "LOG_REQUEST_LIST":
            self._list(int(message.start), int(message.end), sender)
        elif mtype == "LOG_REQUEST_DATA":
            self._request_data(int(message.id), int(message.ofs), int(message.count), sender)
        elif mtype == "LOG_REQUEST_END":
            self._queue.clear()
        elif mtype == "LOG_ERASE":
            self._queue.clear()
            self.log.erase()

    def _list(self, start: int, end: int, peer: tuple) -> None:
        logs = self.log.logs()
        if not logs:
            self._send(peer, mavlink.MAVLink_log_entry_message(0, 0, 0, 0, 0))
            return
        last = logs[-1].number
        if end == LIST_END or end > last:
            end = last
        for log in logs:
            if start <= log.number <= end:
                self._send(peer, mavlink.MAVLink_log_entry_message(
                    log.number, len(logs), last, int(log.mtime), log.size))

    def _request_data(self, number: int, ofs: int, count: int, peer: tuple) -> None:
        self.log.flush()                 # the log being written: what is in the buffer too
        log = find_log(self.log.logs(), number)
        if log is None or ofs >= log.size:
            self._send(peer, mavlink.MAVLink_log_data_message(
                number, ofs, 0, [0] * LOG_DATA_BYTES))
            return
        transfer = _Transfer(peer, number, log.path, ofs, min(log.size, ofs + count))
        if transfer not in self._queue:
            self._queue.append(transfer)

    def poll(self, now: Optional[float] = None) -> None:
        """Send the next pieces of the transfer in progress.

        Parameters
        ----------
        now : float, optional
            Monotonic time, s; default ``time.monotonic()``.
        """
        now = time.monotonic() if now is None else now
        if self._last_poll is not None:
            self._tokens = min(float(self.messages_per_poll),
                               self._tokens + (now - self._last_poll) * self.messages_per_s)
        self._last_poll = now
        if not self._queue:
            return
        allowed = int(self._tokens)
        if allowed <= 0:
            return
        tr = self._queue[0]
        try:
            with open(tr.path, "rb") as fh:
                fh.seek(tr.ofs)
                for _ in range(allowed):
                    if tr.ofs >= tr.end:
                        break
                    data = fh.read(min(LOG_DATA_BYTES, tr.end - tr.ofs))
                    if not data:
                        break
                    self._send(tr.peer, mavlink.MAVLink_log_data_message(
                        tr.number, tr.ofs, len(data),
                        list(data) + [0] * (LOG_DATA_BYTES - len(data))))
                    tr.ofs += len(data)
                    tr.sent_full_last = len(data) == LOG_DATA_BYTES
                    self._tokens -= 1.0
        except OSError as exc:
            self._log.error("log %d cannot be read: %s", tr.number, exc)
            self._queue.popleft()
            return
        if tr.ofs >= tr.end:
            if tr.sent_full_last:        # the reader cannot tell the end from a full piece
                self._send(tr.peer, mavlink.MAVLink_log_data_message(
                    tr.number, tr.ofs, 0, [0] * LOG_DATA_BYTES))
            self._queue.popleft()


__all__ = ["LOG_DATA_BYTES", "LOG_MESSAGE_TYPES", "LogServer", "TelemetryLog"]
