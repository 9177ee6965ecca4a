"""The MAVLink mission protocol, both ends.

:class:`MissionServer` is the vehicle side: a transport-agnostic state machine fed with received
pymavlink messages and the current monotonic time; it answers through a ``send`` callback and
keeps the mission in a :class:`~mavlink_bridge.mission.MissionStore`. :class:`MissionClient`, the
ground-station side, is in :mod:`mavlink_bridge.mission_client` (also importable from here).

Both follow the MAVLink mission protocol specification (mavlink.io, "Mission Protocol"):
upload ``MISSION_COUNT`` -> ``MISSION_REQUEST_INT`` (seq 0..n-1) -> ``MISSION_ITEM_INT`` ... ->
``MISSION_ACK``; download ``MISSION_REQUEST_LIST`` -> ``MISSION_COUNT`` -> ``MISSION_REQUEST_INT``
-> ``MISSION_ITEM_INT`` ... -> ``MISSION_ACK`` (from the GCS); ``MISSION_CLEAR_ALL`` ->
``MISSION_ACK``; ``MISSION_SET_CURRENT`` -> ``MISSION_CURRENT`` (or ``STATUSTEXT`` on failure);
plus ArduPilot's partial write (``MISSION_WRITE_PARTIAL_LIST``). The spec's timeouts and retries
are :class:`ProtocolTimeouts`' defaults: 1500 ms for a response in general, 250 ms for a
mission item, 5 retries.

Vehicle-side answers, per case (``docs/ground-station.md`` has the full table):

| situation | answer |
| --- | --- |
| upload complete, every item valid | ``MISSION_ACK`` ``MAV_MISSION_ACCEPTED``, mission replaced atomically |
| ``MISSION_COUNT`` of 0 | ``ACCEPTED``, mission emptied (the spec: same as a clear) |
| count above the capacity (e.g. 65535) | ``MAV_MISSION_NO_SPACE`` |
| unsupported command / frame | ``MAV_MISSION_UNSUPPORTED`` / ``MAV_MISSION_UNSUPPORTED_FRAME`` |
| bad latitude / longitude (range, NaN) | ``MAV_MISSION_INVALID_PARAM5_X`` / ``..._PARAM6_Y`` |
| bad param1..4 | ``MAV_MISSION_INVALID_PARAM1`` .. ``..._PARAM4`` |
| item seq outside the transfer (e.g. past the count); bad partial-write range; download request past the end | ``MAV_MISSION_INVALID_SEQUENCE`` |
| duplicate or out-of-order item | dropped, the expected item requested again (not an error) |
| a second GCS starts an upload during one | ``MAV_MISSION_DENIED`` to it, the ongoing one continues |
| item with no upload in progress from its sender | ``MAV_MISSION_ERROR`` ("not accepting mission items now"), except a repeat of the item an upload just ended on, which gets the same answer again (``ACCEPTED``, or the refusal: its ACK was lost) |
| no item after the item timeout | request repeated, at most ``max_retries`` times, then ``MAV_MISSION_OPERATION_CANCELLED`` and idle |
| mission type fence or rally | ``MAV_MISSION_UNSUPPORTED`` (``CLEAR_ALL`` with type ALL clears the mission) |
| mission file cannot be written | ``MAV_MISSION_ERROR`` |

Any refusal or abandonment leaves the previous mission intact.
"""
from __future__ import annotations

import logging
from dataclasses import dataclass, field
from typing import Callable, Optional, Sequence

from pymavlink.dialects.v20 import ardupilotmega as _ardupilotmega

from .mission import (
    MAV_MISSION_ACCEPTED, MAV_MISSION_DENIED, MAV_MISSION_ERROR, MAV_MISSION_INVALID_SEQUENCE,
    MAV_MISSION_OPERATION_CANCELLED, MAV_MISSION_TYPE_ALL,
    MAV_MISSION_TYPE_MISSION, MAV_MISSION_UNSUPPORTED, MissionItem,
    MissionItemError, MissionStore, check_count, decode_item, mission_result_name)
from .dialect.sailboat import (  # MAVLink numbers: the dialect is their one source
    MAV_SEVERITY_ERROR, MAV_SEVERITY_WARNING, MISSION_STATE_NO_MISSION, MISSION_STATE_UNKNOWN)

