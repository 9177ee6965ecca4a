"""The MAVLink parameter protocol, vehicle side: :class:`ParamServer`.

A transport-agnostic state machine. It is fed received pymavlink messages with their sender's
``(system id, component id)`` and the current monotonic time, and returns the messages to send as
:class:`Outgoing` records addressed to a peer; a ``broadcast`` callback carries the one message
every ground station must see (the new value after a successful ``PARAM_SET``). It serves any
object with the :class:`ParameterSource` interface (``autopilot.parameters.ParameterStore`` is
one) and imports nothing from the rest of the project.

It follows the MAVLink parameter protocol (mavlink.io, "Parameter Protocol"; ``common.xml``
messages ``PARAM_REQUEST_LIST`` 21, ``PARAM_REQUEST_READ`` 20, ``PARAM_SET`` 23,
``PARAM_VALUE`` 22, ``PARAM_ERROR`` 345). Behaviour per case (``docs/parameters.md`` has the
full table and the reasons):

| request | answer |
| --- | --- |
| ``PARAM_REQUEST_LIST`` | every parameter as ``PARAM_VALUE`` (``param_count``, ``param_index`` 0..n-1, in index order), paced by :meth:`ParamServer.poll`; a repeat restarts that sender's stream; streams of several senders interleave (at most ``max_streams``, the oldest dropped) |
| ``PARAM_REQUEST_READ`` by name (index -1) or by index | ``PARAM_VALUE`` of that parameter, with its real index |
| read of an unknown name or index | no ``PARAM_VALUE``; ``PARAM_ERROR`` ``MAV_PARAM_ERROR_DOES_NOT_EXIST`` (and a rate-limited ``STATUSTEXT``) |
| ``PARAM_SET`` valid name, finite value in range | stored and persisted; ``PARAM_VALUE`` with the stored value to the sender and, if the value changed, broadcast to the other ground stations |
| ``PARAM_SET`` NaN, +-inf, out of range | nothing changes; ``PARAM_ERROR`` ``MAV_PARAM_ERROR_VALUE_OUT_OF_RANGE``, then ``PARAM_VALUE`` with the current value |
| ``PARAM_SET`` valid but the store cannot persist it | nothing changes; ``PARAM_VALUE`` with the current value and a ``STATUSTEXT`` (no ``MAV_PARAM_ERROR`` code fits) |
| ``PARAM_SET`` unknown name | nothing changes; ``PARAM_ERROR`` ``MAV_PARAM_ERROR_DOES_NOT_EXIST``, no ``PARAM_VALUE`` |
| target system not this one (nor 0), target component not this one (nor 0), or sent from this vehicle's own ids | ignored, counted in ``ignored`` |

``PARAM_ERROR`` is sent only if the dialect module has it (pymavlink 2.4.50's ardupilotmega
does); with an older one the server answers as ArduPilot does: silence for an unknown name, the
current value for a refused one. Every refusal is counted in :attr:`ParamServer.rejected` by
reason.

Values are REAL32 on the wire (``MAV_PARAM_TYPE_REAL32`` in every ``PARAM_VALUE``), integer
parameters included, as ArduPilot sends them (a C cast, not the byte-wise encoding PX4 uses).
``param_type`` of a received ``PARAM_SET`` is ignored and ``param_value`` read as a float, as
ArduPilot does. A received float32 is converted to the decimal with the fewest significant
digits that maps to the same float32 (``0.1f`` = 0.100000001490116... becomes 0.1) before it
is validated and stored, so a bound such as 0.3 can be set exactly and a value read and written
back is unchanged. The store rounds integer parameters.
"""
from __future__ import annotations

import collections
import logging
import math
import struct
from dataclasses import dataclass
from typing import Any, Callable, Optional, Protocol, Sequence

from pymavlink.dialects.v20 import ardupilotmega as _ardupilotmega
from .dialect.sailboat import (  # MAVLink numbers: the dialect is their one source
    MAV_PARAM_TYPE_REAL32, MAV_PARAM_ERROR_DOES_NOT_EXIST, MAV_PARAM_ERROR_VALUE_OUT_OF_RANGE,
    MAV_SEVERITY_WARNING)

Sender = tuple  # (system id, component id) of a MAVLink peer

