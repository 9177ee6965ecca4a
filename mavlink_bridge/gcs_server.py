"""Ground-station protocol machinery: links, routing, acknowledgements, stream scheduling,
signing and STATUSTEXT, for any vehicle.

:class:`GroundStationProtocol` serves any number of :class:`mavlink_bridge.links.Link` objects
(``decode_records=False``) without threads: :meth:`~GroundStationProtocol.poll` receives on every
link without blocking, dispatches each message, and sends the heartbeats and telemetry that are
due. What the commands do and what the telemetry says is the vehicle's: a subclass adds its
message and command handlers and its message builders (``autopilot.gcs.GroundStationServer``),
and supplies ``heartbeat_message()``, ``autopilot_version_message()``, the stream tables
(``DEFAULT_RATES_HZ``, ``STREAM_NAMES``, ``DATA_STREAM_GROUPS``) and ``_poll_vehicle(now)``.
Mission-protocol messages go to a :class:`mavlink_bridge.mission_protocol.MissionServer`,
parameter messages to a :class:`mavlink_bridge.param_protocol.ParamServer`.
``docs/ground-station.md`` describes the behaviour.
"""
from __future__ import annotations

from abc import ABC, abstractmethod
import collections
import logging
import math
import struct
import time
from typing import Callable, Mapping, Optional, Sequence

from . import links as mlinks
from .dialect import sailboat as mavlink
from .dialect.sailboat import (  # MAVLink numbers: the dialect is their one source
    MAV_CMD_GET_MESSAGE_INTERVAL, MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES, MAV_CMD_REQUEST_MESSAGE,
    MAV_CMD_SET_MESSAGE_INTERVAL, MAV_RESULT_ACCEPTED, MAV_RESULT_DENIED,
    MAV_RESULT_TEMPORARILY_REJECTED, MAV_RESULT_UNSUPPORTED, MAV_SEVERITY_INFO,
    MAV_SEVERITY_WARNING, MAV_TYPE_GCS)
from .gcs_common import (MAX_GCS_TRACKED, MAX_PEERS, MISSION_MESSAGE_TYPES,  # noqa: F401
                         PARAM_MESSAGE_TYPES, Context, GroundStationConfig, LinkState, Refused,
                         integer_param, is_unset)  # noqa: F401
from .log_protocol import LOG_MESSAGE_TYPES
from .signing import SignatureVerifier, normalise_key
from .statustext import split_statustext

MSG_HEARTBEAT = mavlink.MAVLINK_MSG_ID_HEARTBEAT
MSG_AUTOPILOT_VERSION = mavlink.MAVLINK_MSG_ID_AUTOPILOT_VERSION
MSG_MESSAGE_INTERVAL = mavlink.MAVLINK_MSG_ID_MESSAGE_INTERVAL

UINT16_MAX = 65535
INT32_MAX = 2**31 - 1
MESSAGE_ID_MAX = 2**24 - 1   # MAVLink 2 message ids are 24-bit


