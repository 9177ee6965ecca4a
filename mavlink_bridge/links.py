"""MAVLink 2 links over pymavlink: URLs, the :class:`Link` class, heartbeats and peer tracking.

A :class:`Link` opens UDP (in and out) on a plain socket (:class:`mavlink_bridge.transports.UdpTransport`),
TCP client and server and serial through pyserial with ``pymavlink.mavutil.mavlink_connection``
(imported only then: it brings numpy and two more dialects, docs/performance.md#footprint) or, for
a serial device when pyserial is missing, with :class:`mavlink_bridge.posix_serial.PosixSerialPort`.
It packs and parses with its own
``MAVLink`` objects built from the generated sailboat dialect (:mod:`mavlink_bridge.dialect`), so
it sends MAVLink 2 with the system and component ids it was given, whatever dialect ``mavutil``
was set to in the process.

URLs (``udpin:``, ``udpout:``, ``tcp:``, ``tcpin:``, serial devices) are parsed by
:mod:`mavlink_bridge.link_urls`; the transports are :mod:`mavlink_bridge.transports`.

Receiving never raises on bad input: garbage bytes, CRC failures, truncated frames and contract
messages with invalid content are counted in :class:`LinkCounters` and dropped.
"""
from __future__ import annotations

import os
import select
import time
from collections import deque
from dataclasses import asdict, dataclass
from typing import Callable

# MAVLink 2 before pymavlink's mavutil is imported (it reads MAVLINK20 once, at import).
os.environ["MAVLINK20"] = "1"

from .dialect import sailboat as mavlink  # noqa: E402
from .link_urls import (  # noqa: E402,F401  (re-exported: the conventions of every link)
    ACCEPTED_FORMS, AUTOPILOT_COMPONENT_ID, BOARD_COMPONENT_ID, DEFAULT_BAUD, GCS_PORT,
    INSTANCE_PORT_STEP, MAX_READS_PER_RECV, MAX_RESCANS_PER_READ, STREAM_WRITE_TIMEOUT_S,
    VEHICLE_LINK_PORT, LinkAddress, LinkUrlError, default_gcs_url, default_system_id,
    default_vehicle_urls, instance_port, parse_link_url)
from .contract_frames import ContractFrameDecoder  # noqa: E402
from .transports import open_transport, pyserial_available  # noqa: E402,F401
from .vehicle_link import (  # noqa: E402
    HEARTBEAT_LOSS_S,
    VehicleLinkCodec,
    VehicleLinkConfig,
    is_contract_message,
)

# ---------------------------------------------------------------------------------------------
# Counters and peers
# ---------------------------------------------------------------------------------------------
@dataclass
class LinkCounters:
    """Traffic counters of one link (monotonic over the link's life).

    Attributes
    ----------
    packets_sent, bytes_sent : int
        MAVLink frames (and their bytes) handed to the transport successfully.
    send_failures : int
        Frames not sent: no peer known yet (``udpin``), TCP peer gone, or write timeout.
    packets_received, bytes_received : int
        Valid frames of known message ids; every byte read.
    bad_packets : int
        Garbage runs between frames, frames failing CRC or length checks, and frames cut short
        at the end of a datagram.
    unknown_messages : int
        Frames with a message id that the dialect does not define (dropped: the CRC cannot be
        checked without the message's CRC_EXTRA).
    records_received : int
        Contract messages decoded into valid records.
    discarded : int
        Contract messages decoded but rejected (NaN, infinity, out of range, missing fields).
    io_errors : int
        Transport errors (socket or device errors) caught in receive or send.
    """

    packets_sent: int = 0
    bytes_sent: int = 0
    send_failures: int = 0
    packets_received: int = 0
    bytes_received: int = 0
    bad_packets: int = 0
    unknown_messages: int = 0
    records_received: int = 0
    discarded: int = 0
    io_errors: int = 0

    def as_dict(self) -> dict[str, int]:
        """Return the counters as a plain dict (for logs and JSON)."""
        return asdict(self)