# common.xml numbers used here.
PARAM_ID_LEN = 16
"""Width of ``param_id``: names of 16 characters have no NUL terminator."""
STATUSTEXT_MAX_CHARS = 50

# Reasons counted in ParamServer.rejected (the first five are the store's own reasons).
UNKNOWN_NAME = "unknown_name"
NOT_FINITE = "not_finite"
OUT_OF_RANGE = "out_of_range"
STORAGE_ERROR = "storage_error"
NOT_A_NUMBER = "not_a_number"
UNKNOWN_INDEX = "unknown_index"

_ERROR_CODES = {
    UNKNOWN_NAME: MAV_PARAM_ERROR_DOES_NOT_EXIST,
    UNKNOWN_INDEX: MAV_PARAM_ERROR_DOES_NOT_EXIST,
    NOT_FINITE: MAV_PARAM_ERROR_VALUE_OUT_OF_RANGE,
    OUT_OF_RANGE: MAV_PARAM_ERROR_VALUE_OUT_OF_RANGE,
    NOT_A_NUMBER: MAV_PARAM_ERROR_VALUE_OUT_OF_RANGE,
}
_REASON_TEXT = {
    UNKNOWN_NAME: "no such parameter",
    UNKNOWN_INDEX: "no such parameter",
    NOT_FINITE: "value not finite, unchanged",
    OUT_OF_RANGE: "value out of range, unchanged",
    NOT_A_NUMBER: "value not a number, unchanged",
    STORAGE_ERROR: "cannot save, unchanged",
}


class ParameterSource(Protocol):
    """What :class:`ParamServer` needs from a parameter store.

    The set of names must not change while the server runs (the protocol requires an invariant
    parameter table; ``param_count`` and indices rely on it).
    """

    def names(self) -> Sequence[str]:
        """Every name, in index order."""

    def count(self) -> int:
        """Number of parameters (at most 65535)."""

    def index_of(self, name: str) -> Optional[int]:
        """Index of ``name``, or None if unknown."""

    def name_at(self, index: int) -> str:
        """Name at ``index``; IndexError outside 0 .. count-1."""

    def get(self, name: str) -> float:
        """Current value; KeyError if unknown."""

    def set(self, name: str, value: float) -> tuple:
        """``(ok, reason)``: ok True if the value is now stored (``reason`` "changed" or
        "unchanged"), else False and the reason (``unknown_name``, ``not_finite``,
        ``out_of_range``, ``storage_error``, ...)."""


@dataclass(frozen=True)
class Outgoing:
    """A message to send and the peer it answers: send it on the link ``destination`` was
    heard on (``PARAM_VALUE`` and ``STATUSTEXT`` carry no target fields; ``PARAM_ERROR``
    carries ``destination`` as its target)."""

    destination: Sender
    message: Any


@dataclass(frozen=True)
class ListPacing:
    """How fast a ``PARAM_REQUEST_LIST`` is answered: a token bucket over :meth:`ParamServer.poll`.

    The spec asks for a pause after each value so the list uses only part of the link
    ("30 - 50 percent of the bandwidth is reasonable"); ArduPilot caps it at 30 % and at most 5
    values per pass on links without flow control.
    """

    # Most PARAM_VALUEs of list streams per poll() call (the bucket size); >= 1. 10 at a 20 Hz
    # loop sends 100 parameters in 0.5 s.
    per_poll: int = 10
    # Long-run rate of list PARAM_VALUEs, all streams together, 1/s; > 0. 200/s of a 37-byte
    # frame (MAVLink 2, 25-byte payload + 12 header/CRC) is 7.4 kB/s, a fraction of any UDP link.
    rate_hz: float = 200.0
    # Most list streams in progress at once (distinct requesters); >= 1. A request beyond it
    # drops the oldest stream (that requester re-requests on its timeout), so requests with
    # forged sender ids cannot pile up state; the total rate stays rate_hz whatever the number.
    max_streams: int = 8

    def __post_init__(self):
        if not (isinstance(self.per_poll, int) and self.per_poll >= 1
                and math.isfinite(self.rate_hz) and self.rate_hz > 0
                and isinstance(self.max_streams, int) and self.max_streams >= 1):
            raise ValueError(f"invalid list pacing {self}")


@dataclass
class _ListStream:
    """A list transfer in progress for one requester."""

    next_index: int
    count: int