class GroundStationProtocol(ABC):
    """Serves ground stations on a set of links for the autopilot (see the module docstring).

    Parameters
    ----------
    vehicle : autopilot.vehicle_state.Vehicle
        The autopilot as the ground station sees it.
    links : sequence of mavlink_bridge.links.Link
        The GCS links, opened with ``decode_records=False``, source ids (system id, 1). The
        server sends on them and closes them in :meth:`close`.
    mission_server : mavlink_bridge.mission_protocol.MissionServer
        Gets the mission-protocol messages (``MISSION_SET_CURRENT`` excepted: the server
        handles it through ``vehicle.set_mission_current``). Its ``send`` callback must be this
        server's :meth:`route` (replies are addressed to the requester); build it with a
        late-bound ``send=lambda m: server.route(m)`` or use :func:`build_ground_station`. If
        its ``on_mission_changed`` is None, this server calls ``vehicle.mission_changed()``
        after each change of the store; otherwise that callback must do it (as
        :func:`build_ground_station` wires it, before the ``MISSION_ACK``).
    param_server : mavlink_bridge.param_protocol.ParamServer, optional
        Gets ``PARAM_*``; its ``broadcast`` callback should be :meth:`broadcast`. Without it
        parameter requests are ignored (counted).
    signing : SigningKey, bytes, (bytes, int) or dict, optional
        MAVLink 2 signing: one key for every link, or ``{link index or URL: key}``.
    rates : mapping, optional
        Default stream rates, ``{message name or id: Hz}`` (0 = off), over
        :data:`DEFAULT_RATES_HZ`.
    config : GroundStationConfig, optional
    unix_clock : callable
        Wall clock (s since 1970) for ``SYSTEM_TIME`` and the signing timestamps.
    logger : logging.Logger, optional

    Attributes
    ----------
    rejected : collections.Counter
        Messages refused or dropped for their content, by reason (``unsigned``,
        ``bad_signature``, ``replayed``, ``stale_timestamp``, ``command_nan``,
        ``command_out_of_range``, ``unsupported_command``, ``mode_not_supported``,
        ``manual_out_of_range``, ``rc_override_out_of_range``, ``data_stream_invalid``,
        ``setup_signing_refused``, ``handler_error``, ...).
    ignored : collections.Counter
        Messages not acted on although valid: ``not_for_us``, ``own_echo``,
        ``manual_not_in_manual_mode``, ``unhandled``, ``no_param_server``.
    """

    #: Stream tables of the vehicle (message id -> default Hz / name; REQUEST_DATA_STREAM groups).
    DEFAULT_RATES_HZ: Mapping = {}
    STREAM_NAMES: Mapping = {}
    DATA_STREAM_GROUPS: Mapping = {}

    def __init__(self, vehicle, links: Sequence, mission_server, param_server=None,
                 signing=None, rates: Optional[Mapping] = None, *,
                 config: Optional[GroundStationConfig] = None,
                 unix_clock: Callable[[], float] = time.time,
                 logger: Optional[logging.Logger] = None):
        self.vehicle = vehicle
        self.mission_server = mission_server
        self.param_server = param_server
        self.config = config or GroundStationConfig()
        self._unix_clock = unix_clock
        self._log = logger or logging.getLogger(__name__)
        self.system_id = int(vehicle.system_id)
        self.component_id = int(self.config.component_id)
        self.rejected: collections.Counter = collections.Counter()
        self.ignored: collections.Counter = collections.Counter()
        self.commands_acked: collections.Counter = collections.Counter()
        """ACKs sent, by (command, result)."""
        self.telemetry_skipped: collections.Counter = collections.Counter()
        """Due telemetry not sent for lack of (finite) data, by message name."""
        self.send_errors: collections.Counter = collections.Counter()
        """Messages that could not be packed (a value out of the field's range), by type."""
        self.manual_inputs: collections.Counter = collections.Counter()
        """Manual inputs handed to the vehicle, by source (``manual_control``, ``rc_override``)."""
        self._default_intervals = self._resolve_rates(rates)
        link_list = list(links)
        if not link_list:
            raise ValueError("a ground-station server needs at least one link")
        keys = self._resolve_signing(signing, link_list)
        self._links: list[LinkState] = []
        for index, link in enumerate(link_list):
            state = LinkState(index, link, dict(self._default_intervals), {})
            key = keys.get(index)
            if key is not None:
                state.verifier = SignatureVerifier(key, unix_clock)
                signing_state = link.mav.signing
                signing_state.secret_key = key.secret_key
                signing_state.link_id = key.link_id
                signing_state.sign_outgoing = True
                signing_state.timestamp = state.verifier.current_timestamp()
            self._links.append(state)
        self._peers: collections.OrderedDict = collections.OrderedDict()  # (sys, comp) -> link index
        self._gcs_heartbeats: collections.OrderedDict = collections.OrderedDict()
        self._gcs_seen = False
        self._gcs_lost = False
        self._statustext_id = 0
        self._closed = False
        #: A :class:`mavlink_bridge.log_protocol.LogServer` answering LOG_* (None: ignored).
        self.log_server = None
        # Handlers of the protocol itself; the vehicle side adds its own (what each command does).
        self._message_handlers = {
            "HEARTBEAT": self._on_heartbeat,
            "COMMAND_LONG": self._on_command_long,
            "COMMAND_INT": self._on_command_int,
            "REQUEST_DATA_STREAM": self._on_request_data_stream,
            "SETUP_SIGNING": self._on_setup_signing,
            **{name: self._on_log_message for name in LOG_MESSAGE_TYPES},
        }
        self._command_handlers = {
            MAV_CMD_GET_MESSAGE_INTERVAL: self._cmd_get_message_interval,
            MAV_CMD_SET_MESSAGE_INTERVAL: self._cmd_set_message_interval,
            MAV_CMD_REQUEST_MESSAGE: self._cmd_request_message,
            MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES: self._cmd_request_capabilities,
        }
        self._builders = {
            MSG_HEARTBEAT: self.heartbeat_message,
            MSG_AUTOPILOT_VERSION: self.autopilot_version_message,
        }

    # -- hooks of the vehicle side -------------------------------------------------------------
    @abstractmethod
    def heartbeat_message(self):
        """The vehicle's HEARTBEAT message."""

    @abstractmethod
    def autopilot_version_message(self):
        """The vehicle's AUTOPILOT_VERSION message."""

    def _poll_vehicle(self, now: float) -> None:
        """Called by :meth:`poll` after receiving, before the telemetry is sent."""

    def _resolve_rates(self, rates: Optional[Mapping]) -> dict:
        by_name = {name: msg_id for msg_id, name in self.STREAM_NAMES.items()}
        hz = dict(self.DEFAULT_RATES_HZ)
        for key, value in (rates or {}).items():
            msg_id = by_name.get(key, key) if isinstance(key, str) else key
            if msg_id not in self.DEFAULT_RATES_HZ:
                raise ValueError(f"rates: {key!r} is not a telemetry stream; streams are "
                                 + ", ".join(sorted(by_name)))
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not (
                    math.isfinite(value) and value >= 0.0):
                raise ValueError(f"rates[{key!r}] = {value!r}: a rate is a finite number of Hz >= 0")
            hz[msg_id] = float(value)
        return {msg_id: (1.0 / rate if rate > 0.0 else None) for msg_id, rate in hz.items()}

    @staticmethod
    def _resolve_signing(signing, links: list) -> dict:
        if signing is None:
            return {}
        if not isinstance(signing, Mapping):
            key = normalise_key(signing, "signing")
            return {index: key for index in range(len(links))}
        keys = {}
        for where, value in signing.items():
            if isinstance(where, int) and not isinstance(where, bool):
                if not 0 <= where < len(links):
                    raise ValueError(f"signing: there is no link {where} ({len(links)} links)")
                index = where
            else:
                url = mlinks.parse_link_url(str(where)).url
                matches = [i for i, link in enumerate(links) if link.url == url]
                if not matches:
                    raise ValueError(f"signing: no link {where!r}; links: "
                                     + ", ".join(link.url for link in links))
                index = matches[0]
            keys[index] = normalise_key(value, f"signing[{where!r}]")
        return keys

    @property
    def links(self) -> list:
        """The links served, in order (their index is the one :meth:`message_interval` takes)."""
        return [state.link for state in self._links]

    @property
    def gcs_lost(self) -> bool:
        """True once every ground station that sent heartbeats has been silent for
        ``gcs_timeout_s``; False before the first and after a reconnection."""
        return self._gcs_lost

    def filenos(self) -> list:
        """File descriptors of the links, to wait on with ``select``."""
        return [fd for fd in (state.link.fileno() for state in self._links) if fd is not None]

    def close(self) -> None:
        """Close every link (idempotent)."""
        if not self._closed:
            self._closed = True
            for state in self._links:
                state.link.close()

    def poll(self, now: float) -> None:
        """Receive on every link (no waiting), dispatch, then send what is due.

        Parameters
        ----------
        now : float
            Monotonic time, s (the autopilot loop's clock).
        """
        if self._closed:
            return
        for state in self._links:
            if state.link.closed:
                continue
            if state.verifier is not None:
                signing_state = state.link.mav.signing
                signing_state.timestamp = max(signing_state.timestamp,
                                              state.verifier.current_timestamp())
            for message in state.link.recv(max_items=self.config.max_messages_per_poll):
                self._dispatch(state, message, now)
        self.mission_server.update(now)
        if self.log_server is not None:
            self.log_server.poll(now)
        if self.param_server is not None:
            for outgoing in self.param_server.poll(now):
                self.send_to(outgoing.destination, outgoing.message)
        self._check_gcs_presence(now)
        self._poll_vehicle(now)
        self._send_due(now)

    def statustext(self, severity: int, text: str) -> None:
        """Send ``text`` as STATUSTEXT on every link, in chunks if it is longer than 50 bytes.

        Parameters
        ----------
        severity : int
            ``MAV_SEVERITY``, 0 (emergency) to 7 (debug).
        text : str
        """
        if isinstance(severity, bool) or not isinstance(severity, int) or not 0 <= severity <= 7:
            raise ValueError(f"STATUSTEXT severity must be 0-7, got {severity!r}")
        chunks = split_statustext(str(text), self.config.statustext_max_chunks)
        if len(chunks) == 1:
            chunk_id = 0
        else:
            self._statustext_id = self._statustext_id % UINT16_MAX + 1   # 1..65535
            chunk_id = self._statustext_id
        for seq, chunk in enumerate(chunks):
            self._send_all(mavlink.MAVLink_statustext_message(severity, chunk, chunk_id, seq))

    def mission_item_reached(self, seq: int) -> None:
        """Broadcast MISSION_ITEM_REACHED for mission item ``seq`` (0-65535)."""
        if isinstance(seq, bool) or not isinstance(seq, int) or not 0 <= seq <= UINT16_MAX:
            raise ValueError(f"mission item sequence must be 0-65535, got {seq!r}")
        self._send_all(mavlink.MAVLink_mission_item_reached_message(seq))

    def route(self, message) -> None:
        """Send a message where its target is: to the link its ``target_system`` (and
        component) was last heard on, or to every link when it has no target, targets 0 or
        an unknown peer. The mission server's ``send`` callback."""
        target_system = int(getattr(message, "target_system", 0) or 0)
        if target_system == 0:
            self._send_all(message)
            return
        target = (target_system, int(getattr(message, "target_component", 0) or 0))
        index = self._peers.get(target)
        if index is None:
            indices = {i for (system, _), i in self._peers.items() if system == target_system}
            if not indices:
                self._send_all(message)
                return
        else:
            indices = {index}
        for i in sorted(indices):
            self._send(self._links[i], message)

    def send_to(self, peer: tuple, message) -> None:
        """Send a message to ``peer`` (system, component) on the link it was heard on (every
        link if unknown). The way :class:`ParamServer` replies are delivered."""
        index = self._peers.get((int(peer[0]), int(peer[1])))
        if index is None:
            self._send_all(message)
        else:
            self._send(self._links[index], message)

    def broadcast(self, message, exclude: Optional[tuple] = None) -> None:
        """Send a message to every ground station except ``exclude`` (which got its own copy):
        on every link other than ``exclude``'s, and on that one too if other peers use it. The
        parameter server's ``broadcast`` callback."""
        skip = None
        if exclude is not None:
            index = self._peers.get((int(exclude[0]), int(exclude[1])))
            if index is not None and not any(
                    i == index and peer != tuple(exclude) for peer, i in self._peers.items()):
                skip = index
        for state in self._links:
            if state.index != skip:
                self._send(state, message)

    def message_interval(self, link_index: int, message_id: int) -> Optional[float]:
        """The stream interval of ``message_id`` on link ``link_index``, s (None if off)."""
        if message_id == MSG_HEARTBEAT:
            return self.config.heartbeat_period_s
        return self._links[link_index].intervals.get(message_id)

    def stats(self) -> dict:
        """Counters for logs and tests: rejected, ignored, ACKs, link counters."""
        return {
            "rejected": dict(self.rejected),
            "ignored": dict(self.ignored),
            "commands_acked": {f"{c}:{r}": n for (c, r), n in self.commands_acked.items()},
            "telemetry_skipped": dict(self.telemetry_skipped),
            "manual_inputs": dict(self.manual_inputs),
            "send_errors": dict(self.send_errors),
            "gcs_lost": self._gcs_lost,
            "links": [{"url": s.link.url, "signed": s.verifier is not None,
                       **s.link.counters.as_dict()} for s in self._links],
        }

    def _send(self, state: LinkState, message) -> bool:
        if state.link.closed:
            return False
        try:
            return state.link.send(message)
        except (struct.error, OverflowError, TypeError, ValueError) as exc:
            # A field the wire format cannot carry (e.g. a finite value beyond float32): the
            # message is dropped, the loop goes on. Logged once per message type.
            mtype = message.get_type()
            if not self.send_errors[mtype]:
                self._log.error("cannot pack %s: %s (dropped; counted in send_errors)", mtype, exc)
            self.send_errors[mtype] += 1
            return False

    def _send_all(self, message) -> None:
        for state in self._links:
            self._send(state, message)

    def _ack(self, ctx: Context, command: int, result: int) -> None:
        self.commands_acked[(command, result)] += 1
        self._send(ctx.link_state, mavlink.MAVLink_command_ack_message(
            command=command, result=result, progress=0, result_param2=0,
            target_system=ctx.sender[0], target_component=ctx.sender[1]))

    def _dispatch(self, state: LinkState, message, now: float) -> None:
        if state.verifier is not None:
            reason = state.verifier.check(message)
            if reason is not None:
                self.rejected[reason] += 1
                return
        sender = (message.get_srcSystem(), message.get_srcComponent())
        if sender == (self.system_id, self.component_id):
            self.ignored["own_echo"] += 1
            return
        self._remember_peer(sender, state.index)
        ctx = Context(state, sender, now)
        mtype = message.get_type()
        try:
            handler = self._message_handlers.get(mtype)
            if handler is not None:
                handler(message, ctx)
            elif mtype in MISSION_MESSAGE_TYPES:
                self._on_mission_message(message, ctx)
            elif mtype in PARAM_MESSAGE_TYPES:
                self._on_param_message(message, ctx)
            else:
                self.ignored["unhandled"] += 1
        except Exception:   # one bad message (or a bug) must not stop the autopilot loop
            self.rejected["handler_error"] += 1
            self._log.exception("error handling %s from %s on %s", mtype, sender, state.link.url)

    def _remember_peer(self, sender: tuple, index: int) -> None:
        self._peers[sender] = index
        self._peers.move_to_end(sender)
        while len(self._peers) > MAX_PEERS:
            self._peers.popitem(last=False)

    def _for_us(self, target_system, target_component=0) -> bool:
        return (int(target_system) in (0, self.system_id)
                and int(target_component) in (0, self.component_id))

    def _on_heartbeat(self, message, ctx: Context) -> None:
        if message.type != MAV_TYPE_GCS:
            return
        key = (ctx.link_state.index,) + ctx.sender
        self._gcs_heartbeats[key] = ctx.now
        self._gcs_heartbeats.move_to_end(key)
        while len(self._gcs_heartbeats) > MAX_GCS_TRACKED:
            self._gcs_heartbeats.popitem(last=False)
        self._gcs_seen = True
        self._check_gcs_presence(ctx.now)

    def _on_setup_signing(self, message, ctx: Context) -> None:
        self.rejected["setup_signing_refused"] += 1
        self._log.warning("SETUP_SIGNING from %s refused: signing keys come from the key file",
                          ctx.sender)

    def _on_mission_message(self, message, ctx: Context) -> None:
        before = self.mission_server.store.items
        consumed = self.mission_server.handle_message(message, ctx.now, ctx.sender)
        if not consumed:
            self.ignored["not_for_us"] += 1
            return
        # Without an on_mission_changed callback (which runs before the MISSION_ACK), the vehicle
        # is told here, right after the store was replaced (a new items tuple).
        if (self.mission_server.on_mission_changed is None
                and self.mission_server.store.items is not before):
            self._call_vehicle("mission_changed")

    def _on_log_message(self, message, ctx: Context) -> None:
        if self.log_server is None:
            self.ignored["no_log_server"] += 1
            return
        if not self._for_us(message.target_system, message.target_component):
            self.ignored["not_for_us"] += 1
            return
        self.log_server.handle_message(message, ctx.sender)

    def _on_param_message(self, message, ctx: Context) -> None:
        if self.param_server is None:
            self.ignored["no_param_server"] += 1
            return
        for outgoing in self.param_server.handle_message(message, ctx.now, ctx.sender):
            self.send_to(outgoing.destination, outgoing.message)

    def _call_vehicle(self, name: str, *args):
        """Call a vehicle method; an exception is logged and returned as None."""
        try:
            return getattr(self.vehicle, name)(*args)
        except Exception:
            self.rejected["vehicle_error"] += 1
            self._log.exception("vehicle.%s%r failed", name, args)
            return None

    def _on_command_long(self, message, ctx: Context) -> None:
        params = (message.param1, message.param2, message.param3, message.param4,
                  message.param5, message.param6, message.param7)
        self._run_command(message, params, ctx)

    def _on_command_int(self, message, ctx: Context) -> None:
        params = (message.param1, message.param2, message.param3, message.param4,
                  float(message.x), float(message.y), message.z)
        self._run_command(message, params, Context(ctx.link_state, ctx.sender, ctx.now, True))

    def _run_command(self, message, params: tuple, ctx: Context) -> None:
        if not self._for_us(message.target_system, message.target_component):
            self.ignored["not_for_us"] += 1
            return
        command = int(message.command)
        handler = self._command_handlers.get(command)
        follow_up = None
        if handler is None:
            result = MAV_RESULT_UNSUPPORTED
            self.rejected["unsupported_command"] += 1
        else:
            try:
                outcome = handler(params, ctx)
            except Refused as refusal:
                outcome = refusal.result
                self.rejected[refusal.reason] += 1
            if isinstance(outcome, tuple):
                result, follow_up = outcome
            else:
                result = outcome
        self._ack(ctx, command, result)
        if follow_up is not None and result == MAV_RESULT_ACCEPTED:
            follow_up()

    def _response_links(self, response_target, ctx: Context) -> list:
        target = float(response_target)
        if math.isnan(target) or target in (0.0, 1.0):
            return [ctx.link_state]
        if target == 2.0:
            return list(self._links)
        raise Refused(MAV_RESULT_DENIED, "command_out_of_range")

    def _reply_with(self, messages: list, states: list):
        def send():
            for state in states:
                for message in messages:
                    self._send(state, message)
        return send

    def _cmd_request_message(self, params: tuple, ctx: Context):
        msg_id = integer_param(params[0], 0, MESSAGE_ID_MAX)
        states = self._response_links(params[6], ctx)
        if msg_id == MSG_MESSAGE_INTERVAL:
            asked = integer_param(params[1], 0, UINT16_MAX)   # MESSAGE_INTERVAL.message_id
            messages = [self._message_interval_message(ctx.link_state, asked)]
        else:
            builder = self._builders.get(msg_id)
            if builder is None:
                raise Refused(MAV_RESULT_DENIED, "message_not_available")
            built = builder()
            messages = [] if built is None else built if isinstance(built, list) else [built]
            if not messages:
                return MAV_RESULT_TEMPORARILY_REJECTED
        return MAV_RESULT_ACCEPTED, self._reply_with(messages, states)

    def _cmd_request_capabilities(self, params: tuple, ctx: Context):
        integer_param(params[0], 1, 1)
        return MAV_RESULT_ACCEPTED, self._reply_with([self.autopilot_version_message()],
                                                     [ctx.link_state])

    def _message_interval_message(self, state: LinkState, msg_id: int):
        if msg_id == MSG_HEARTBEAT:
            interval_us = int(round(self.config.heartbeat_period_s * 1e6))
        elif msg_id in state.intervals:
            interval = state.intervals[msg_id]
            interval_us = -1 if interval is None else int(round(interval * 1e6))
        else:
            interval_us = 0   # "not available"
        return mavlink.MAVLink_message_interval_message(msg_id, interval_us)

    def _cmd_get_message_interval(self, params: tuple, ctx: Context):
        msg_id = integer_param(params[0], 0, UINT16_MAX)   # MESSAGE_INTERVAL.message_id
        return MAV_RESULT_ACCEPTED, self._reply_with(
            [self._message_interval_message(ctx.link_state, msg_id)], [ctx.link_state])

    def _cmd_set_message_interval(self, params: tuple, ctx: Context) -> int:
        msg_id = integer_param(params[0], 0, MESSAGE_ID_MAX)
        interval_us = float(params[1])
        if math.isnan(interval_us):
            raise Refused(MAV_RESULT_DENIED, "command_nan")
        if msg_id not in self.DEFAULT_RATES_HZ:
            # The heartbeat stays at its fixed rate; other messages are not streamed here.
            raise Refused(MAV_RESULT_DENIED, "message_not_streamable")
        state = ctx.link_state
        if interval_us == -1.0:
            state.intervals[msg_id] = None
        elif interval_us == 0.0:
            state.intervals[msg_id] = self._default_intervals[msg_id]
        elif math.isfinite(interval_us) and 0.0 < interval_us <= INT32_MAX:
            state.intervals[msg_id] = max(self.config.min_interval_s, interval_us * 1e-6)
        else:
            raise Refused(MAV_RESULT_DENIED, "command_out_of_range")
        state.next_due.pop(msg_id, None)   # the new schedule starts now
        return MAV_RESULT_ACCEPTED

    def _on_request_data_stream(self, message, ctx: Context) -> None:
        if not self._for_us(message.target_system, message.target_component):
            self.ignored["not_for_us"] += 1
            return
        group = self.DATA_STREAM_GROUPS.get(int(message.req_stream_id))
        start_stop = int(message.start_stop)
        if group is None or start_stop not in (0, 1):
            self.rejected["data_stream_invalid"] += 1
            return
        rate_hz = min(float(message.req_message_rate), self.config.max_stream_rate_hz)
        interval = None if start_stop == 0 or rate_hz <= 0.0 else max(
            self.config.min_interval_s, 1.0 / rate_hz)
        state = ctx.link_state
        for msg_id in group:
            state.intervals[msg_id] = interval
            state.next_due.pop(msg_id, None)

    def _check_gcs_presence(self, now: float) -> None:
        if not self._gcs_seen:
            return
        timeout = self.config.gcs_timeout_s
        alive = any(now - heard <= timeout for heard in self._gcs_heartbeats.values())
        if not alive and not self._gcs_lost:
            self._gcs_lost = True
            self._log.warning("ground station lost (no GCS heartbeat for %.1f s)", timeout)
            self.statustext(MAV_SEVERITY_WARNING, "GCS lost, continuing mission")
        elif alive and self._gcs_lost:
            self._gcs_lost = False
            self.statustext(MAV_SEVERITY_INFO, "GCS connected")

    @staticmethod
    def _next_due(due: Optional[float], now: float, interval: float) -> float:
        if due is None or now - due >= interval:
            return now + interval       # first time, or after a stall: restart, no burst
        return due + interval

    def _send_due(self, now: float) -> None:
        built: dict = {}
        for state in self._links:
            if state.link.closed or not state.link.has_peer:
                continue
            if state.next_heartbeat is None or now >= state.next_heartbeat:
                state.next_heartbeat = self._next_due(state.next_heartbeat, now,
                                                      self.config.heartbeat_period_s)
                self._send(state, self.heartbeat_message())
            for msg_id, interval in state.intervals.items():
                if interval is None:
                    continue
                due = state.next_due.get(msg_id)
                if due is not None and now < due:
                    continue
                state.next_due[msg_id] = self._next_due(due, now, interval)
                if msg_id not in built:
                    built[msg_id] = self._build_stream(msg_id)
                for message in built[msg_id]:
                    self._send(state, message)

    def _build_stream(self, msg_id: int) -> list:
        try:
            result = self._builders[msg_id]()
        except Exception:
            self._log.exception("building %s failed", self.STREAM_NAMES.get(msg_id, msg_id))
            result = None
        messages = [] if result is None else result if isinstance(result, list) else [result]
        if not messages:
            self.telemetry_skipped[self.STREAM_NAMES.get(msg_id, str(msg_id))] += 1
        return messages

    def capabilities(self) -> int:
        """``MAV_PROTOCOL_CAPABILITY`` bits that are true of this server."""
        bits = (mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_FLOAT     # MISSION_ITEM accepted
                | mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_INT
                | mavlink.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
                | mavlink.MAV_PROTOCOL_CAPABILITY_MAVLINK2)
        if self.param_server is not None:
            bits |= (mavlink.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT
                     | mavlink.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_C_CAST)
        return bits