Sender = tuple  # (system id, component id) of a MAVLink peer

STATUSTEXT_MAX_CHARS = 50


@dataclass(frozen=True)
class ProtocolTimeouts:
    """Timeouts and retries of the mission protocol (the spec's "Timeouts and Retries")."""

    # Time to wait for any response other than a mission item before resending (s); > 0;
    # spec default 1.5 s ("Timeout (default): 1500 ms").
    default_s: float = 1.5
    # Time to wait for a mission item before requesting it again (s); > 0; spec default
    # 0.25 s ("Timeout (mission items): 250 ms").
    item_s: float = 0.25
    # Resends after the first attempt before the operation is given up; >= 0; spec default 5
    # ("Retries (max): 5").
    max_retries: int = 5

    def __post_init__(self):
        if not (self.default_s > 0 and self.item_s > 0 and self.max_retries >= 0):
            raise ValueError(f"invalid protocol timeouts {self}")

    @property
    def transaction_expiry_s(self) -> float:
        """How long the vehicle keeps a download snapshot or a completed upload's final ACK
        for repeats: the whole retry budget of a default-timeout exchange (s)."""
        return self.default_s * (self.max_retries + 1)


SPEC_TIMEOUTS = ProtocolTimeouts()


# =============================================================================================
# Vehicle side
# =============================================================================================
@dataclass
class _Upload:
    """An upload in progress (full, or partial write of items first..stop-1)."""

    partner: Sender
    first: int
    stop: int
    partial: bool
    next_seq: int
    requested_at: float
    items: list = field(default_factory=list)
    retries: int = 0


@dataclass
class _Download:
    """A download in progress: the mission as it was at MISSION_REQUEST_LIST."""

    items: tuple
    last_activity: float