def float32(value: float) -> float:
    """``value`` rounded to IEEE 754 binary32; NaN and +-inf pass through, magnitudes above the
    largest float32 become +-inf."""
    if not math.isfinite(value):
        return value
    try:
        return struct.unpack("<f", struct.pack("<f", value))[0]
    except OverflowError:
        return math.copysign(math.inf, value)


def shortest_decimal(single: float) -> float:
    """The float with the fewest significant digits (1-9) whose float32 is ``float32(single)``.

    ``shortest_decimal(float32(0.1)) == 0.1``; NaN and +-inf are returned unchanged.
    """
    single = float32(single)
    if not math.isfinite(single):
        return single
    for digits in range(1, 10):  # 9 significant digits always identify a binary32
        candidate = float(f"{single:.{digits}g}")
        if float32(candidate) == single:
            return candidate
    return single


def decode_param_id(raw) -> str:
    """The parameter name in a ``param_id`` field: up to the first NUL, at most 16 characters
    (a 16-character name has no terminator). Accepts pymavlink's decoded str or raw bytes."""
    if isinstance(raw, (bytes, bytearray)):
        raw = bytes(raw).split(b"\x00", 1)[0].decode("ascii", errors="replace")
    text = str(raw).split("\x00", 1)[0]
    return text[:PARAM_ID_LEN]


def encode_param_id(name: str) -> bytes:
    """A name as ``param_id`` bytes: ASCII (others as ``?``), at most 16 bytes, no terminator
    needed (pymavlink pads shorter ones with NULs)."""
    return name.encode("ascii", errors="replace")[:PARAM_ID_LEN]


def _printable(name: str) -> str:
    return "".join(c if " " <= c <= "~" else "?" for c in name)