@dataclass
class PeerInfo:
    """What the link knows about one (system id, component id) it has heard from.

    Times are in the link's clock (``time.monotonic`` unless the link was given another), s.
    """

    system_id: int
    component_id: int
    first_seen_s: float
    last_message_s: float
    messages: int = 0
    last_heartbeat_s: float | None = None
    heartbeats: int = 0
    mav_type: int | None = None
    autopilot: int | None = None
    base_mode: int | None = None
    custom_mode: int | None = None
    system_status: int | None = None


# ---------------------------------------------------------------------------------------------
# The link
# ---------------------------------------------------------------------------------------------
class Link:
    """A MAVLink 2 link with explicit source ids, typed vehicle-link records and counters.

    Parameters
    ----------
    url : str
        Link URL (see :func:`parse_link_url`).
    source_system : int
        System id stamped on every sent frame, 1-255.
    source_component : int
        Component id stamped on every sent frame, 0-255.
    baud : int, optional
        Serial rate, bit/s, if the URL gives none (default 115200).
    config : VehicleLinkConfig, optional
        Actuator scaling of the vehicle-link codec (default: 35 deg rudder, 90 deg sheet).
    decode_records : bool
        True (vehicle link): contract messages come out of :meth:`recv` as records. False (GCS
        side): every message comes out as the raw pymavlink message.
    clock : callable, optional
        Returns the time used for peer tracking, s (default ``time.monotonic``).
    serial_backend : str
        ``"auto"`` (pyserial through pymavlink if installed, else termios), ``"pyserial"`` or
        ``"termios"``.
    udp_client_timeout_s : float
        ``udpin`` only: stop replying to a client address not heard from for this long, s
        (0 = never; pymavlink's ``udp_timeout``).
    tcp_connect_retries : int
        ``tcp`` only: connection attempts after the first (pymavlink's ``retries``).
    tcp_retry_delay_s : float
        ``tcp`` only: pause between connection attempts, s.
    fast_decode : bool
        True (default): datagrams' plain contract frames go straight to records
        (:class:`~mavlink_bridge.contract_frames.ContractFrameDecoder`), everything else through
        pymavlink's parser; False: every frame through pymavlink's parser (the reference path,
        same results, tests/test_fast_paths.py).

    Attributes
    ----------
    address : LinkAddress
        The parsed URL.
    codec : VehicleLinkCodec
        Encoder/decoder of the contract records, with its per-message rejection counts.
    counters : LinkCounters
        Traffic counters.
    mav : MAVLink
        The packer (generated dialect) holding the source ids and the outgoing sequence number.
        Build messages with ``link.mav.<name>_encode(...)`` and send them with :meth:`send`;
        ``link.mav.<name>_send(...)`` also works but bypasses the counters.
    last_bad_reason : str
        Why the most recent bad packet was rejected ("" before the first).

    Raises
    ------
    LinkUrlError
        If the URL or baud rate is invalid.
    ValueError
        If an id is out of range or the serial backend is unknown or unavailable.
    OSError
        If the transport cannot be opened (port in use, device missing, connection refused).
    """

    def __init__(
        self,
        url: str,
        source_system: int,
        source_component: int,
        *,
        baud: int | None = None,
        config: VehicleLinkConfig | None = None,
        decode_records: bool = True,
        clock: Callable[[], float] | None = None,
        serial_backend: str = "auto",
        udp_client_timeout_s: float = 0.0,
        tcp_connect_retries: int = 3,
        tcp_retry_delay_s: float = 0.2,
        fast_decode: bool = True,
    ) -> None:
        for name, value, low in (("source_system", source_system, 1), ("source_component", source_component, 0)):
            if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= 255:
                raise ValueError(f"{name} must be an integer in {low}-255, got {value!r}")
        self.address = parse_link_url(url, baud)
        self.source_system = source_system
        self.source_component = source_component
        self.decode_records = decode_records
        self.codec = VehicleLinkCodec(config)
        self.counters = LinkCounters()
        self.last_bad_reason = ""
        #: ``recorder(frame_bytes)`` is called with every frame sent and every good frame
        #: received (a :class:`mavlink_bridge.tlog.TelemetryLog`'s ``record``), or None.
        self.recorder: Callable[[bytes], None] | None = None
        self._clock = clock if clock is not None else time.monotonic
        self._peers: dict[tuple[int, int], PeerInfo] = {}
        self._pending: deque = deque()
        self._rescans_left = MAX_RESCANS_PER_READ
        self._closed = False
        # Separate packer and parser: the packer owns the outgoing sequence number.
        self.mav = mavlink.MAVLink(None, srcSystem=source_system, srcComponent=source_component)
        self._parser = mavlink.MAVLink(None, srcSystem=source_system, srcComponent=source_component)
        self._parser.robust_parsing = True
        self._transport = self._open(serial_backend, udp_client_timeout_s, tcp_connect_retries,
                                     tcp_retry_delay_s)
        # Only whole datagrams: a stream's frame may span reads, which pymavlink's buffer handles.
        self._frames = (ContractFrameDecoder(config)
                        if fast_decode and decode_records and self._transport.datagram else None)
        self.mav.file = self._transport

    # -- opening -------------------------------------------------------------------------------
    def _open(self, serial_backend: str, udp_timeout: float, retries: int, retry_delay: float):
        connection, transport = open_transport(
            self.address, source_system=self.source_system,
            source_component=self.source_component, serial_backend=serial_backend,
            udp_timeout=udp_timeout, retries=retries, retry_delay=retry_delay)
        return transport if connection is None else self._adopt(connection, transport)

    def _adopt(self, connection, transport):
        """Point the mavutil connection at this link's dialect objects (for mavutil helpers)."""
        connection.mav = self.mav
        connection.first_byte = False  # no protocol auto-switching: this link is MAVLink 2
        connection.WIRE_PROTOCOL_VERSION = mavlink.WIRE_PROTOCOL_VERSION
        return transport

    # -- properties ----------------------------------------------------------------------------
    @property
    def url(self) -> str:
        """The canonical URL of this link."""
        return self.address.url

    @property
    def dialect(self):
        """The generated dialect module (message classes and enums)."""
        return mavlink

    @property
    def closed(self) -> bool:
        """True once :meth:`close` has been called."""
        return self._closed

    @property
    def local_address(self):
        """(host, port) of the local socket, or None (serial, unconnected TCP)."""
        if self._closed:
            return None
        return self._transport.local_address()

    @property
    def has_peer(self) -> bool:
        """True if sent frames have somewhere to go: ``udpin`` has heard from someone, a TCP peer
        is connected (``tcpin``: a client is attached), a serial port is open; ``udpout`` always."""
        return not self._closed and self._transport.has_peer()

    def fileno(self) -> int | None:
        """File descriptor to wait on for incoming data, or None."""
        if self._closed:
            return None
        return self._transport.fileno()

    # -- sending -------------------------------------------------------------------------------
    def send(self, item) -> bool:
        """Send a contract record or a pymavlink message.

        Parameters
        ----------
        item : VehicleRecord or MAVLink_message
            A record is encoded with this link's codec; a message (preferably built with
            ``link.mav.<name>_encode(...)``) is packed as it is.

        Returns
        -------
        bool
            True if the frame was handed to the transport; False if it could not be sent (no
            peer yet on ``udpin``, TCP peer gone, write timeout, transport error), counted in
            ``counters.send_failures``.

        Raises
        ------
        TypeError
            If ``item`` is neither a record nor a message.
        RuntimeError
            If the link is closed.
        """
        if self._closed:
            raise RuntimeError(f"link {self.url} is closed")
        if hasattr(item, "pack") and hasattr(item, "get_msgId"):
            frame = item.pack(self.mav)
        else:
            frame = self.codec.pack(item, self.mav)
        self.mav.seq = (self.mav.seq + 1) % 256
        try:
            sent = self._transport.write(frame)
        except OSError:
            self.counters.io_errors += 1
            sent = False
        if sent:
            self.counters.packets_sent += 1
            self.counters.bytes_sent += len(frame)
            if self.recorder is not None:
                self.recorder(frame)
        else:
            self.counters.send_failures += 1
        return sent

    def send_heartbeat(self, mav_type: int, autopilot: int, base_mode: int = 0, custom_mode: int = 0,
                       system_status: int = mavlink.MAV_STATE_ACTIVE) -> bool:
        """Send one HEARTBEAT (MAVLink version 3) with the given type, autopilot and mode."""
        message = mavlink.MAVLink_heartbeat_message(
            type=mav_type, autopilot=autopilot, base_mode=base_mode, custom_mode=custom_mode,
            system_status=system_status, mavlink_version=3,
        )
        return self.send(message)

    # -- receiving -----------------------------------------------------------------------------
    def recv(self, timeout_s: float = 0.0, max_items: int | None = None) -> list:
        """Return what has arrived: records (vehicle link) and raw pymavlink messages.

        Parameters
        ----------
        timeout_s : float
            If nothing is pending, wait up to this long for data, s (0 = do not wait).
        max_items : int, optional
            Return at most this many; the rest stay queued for the next call.

        Returns
        -------
        list
            In arrival order. Never raises on malformed input (counted and dropped).
        """
        if self._closed:
            return []
        if not self._pending and timeout_s > 0.0:
            self._wait_readable(timeout_s)
        for _ in range(MAX_READS_PER_RECV):
            if max_items is not None and len(self._pending) >= max_items:
                break
            try:
                data = self._transport.read()
            except OSError:
                self.counters.io_errors += 1
                break
            if not data:
                break
            self._ingest(data)
        count = len(self._pending) if max_items is None else min(max_items, len(self._pending))
        return [self._pending.popleft() for _ in range(count)]

    def _wait_readable(self, timeout_s: float) -> None:
        descriptor = self._transport.fileno()
        if descriptor is None:
            time.sleep(min(timeout_s, 0.01))
            return
        try:
            select.select([descriptor], [], [], timeout_s)
        except (OSError, ValueError):
            self.counters.io_errors += 1

    def _reset_parser(self) -> None:
        parser = self._parser
        parser.buf = bytearray()
        parser.buf_index = 0
        parser.expected_length = mavlink.HEADER_LEN_V1 + 2

    def _rescan_after_false_start(self, bad_frame: bytes) -> None:
        """Re-queue the bytes after a rejected frame's start marker for parsing.

        pymavlink drops a whole frame's worth of bytes when its CRC or length check fails. When the
        "frame" began at a stray marker byte (noise on a serial line, garbage in a datagram) those
        bytes may hold the start of a good frame, which would be lost with them. Parsing resumes
        at the byte after the marker instead; each rescan consumes at least that marker byte.
        """
        parser = self._parser
        parser.buf = bytearray(bad_frame[1:]) + parser.buf[parser.buf_index:]
        parser.buf_index = 0
        parser.expected_length = mavlink.HEADER_LEN_V1 + 2

    def _parse(self, chunk: bytes) -> None:
        """Feed bytes to the parser and handle every message that completes."""
        parser = self._parser
        while True:
            try:
                message = parser.parse_char(chunk)
            except Exception as error:  # robust parsing should not raise; never let it escape
                self.counters.bad_packets += 1
                self.last_bad_reason = f"parser error: {error}"
                self._reset_parser()
                return
            chunk = b""
            if message is None:
                return
            self._handle(message)
            if (message.get_msgId() == mavlink.MAVLINK_MSG_ID_BAD_DATA and self._rescans_left > 0
                    and getattr(message, "reason", "") != "Bad prefix" and len(message.data) > 1):
                self._rescans_left -= 1
                self._rescan_after_false_start(bytes(message.data))

    def _take_contract_frames(self, data: bytes) -> int:
        """Records from the plain contract frames at the start of a datagram; returns where
        the first other frame (or other bytes) begins (``len(data)`` when none)."""
        frames = self._frames
        counters = self.counters
        recorder = self.recorder
        offset = 0
        while offset < len(data):
            frame = frames.frame_at(data, offset)
            if frame is None:
                break
            start = offset
            offset, system, component, record = frame
            counters.packets_received += 1
            if recorder is not None:
                recorder(data[start:offset])    # the onboard log, as _handle does
            self._peer_heard(system, component)
            counters.records_received += 1
            self._pending.append(record)
        return offset

    def _ingest(self, data: bytes) -> None:
        self.counters.bytes_received += len(data)
        self._rescans_left = MAX_RESCANS_PER_READ
        if self._frames is not None and self._parser.signing.secret_key is None:
            # The parser's buffer is empty between datagrams (see below), so the bytes after the
            # plain contract frames go to it as if it had parsed those frames itself.
            start = self._take_contract_frames(data)
            if start == len(data):
                return
            data = data[start:]
        self._parse(data)
        parser = self._parser
        while self._transport.datagram and parser.buf_len() > 0:
            # A datagram carries whole frames: bytes left over are a frame cut short, or a stray
            # marker whose claimed length runs past the datagram. Count it, then rescan from the
            # byte after that marker, so that frames behind it in this datagram still come out and
            # nothing is carried over into the next datagram.
            self.counters.bad_packets += 1
            self.last_bad_reason = "truncated frame at end of datagram"
            leftover = bytes(parser.buf[parser.buf_index:])
            self._reset_parser()
            if self._rescans_left <= 0:
                break
            self._rescans_left -= 1
            self._parse(leftover[1:])

    def _handle(self, message) -> None:
        message_id = message.get_msgId()
        if message_id == mavlink.MAVLINK_MSG_ID_BAD_DATA:
            self.counters.bad_packets += 1
            self.last_bad_reason = str(getattr(message, "reason", "bad data"))
            return
        if message_id == mavlink.MAVLINK_MSG_ID_UNKNOWN or message_id < 0:
            self.counters.unknown_messages += 1
            return
        self.counters.packets_received += 1
        if self.recorder is not None:
            self.recorder(message.get_msgbuf())
        self._track_peer(message)
        if self.decode_records and is_contract_message(message):
            record = self.codec.decode(message)
            if record is None:
                self.counters.discarded += 1
                return
            self.counters.records_received += 1
            self._pending.append(record)
            return
        self._pending.append(message)

    def _peer_heard(self, system_id: int, component_id: int) -> PeerInfo:
        """Note a message from a peer; returns its record."""
        now = self._clock()
        key = (system_id, component_id)
        peer = self._peers.get(key)
        if peer is None:
            peer = PeerInfo(system_id=system_id, component_id=component_id, first_seen_s=now,
                            last_message_s=now)
            self._peers[key] = peer
        peer.last_message_s = now
        peer.messages += 1
        return peer

    def _track_peer(self, message) -> None:
        peer = self._peer_heard(message.get_srcSystem(), message.get_srcComponent())
        if message.get_msgId() == mavlink.MAVLINK_MSG_ID_HEARTBEAT:
            peer.last_heartbeat_s = peer.last_message_s
            peer.heartbeats += 1
            peer.mav_type = message.type
            peer.autopilot = message.autopilot
            peer.base_mode = message.base_mode
            peer.custom_mode = message.custom_mode
            peer.system_status = message.system_status

    # -- peers ---------------------------------------------------------------------------------
    @property
    def peers(self) -> dict[tuple[int, int], PeerInfo]:
        """Every (system id, component id) heard from, with what is known of it (a copy)."""
        return dict(self._peers)

    def peer(self, system_id: int, component_id: int) -> PeerInfo | None:
        """The peer's record, or None if never heard from."""
        return self._peers.get((system_id, component_id))

    def heartbeat_age_s(self, system_id: int, component_id: int, now: float | None = None) -> float:
        """Seconds since the peer's last heartbeat (``inf`` if none has arrived)."""
        peer = self._peers.get((system_id, component_id))
        if peer is None or peer.last_heartbeat_s is None:
            return float("inf")
        return (self._clock() if now is None else now) - peer.last_heartbeat_s

    def peer_alive(self, system_id: int, component_id: int, timeout_s: float = HEARTBEAT_LOSS_S,
                   now: float | None = None) -> bool:
        """True if the peer's last heartbeat is at most ``timeout_s`` old."""
        return self.heartbeat_age_s(system_id, component_id, now) <= timeout_s

    def lost_peers(self, timeout_s: float = HEARTBEAT_LOSS_S, now: float | None = None) -> list[tuple[int, int]]:
        """Peers that have sent heartbeats but none within ``timeout_s``: the link-loss test."""
        current = self._clock() if now is None else now
        return [key for key, peer in self._peers.items()
                if peer.last_heartbeat_s is not None and current - peer.last_heartbeat_s > timeout_s]

    # -- closing -------------------------------------------------------------------------------
    def close(self) -> None:
        """Close the transport (idempotent)."""
        if not self._closed:
            self._closed = True
            try:
                self._transport.close()
            except OSError:
                self.counters.io_errors += 1

    def __enter__(self) -> "Link":
        return self

    def __exit__(self, exc_type, exc_value, traceback) -> None:
        self.close()

    def __repr__(self) -> str:
        return (f"Link({self.url!r}, source_system={self.source_system}, "
                f"source_component={self.source_component})")