class MissionServer:
    """Vehicle side of the mission protocol.

    Parameters
    ----------
    store : MissionStore
        The mission; replaced only when an upload completes successfully.
    send : callable
        ``send(message)`` with a pymavlink message object to transmit. Replies to a request
        carry ``target_system``/``target_component`` = the requester's ids: route them to that
        peer (or send them on the link they came from). ``MISSION_CURRENT`` and ``STATUSTEXT``
        have no target and are broadcasts (send them to every GCS).
    system_id, component_id : int
        This vehicle's ids. Messages are handled when their ``target_system`` is this system or
        0 (broadcast, as MAVLink routing defines) and their ``target_component`` this component
        or 0; others are ignored, as are messages from this vehicle's own ids.
    timeouts : ProtocolTimeouts
        The vehicle uses ``item_s`` and ``max_retries`` for uploads, and
        ``transaction_expiry_s`` for download snapshots.
    on_mission_changed : callable, optional
        ``on_mission_changed(items, current)`` after the mission was replaced (upload, partial
        write, clear), so the autopilot can reload guidance; called before the ``MISSION_ACK``
        is sent, so the GCS hears ACCEPTED only once the autopilot has the new mission.
    on_current_changed : callable, optional
        ``on_current_changed(seq)`` after ``MISSION_SET_CURRENT`` (or :meth:`set_current`),
        before ``MISSION_CURRENT`` is broadcast.
    mission_status : callable, optional
        ``mission_status() -> (mission_state, mission_mode)`` for ``MISSION_CURRENT`` (the
        ``MISSION_STATE`` enum and the autopilot's mission mode); by default NO_MISSION for an
        empty mission, UNKNOWN otherwise, and mode 0.
    statustext : callable, optional
        ``statustext(severity, text)`` for the texts the server says (a refused upload names
        the item and the reason), e.g. a ground-station server's, which chunks long texts; by
        default one STATUSTEXT through ``send``, cut at 50 characters.
    dialect : module, optional
        The pymavlink dialect module whose message classes are used (default
        ``pymavlink.dialects.v20.ardupilotmega``); any dialect that includes common.xml works.
    logger : logging.Logger, optional

    Notes
    -----
    The server never reads a clock: every entry point takes ``now``, a monotonic time (s).
    Call :meth:`update` periodically (at the autopilot's loop rate, at least every ``item_s``)
    so that item requests are repeated and stalled uploads abandoned. Not thread-safe: call it
    from one thread.
    """

    HANDLED_TYPES = frozenset({
        "MISSION_COUNT", "MISSION_ITEM_INT", "MISSION_ITEM", "MISSION_REQUEST_INT",
        "MISSION_REQUEST", "MISSION_REQUEST_LIST", "MISSION_ACK", "MISSION_CLEAR_ALL",
        "MISSION_SET_CURRENT", "MISSION_WRITE_PARTIAL_LIST"})

    def __init__(self, store: MissionStore, send: Callable, system_id: int = 1,
                 component_id: int = 1, timeouts: ProtocolTimeouts = SPEC_TIMEOUTS,
                 on_mission_changed: Optional[Callable] = None,
                 on_current_changed: Optional[Callable] = None,
                 mission_status: Optional[Callable] = None, dialect=None,
                 logger: Optional[logging.Logger] = None,
                 statustext: Optional[Callable] = None):
        self.store = store
        self._send = send
        self.system_id = int(system_id)
        self.component_id = int(component_id)
        self.timeouts = timeouts
        self.on_mission_changed = on_mission_changed
        self.on_current_changed = on_current_changed
        self.mission_status = mission_status
        self._say = statustext
        self._mav = dialect or _ardupilotmega
        self._log = logger or logging.getLogger(__name__)
        self._upload: Optional[_Upload] = None
        self._downloads: dict = {}
        # (partner, seq of the last item, time, result) of the last upload that ended on an
        # item (accepted, or refused at that item), so a repeat of that item (the GCS did not
        # get the ACK) is answered with the same result again.
        self._completed: Optional[tuple] = None
        self._handlers = {
            "MISSION_COUNT": self._on_count,
            "MISSION_WRITE_PARTIAL_LIST": self._on_partial_list,
            "MISSION_ITEM_INT": self._on_item,
            "MISSION_ITEM": self._on_item,
            "MISSION_REQUEST_LIST": self._on_request_list,
            "MISSION_REQUEST_INT": self._on_request,
            "MISSION_REQUEST": self._on_request,
            "MISSION_ACK": self._on_ack,
            "MISSION_CLEAR_ALL": self._on_clear_all,
            "MISSION_SET_CURRENT": self._on_set_current,
        }

    # -- public ---------------------------------------------------------------------------
    @property
    def upload_in_progress(self) -> bool:
        return self._upload is not None

    @property
    def upload_partner(self) -> Optional[Sender]:
        """(sysid, compid) of the GCS whose upload is in progress, or None."""
        return None if self._upload is None else self._upload.partner

    def handle_message(self, msg, now: float, sender: Optional[Sender] = None) -> bool:
        """Process one received message.

        Parameters
        ----------
        msg : pymavlink message
        now : float
            Monotonic time (s).
        sender : (int, int), optional
            The sender's (system id, component id); default: the message header's.

        Returns
        -------
        bool
            True if it was a mission-protocol message addressed to this vehicle (consumed),
            False otherwise (not a mission message, addressed elsewhere, or our own echo).
        """
        mtype = msg.get_type()
        handler = self._handlers.get(mtype)
        if handler is None:
            return False
        if sender is None:
            sender = (msg.get_srcSystem(), msg.get_srcComponent())
        sender = (int(sender[0]), int(sender[1]))
        if sender == (self.system_id, self.component_id):
            return False
        if getattr(msg, "target_system", 0) not in (0, self.system_id):
            return False
        if getattr(msg, "target_component", 0) not in (0, self.component_id):
            return False
        self.update(now)
        handler(msg, sender, now)
        return True

    def update(self, now: float) -> None:
        """Repeat an unanswered item request, abandon a stalled upload, expire old state."""
        up = self._upload
        if up is not None and now - up.requested_at >= self.timeouts.item_s:
            if up.retries >= self.timeouts.max_retries:
                self._upload = None
                self._log.warning(
                    "mission upload from %s abandoned: no item %d after %d requests; "
                    "previous mission kept", up.partner, up.next_seq, up.retries + 1)
                self._ack(up.partner, MAV_MISSION_OPERATION_CANCELLED)
            else:
                up.retries += 1
                self._request(up, now)
        expiry = self.timeouts.transaction_expiry_s
        for partner in [p for p, d in self._downloads.items() if now - d.last_activity > expiry]:
            del self._downloads[partner]
        if self._completed is not None and now - self._completed[2] > expiry:
            self._completed = None

    def set_current(self, seq: int) -> bool:
        """Make item ``seq`` current (``MISSION_SET_CURRENT``, or the autopilot's handler of
        ``MAV_CMD_DO_SET_MISSION_CURRENT``).

        On success ``MISSION_CURRENT`` is broadcast and ``on_current_changed(seq)`` called; on
        failure (no such item, or the store cannot be written) a ``STATUSTEXT`` warning is
        broadcast, as the spec requires, and nothing changes.

        Returns
        -------
        bool
            Whether the current item is now ``seq``.
        """
        count = len(self.store.items)
        if not 0 <= seq < count:
            self._statustext(MAV_SEVERITY_WARNING,
                             f"Mission: no item {seq} to set current ({count} items)")
            return False
        try:
            self.store.set_current(seq)
        except OSError as exc:
            self._log.error("cannot persist the current mission item: %s", exc)
            self._statustext(MAV_SEVERITY_ERROR, "Mission: cannot save current item")
            return False
        try:
            if self.on_current_changed is not None:
                self.on_current_changed(seq)
        finally:
            self._send(self.mission_current_message())
        return True

    def mission_current_message(self):
        """A ``MISSION_CURRENT`` for the store's current item (the autopilot streams it at 1 Hz)."""
        items = self.store.items
        if self.mission_status is not None:
            state, mode = self.mission_status()
        else:
            state = MISSION_STATE_NO_MISSION if not items else MISSION_STATE_UNKNOWN
            mode = 0
        return self._mav.MAVLink_mission_current_message(
            seq=self.store.current, total=len(items), mission_state=state, mission_mode=mode)

    def home_position_message(self, time_usec: int = 0):
        """A ``HOME_POSITION`` for the store's home, or None when home is not set."""
        home = self.store.home
        if home is None:
            return None
        altitude_mm = int(round(home.altitude_m * 1000.0))
        return self._mav.MAVLink_home_position_message(
            latitude=home.latitude_e7, longitude=home.longitude_e7, altitude=altitude_mm,
            x=0.0, y=0.0, z=0.0, q=[1.0, 0.0, 0.0, 0.0], approach_x=0.0, approach_y=0.0,
            approach_z=0.0, time_usec=time_usec)

    # -- sending --------------------------------------------------------------------------
    def _ack(self, partner: Sender, result: int, mission_type: int = MAV_MISSION_TYPE_MISSION):
        self._send(self._mav.MAVLink_mission_ack_message(
            target_system=partner[0], target_component=partner[1], type=result,
            mission_type=mission_type))

    def _request(self, up: _Upload, now: float, restart_timer: bool = True) -> None:
        if restart_timer:
            up.requested_at = now
        self._send(self._mav.MAVLink_mission_request_int_message(
            target_system=up.partner[0], target_component=up.partner[1], seq=up.next_seq,
            mission_type=MAV_MISSION_TYPE_MISSION))

    def _statustext(self, severity: int, text: str) -> None:
        if self._say is not None:
            self._say(severity, text)
            return
        self._send(self._mav.MAVLink_statustext_message(
            severity=severity, text=text[:STATUSTEXT_MAX_CHARS].encode("ascii", "replace")))

    # -- upload ---------------------------------------------------------------------------
    def _busy_with_other(self, sender: Sender) -> bool:
        return self._upload is not None and self._upload.partner != sender

    def _on_count(self, msg, sender: Sender, now: float) -> None:
        mission_type = int(getattr(msg, "mission_type", MAV_MISSION_TYPE_MISSION))
        if mission_type != MAV_MISSION_TYPE_MISSION:
            self._ack(sender, MAV_MISSION_UNSUPPORTED, mission_type)
            return
        if self._busy_with_other(sender):
            self._log.info("mission upload from %s denied: upload from %s in progress",
                           sender, self._upload.partner)
            self._ack(sender, MAV_MISSION_DENIED)
            return
        self._upload = None  # a new MISSION_COUNT from the same GCS restarts its upload
        count = int(msg.count)
        try:
            check_count(count, self.store.limits)
        except MissionItemError as exc:
            self._log.info("mission upload from %s refused: %s", sender, exc)
            self._ack(sender, exc.result)
            return
        if count == 0:
            self._commit(sender, (), 0, now, final_seq=-1)
            return
        self._upload = _Upload(partner=sender, first=0, stop=count, partial=False, next_seq=0,
                               requested_at=now)
        self._request(self._upload, now)

    def _on_partial_list(self, msg, sender: Sender, now: float) -> None:
        mission_type = int(getattr(msg, "mission_type", MAV_MISSION_TYPE_MISSION))
        if mission_type != MAV_MISSION_TYPE_MISSION:
            self._ack(sender, MAV_MISSION_UNSUPPORTED, mission_type)
            return
        if self._busy_with_other(sender):
            self._ack(sender, MAV_MISSION_DENIED)
            return
        self._upload = None
        start, end = int(msg.start_index), int(msg.end_index)
        count = len(self.store.items)
        # common.xml: start <= the current list size (no gap), end >= start.
        if start < 0 or end < start or start > count:
            self._log.info("partial write %d..%d refused (mission has %d items)", start, end,
                           count)
            self._ack(sender, MAV_MISSION_INVALID_SEQUENCE)
            return
        try:
            check_count(max(count, end + 1), self.store.limits)
        except MissionItemError as exc:
            self._ack(sender, exc.result)
            return
        self._upload = _Upload(partner=sender, first=start, stop=end + 1, partial=True,
                               next_seq=start, requested_at=now)
        self._request(self._upload, now)

    def _on_item(self, msg, sender: Sender, now: float) -> None:
        mission_type = int(getattr(msg, "mission_type", MAV_MISSION_TYPE_MISSION))
        seq = int(msg.seq)
        up = self._upload
        if mission_type != MAV_MISSION_TYPE_MISSION:
            # Belongs to a fence/rally transfer we do not support; an upload stays as it is.
            self._ack(sender, MAV_MISSION_UNSUPPORTED, mission_type)
            return
        if up is None or up.partner != sender:
            done = self._completed
            if done is not None and done[0] == sender and done[1] == seq:
                self._ack(sender, done[3])
            else:
                self._ack(sender, MAV_MISSION_ERROR)
            return
        if not up.first <= seq < up.stop:
            self._upload = None
            self._log.info("mission upload from %s cancelled: item %d outside %d..%d",
                           sender, seq, up.first, up.stop - 1)
            self._ack(sender, MAV_MISSION_INVALID_SEQUENCE)
            return
        if seq != up.next_seq:
            # Duplicate or out of order: drop it, ask for the expected one (not an error). The
            # item timer keeps running, so a GCS that only ever sends wrong items is still
            # given up on after the retries.
            self._request(up, now, restart_timer=False)
            return
        try:
            item = decode_item(msg, self.store.limits)
        except MissionItemError as exc:
            self._upload = None
            self._completed = (sender, seq, now, exc.result)
            self._log.info("mission upload from %s refused at item %d: %s", sender, seq, exc)
            # MAVProxy and QGroundControl show only the ACK's code: say which item and why.
            self._statustext(MAV_SEVERITY_WARNING,
                             f"Mission upload refused: item {seq}: {exc.reason}")
            self._ack(sender, exc.result)
            return
        up.items.append(item)
        up.next_seq += 1
        up.retries = 0
        if up.next_seq < up.stop:
            self._request(up, now)
            return
        self._upload = None
        if up.partial:
            old = self.store.items
            if up.first > len(old):  # the mission was cleared meanwhile
                self._ack(sender, MAV_MISSION_INVALID_SEQUENCE)
                return
            new = old[:up.first] + tuple(up.items) + old[up.stop:]
            current = self.store.current if self.store.current < len(new) else 0
        else:
            # Item 0 is home in ArduPilot's convention: the mission starts at 1.
            new = tuple(up.items)
            current = 1 if self.store.home_item and len(new) > 1 else 0
        self._commit(sender, new, current, now, final_seq=up.stop - 1)

    def _commit(self, partner: Sender, items: Sequence[MissionItem], current: int, now: float,
                final_seq: int) -> None:
        try:
            self.store.replace(items, current)
        except MissionItemError as exc:
            self._ack(partner, exc.result)
            return
        except OSError as exc:
            self._log.error("mission from %s not saved (%s); previous mission kept", partner, exc)
            self._ack(partner, MAV_MISSION_ERROR)
            return
        self._downloads.pop(partner, None)
        self._completed = (partner, final_seq, now, MAV_MISSION_ACCEPTED)
        self._log.info("mission of %d items from %s accepted", len(items), partner)
        self._notify_mission_changed_then_ack(partner, MAV_MISSION_TYPE_MISSION)

    def _notify_mission_changed_then_ack(self, partner: Sender, mission_type: int) -> None:
        # The autopilot adopts the new mission before the GCS hears ACCEPTED, so a
        # MISSION_START sent right after the ACK runs the new mission.
        try:
            if self.on_mission_changed is not None:
                self.on_mission_changed(self.store.items, self.store.current)
        finally:
            self._ack(partner, MAV_MISSION_ACCEPTED, mission_type)

    # -- download -------------------------------------------------------------------------
    def _on_request_list(self, msg, sender: Sender, now: float) -> None:
        mission_type = int(getattr(msg, "mission_type", MAV_MISSION_TYPE_MISSION))
        if mission_type != MAV_MISSION_TYPE_MISSION:
            self._ack(sender, MAV_MISSION_UNSUPPORTED, mission_type)
            return
        items = self.store.items
        if items:
            self._downloads[sender] = _Download(items, now)
        else:
            self._downloads.pop(sender, None)
        self._send(self._mav.MAVLink_mission_count_message(
            target_system=sender[0], target_component=sender[1], count=len(items),
            mission_type=MAV_MISSION_TYPE_MISSION))

    def _on_request(self, msg, sender: Sender, now: float) -> None:
        # MISSION_REQUEST (deprecated) is answered with MISSION_ITEM_INT too, as the spec says.
        mission_type = int(getattr(msg, "mission_type", MAV_MISSION_TYPE_MISSION))
        if mission_type != MAV_MISSION_TYPE_MISSION:
            self._ack(sender, MAV_MISSION_UNSUPPORTED, mission_type)
            return
        download = self._downloads.get(sender)
        items = download.items if download is not None else self.store.items
        seq = int(msg.seq)
        if not 0 <= seq < len(items):
            self._downloads.pop(sender, None)
            self._ack(sender, MAV_MISSION_INVALID_SEQUENCE)
            return
        if download is not None:
            download.last_activity = now
        fields_ = items[seq].message_fields()
        fields_["current"] = 1 if seq == self.store.current else 0
        self._send(self._mav.MAVLink_mission_item_int_message(
            target_system=sender[0], target_component=sender[1], **fields_))

    def _on_ack(self, msg, sender: Sender, now: float) -> None:
        self._downloads.pop(sender, None)  # end of a download (accepted or not)
        up = self._upload
        if up is not None and up.partner == sender and int(msg.type) != MAV_MISSION_ACCEPTED:
            self._upload = None
            self._log.info("mission upload cancelled by %s (%s); previous mission kept", sender,
                           mission_result_name(int(msg.type)))

    # -- clear, set current ---------------------------------------------------------------
    def _on_clear_all(self, msg, sender: Sender, now: float) -> None:
        mission_type = int(getattr(msg, "mission_type", MAV_MISSION_TYPE_MISSION))
        if mission_type not in (MAV_MISSION_TYPE_MISSION, MAV_MISSION_TYPE_ALL):
            self._ack(sender, MAV_MISSION_UNSUPPORTED, mission_type)
            return
        if self._upload is not None and self._upload.partner == sender:
            self._upload = None
        try:
            self.store.clear()
        except OSError as exc:
            self._log.error("mission clear not saved (%s); mission kept", exc)
            self._ack(sender, MAV_MISSION_ERROR, mission_type)
            return
        self._downloads.pop(sender, None)
        self._notify_mission_changed_then_ack(sender, mission_type)

    def _on_set_current(self, msg, sender: Sender, now: float) -> None:
        self.set_current(int(msg.seq))


_CLIENT_NAMES = ("MissionClient", "MissionError", "MissionRefused", "MissionTimeout",
                 "CommandRefused")


def __getattr__(name):
    # The ground-station side lives in mission_client.py (which imports this module).
    if name in _CLIENT_NAMES:
        from . import mission_client
        return getattr(mission_client, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