class ParamServer:
    """Vehicle side of the MAVLink parameter protocol.

    Parameters
    ----------
    store : ParameterSource
        The parameters (e.g. ``autopilot.parameters.ParameterStore``).
    system_id, component_id : int
        This vehicle's ids: requests are handled when ``target_system`` is this system or 0
        (broadcast, as MAVLink routing defines) and ``target_component`` this component or 0
        (``MAV_COMP_ID_ALL``, which QGroundControl sends); messages from these same ids (our own
        echo) are ignored.
    broadcast : callable, optional
        ``broadcast(message, exclude)``: send ``message`` to every ground station except the
        peer ``exclude`` (which gets its own copy through the returned :class:`Outgoing`).
        Called with the new ``PARAM_VALUE`` after a ``PARAM_SET`` changed a value, and by
        :meth:`notify_changed` (``exclude`` None then). Without it, only the requester hears of
        a change.
    pacing : ListPacing
        Rate of list streams.
    statustext : bool
        Also answer a refusal with a ``STATUSTEXT`` warning to the requester (the spec's advice
        for an unknown name; ArduPilot's "Param write denied"), at most one per
        ``statustext_interval_s``; the suppressed ones are counted in ``statustext_suppressed``.
    statustext_interval_s : float
        Shortest time between two such warnings, s.
    dialect : module, optional
        pymavlink dialect module for the message classes (default
        ``pymavlink.dialects.v20.ardupilotmega``); ``PARAM_ERROR`` is used if it has it.
    logger : logging.Logger, optional

    Notes
    -----
    The server never reads a clock: entry points take ``now``, a monotonic time (s). Call
    :meth:`poll` every loop; it returns the next paced list values. Not thread-safe: call it
    from one thread.
    """

    HANDLED_TYPES = frozenset({"PARAM_REQUEST_LIST", "PARAM_REQUEST_READ", "PARAM_SET"})

    def __init__(self, store: ParameterSource, system_id: int = 1, component_id: int = 1,
                 broadcast: Optional[Callable[[Any, Optional[Sender]], None]] = None,
                 pacing: ListPacing = ListPacing(), statustext: bool = True,
                 statustext_interval_s: float = 1.0, dialect=None,
                 logger: Optional[logging.Logger] = None):
        self.store = store
        self.system_id = int(system_id)
        self.component_id = int(component_id)
        self.broadcast = broadcast
        self.pacing = pacing
        self.statustext = statustext
        self.statustext_interval_s = float(statustext_interval_s)
        self._mav = dialect or _ardupilotmega
        self._log = logger or logging.getLogger(__name__)
        self.has_param_error = hasattr(self._mav, "MAVLink_param_error_message")
        """Whether refusals are answered with ``PARAM_ERROR`` (the dialect defines it)."""
        self.rejected: collections.Counter = collections.Counter()
        """Refused requests by reason: ``unknown_name``, ``unknown_index``, ``not_finite``,
        ``out_of_range``, ``storage_error`` (and any other reason the store gives)."""
        self.ignored: collections.Counter = collections.Counter()
        """Parameter messages not handled (``wrong_target``, ``own_echo``) and list streams
        dropped for a newer requester beyond ``pacing.max_streams`` (``list_stream_dropped``)."""
        self.values_sent = 0
        """``PARAM_VALUE`` messages produced (list, read and set replies; broadcasts excluded)."""
        self.statustext_suppressed = 0
        self._streams: dict = {}            # Sender -> _ListStream, in request order
        self._tokens = float(pacing.per_poll)
        self._last_poll: Optional[float] = None
        self._last_statustext: Optional[float] = None
        self._setting: Optional[str] = None  # name being set by PARAM_SET (see notify_changed)
        self._handlers = {
            "PARAM_REQUEST_LIST": self._on_request_list,
            "PARAM_REQUEST_READ": self._on_request_read,
            "PARAM_SET": self._on_set,
        }

    # -- public ---------------------------------------------------------------------------------
    def handle_message(self, msg, now: float, sender: Optional[Sender] = None) -> list[Outgoing]:
        """Process one received message.

        Parameters
        ----------
        msg : pymavlink message
            Any message; only ``HANDLED_TYPES`` are looked at.
        now : float
            Monotonic time (s).
        sender : (int, int), optional
            The sender's (system id, component id); default: the message header's.

        Returns
        -------
        list of Outgoing
            Replies to send to ``sender`` (empty for other messages, ignored ones, a list
            request (its values come from :meth:`poll`), or a refusal answered by silence).
        """
        handler = self._handlers.get(msg.get_type())
        if handler is None:
            return []
        if sender is None:
            sender = (msg.get_srcSystem(), msg.get_srcComponent())
        sender = (int(sender[0]), int(sender[1]))
        if sender == (self.system_id, self.component_id):
            self.ignored["own_echo"] += 1
            return []
        if (getattr(msg, "target_system", 0) not in (0, self.system_id)
                or getattr(msg, "target_component", 0) not in (0, self.component_id)):
            self.ignored["wrong_target"] += 1
            return []
        return handler(msg, sender, now)

    def poll(self, now: float) -> list[Outgoing]:
        """The next list values due: at most ``pacing.per_poll`` per call and ``pacing.rate_hz``
        on average, shared round-robin between the senders with a list in progress."""
        if self._last_poll is not None and now > self._last_poll:
            self._tokens = min(float(self.pacing.per_poll),
                               self._tokens + (now - self._last_poll) * self.pacing.rate_hz)
        self._last_poll = now if self._last_poll is None else max(self._last_poll, now)
        out: list[Outgoing] = []
        while self._streams and self._tokens >= 1.0:
            for sender in list(self._streams):
                if self._tokens < 1.0:
                    break
                stream = self._streams[sender]
                out.append(Outgoing(sender, self._value_at(stream.next_index, stream.count)))
                self._tokens -= 1.0
                stream.next_index += 1
                if stream.next_index >= stream.count:
                    del self._streams[sender]
                    self._log.debug("parameter list to %s complete (%d values)", sender,
                                    stream.count)
        return out

    @property
    def streams_in_progress(self) -> dict:
        """``{sender: (next index, count)}`` of the list transfers not yet complete."""
        return {s: (st.next_index, st.count) for s, st in self._streams.items()}

    def notify_changed(self, name: str) -> None:
        """Broadcast the value of ``name`` after it changed by other means than ``PARAM_SET``
        (the spec: ``PARAM_VALUE`` is emitted whenever a parameter changes). Wire it to the
        store's change callback; a change made by this server's own ``PARAM_SET`` is skipped
        here because that handler already broadcasts it. Unknown names are ignored."""
        if self.broadcast is None or name == self._setting:
            return
        index = self.store.index_of(name)
        if index is None:
            return
        self.broadcast(self.param_value_message(name, index), None)

    def param_value_message(self, name: str, index: Optional[int] = None):
        """A ``PARAM_VALUE`` with the current value of ``name`` (REAL32, real index and count)."""
        if index is None:
            index = self.store.index_of(name)
            if index is None:
                raise KeyError(name)
        return self._mav.MAVLink_param_value_message(
            param_id=encode_param_id(name), param_value=float32(float(self.store.get(name))),
            param_type=MAV_PARAM_TYPE_REAL32, param_count=self.store.count(), param_index=index)

    # -- handlers -------------------------------------------------------------------------------
    def _value_at(self, index: int, count: int):
        self.values_sent += 1
        name = self.store.name_at(index)
        message = self.param_value_message(name, index)
        message.param_count = count
        return message

    def _on_request_list(self, msg, sender: Sender, now: float) -> list[Outgoing]:
        count = self.store.count()
        if count == 0:  # the spec: a component without parameters ignores the request
            return []
        restarted = sender in self._streams
        self._streams.pop(sender, None)
        while len(self._streams) >= self.pacing.max_streams:
            oldest = next(iter(self._streams))
            del self._streams[oldest]
            self.ignored["list_stream_dropped"] += 1
            self._log.warning("parameter list to %s dropped: more than %d requesters at once",
                              oldest, self.pacing.max_streams)
        self._streams[sender] = _ListStream(next_index=0, count=count)
        self._log.info("parameter list requested by %s (%d values)%s", sender, count,
                       ", restarting its stream" if restarted else "")
        return []

    def _on_request_read(self, msg, sender: Sender, now: float) -> list[Outgoing]:
        index = int(msg.param_index)
        requested_id = decode_param_id(msg.param_id)
        if index == -1:
            name = requested_id
            index = self.store.index_of(name)
            if index is None:
                return self._refuse(UNKNOWN_NAME, sender, now, name, -1)
        elif 0 <= index < self.store.count():
            name = self.store.name_at(index)
        else:  # the spec: the id is ignored when an index is given
            return self._refuse(UNKNOWN_INDEX, sender, now, requested_id, index)
        self.values_sent += 1
        return [Outgoing(sender, self.param_value_message(name, index))]

    def _on_set(self, msg, sender: Sender, now: float) -> list[Outgoing]:
        name = decode_param_id(msg.param_id)
        index = self.store.index_of(name)
        if index is None:
            return self._refuse(UNKNOWN_NAME, sender, now, name, -1)
        value = shortest_decimal(float(msg.param_value))
        self._setting = name
        try:
            ok, reason = self.store.set(name, value)
        finally:
            self._setting = None
        reply = self.param_value_message(name, index)
        self.values_sent += 1
        if ok:
            if reason != "unchanged" and self.broadcast is not None:
                self.broadcast(reply, sender)
            return [Outgoing(sender, reply)]
        self._log.info("PARAM_SET %s = %r from %s refused: %s", name, value, sender, reason)
        # PARAM_ERROR first, so a client that understands it learns why before it sees the
        # unchanged value; the spec requires that PARAM_VALUE even when the write fails.
        return self._refuse(reason, sender, now, name, -1) + [Outgoing(sender, reply)]

    def _refuse(self, reason: str, sender: Sender, now: float, name: str,
                index: int) -> list[Outgoing]:
        self.rejected[reason] += 1
        out: list[Outgoing] = []
        code = _ERROR_CODES.get(reason)
        if code is not None and self.has_param_error:
            out.append(Outgoing(sender, self._mav.MAVLink_param_error_message(
                target_system=sender[0], target_component=sender[1],
                param_id=encode_param_id(name), param_index=index, error=code)))
        if self.statustext:
            if (self._last_statustext is not None
                    and now - self._last_statustext < self.statustext_interval_s):
                self.statustext_suppressed += 1
            else:
                self._last_statustext = now
                label = _printable(name) if index == -1 else f"#{index}"
                text = f"Param {label}: {_REASON_TEXT.get(reason, reason)}"
                out.append(Outgoing(sender, self._mav.MAVLink_statustext_message(
                    severity=MAV_SEVERITY_WARNING,
                    text=text[:STATUSTEXT_MAX_CHARS].encode("ascii", "replace"))))
        return out


__all__ = [
    "MAV_PARAM_TYPE_REAL32", "PARAM_ID_LEN", "ListPacing", "Outgoing", "ParamServer",
    "ParameterSource", "decode_param_id", "encode_param_id", "float32", "shortest_decimal",
]