class HeartbeatSender:
    """Sends a link's HEARTBEAT once per period, driven by the caller's clock (no thread).

    Parameters
    ----------
    link : Link
    mav_type : int
        ``MAV_TYPE`` (e.g. ``MAV_TYPE_SURFACE_BOAT`` = 11 for the autopilot,
        ``MAV_TYPE_ONBOARD_CONTROLLER`` = 18 for the sensor-and-servo board).
    autopilot : int
        ``MAV_AUTOPILOT`` (``MAV_AUTOPILOT_GENERIC`` = 0 for the autopilot, ``MAV_AUTOPILOT_INVALID``
        = 8 for a component that is not an autopilot).
    base_mode, custom_mode, system_status : int
        Initial mode and state fields; change them with :meth:`set_state`.
    period_s : float
        Heartbeat period, s, > 0 (default 1.0: 1 Hz, the MAVLink convention).
    clock : callable, optional
        Time source used when :meth:`update` is called without ``now`` (default
        ``time.monotonic``).
    """

    def __init__(self, link: Link, mav_type: int, autopilot: int, base_mode: int = 0, custom_mode: int = 0,
                 system_status: int = mavlink.MAV_STATE_ACTIVE, period_s: float = 1.0,
                 clock: Callable[[], float] | None = None) -> None:
        if not period_s > 0.0:
            raise ValueError(f"heartbeat period must be positive, got {period_s!r}")
        self.link = link
        self.mav_type = mav_type
        self.autopilot = autopilot
        self.base_mode = base_mode
        self.custom_mode = custom_mode
        self.system_status = system_status
        self.period_s = period_s
        self.sent = 0
        self._clock = clock if clock is not None else time.monotonic
        self._next_due: float | None = None

    def set_state(self, base_mode: int | None = None, custom_mode: int | None = None,
                  system_status: int | None = None) -> None:
        """Change the mode/state fields carried by the next heartbeats."""
        if base_mode is not None:
            self.base_mode = base_mode
        if custom_mode is not None:
            self.custom_mode = custom_mode
        if system_status is not None:
            self.system_status = system_status

    def send_now(self) -> bool:
        """Send a heartbeat immediately (does not move the schedule)."""
        self.sent += 1
        return self.link.send_heartbeat(self.mav_type, self.autopilot, self.base_mode, self.custom_mode,
                                        self.system_status)

    def update(self, now: float | None = None) -> bool:
        """Send a heartbeat if one is due; the first call always sends.

        After a stall longer than a period, one heartbeat is sent and the schedule restarts from
        ``now`` (no burst of catch-up heartbeats).

        Returns
        -------
        bool
            True if a heartbeat was sent in this call.
        """
        current = self._clock() if now is None else now
        if self._next_due is not None and current < self._next_due:
            return False
        if self._next_due is None or current - self._next_due >= self.period_s:
            self._next_due = current + self.period_s
        else:
            self._next_due += self.period_s
        self.send_now()
        return True


__all__ = [
    "ACCEPTED_FORMS",
    "AUTOPILOT_COMPONENT_ID",
    "BOARD_COMPONENT_ID",
    "DEFAULT_BAUD",
    "GCS_PORT",
    "INSTANCE_PORT_STEP",
    "VEHICLE_LINK_PORT",
    "HeartbeatSender",
    "Link",
    "LinkAddress",
    "LinkCounters",
    "LinkUrlError",
    "PeerInfo",
    "default_gcs_url",
    "default_system_id",
    "default_vehicle_urls",
    "instance_port",
    "parse_link_url",
    "pyserial_available",
]
