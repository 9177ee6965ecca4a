"""The MAVLink mission protocol, ground-station side: :class:`MissionClient` over a pymavlink
connection (``mavutil.mavlink_connection``), used by ``tools/mission.py`` and the tests. The
vehicle side and the protocol's table of answers are :mod:`mavlink_bridge.mission_protocol`."""
from __future__ import annotations

import logging
import time
from typing import Callable, Optional, Sequence

from pymavlink.dialects.v20 import ardupilotmega as _ardupilotmega

from .dialect.sailboat import (  # MAVLink numbers: the dialect is their one source
    MAV_CMD_MISSION_START, MAV_CMD_REQUEST_MESSAGE, MAV_RESULT_ACCEPTED, MAV_RESULT_IN_PROGRESS,
    MAVLINK_MSG_ID_HOME_POSITION)
from .mission import (MAV_MISSION_ACCEPTED, MAV_MISSION_TYPE_ALL, MAV_MISSION_TYPE_MISSION,
                      HomePosition, MissionItem, MissionItemError, mission_result_name)
from .mission_protocol import SPEC_TIMEOUTS, ProtocolTimeouts


class MissionError(Exception):
    """A mission operation that did not succeed."""


class MissionRefused(MissionError):
    """The vehicle answered an operation with an error ``MAV_MISSION_RESULT``.

    Attributes
    ----------
    operation : str
        ``"upload"``, ``"download"`` or ``"clear"``.
    result : int
        The ``MAV_MISSION_RESULT``.
    result_name : str
        Its enum name, e.g. ``"MAV_MISSION_UNSUPPORTED"``.
    seq : int or None
        The item being transferred when the answer came (the refused item of an upload), or
        None if the refusal answered the operation itself (e.g. the count).
    """

    def __init__(self, operation: str, result: int, seq: Optional[int] = None):
        self.operation = operation
        self.result = int(result)
        self.result_name = mission_result_name(self.result)
        self.seq = seq
        where = "" if seq is None else f" at item {seq}"
        super().__init__(f"{operation} refused by the vehicle{where}: {self.result_name}")


class MissionTimeout(MissionError):
    """No answer after the retries.

    Attributes
    ----------
    operation : str
    waiting_for : str
        What was expected.
    """

    def __init__(self, operation: str, waiting_for: str, attempts: int, timeout_s: float,
                 detail: str = ""):
        self.operation = operation
        self.waiting_for = waiting_for
        extra = f"; {detail}" if detail else ""
        super().__init__(f"{operation}: no {waiting_for} after {attempts} attempts "
                         f"{timeout_s:g} s apart{extra}")


class CommandRefused(MissionError):
    """A ``COMMAND_LONG`` answered with a ``MAV_RESULT`` other than ACCEPTED.

    Attributes
    ----------
    command : int
    result : int
    result_name : str
        E.g. ``"MAV_RESULT_DENIED"``.
    """

    def __init__(self, command: int, result: int):
        self.command = int(command)
        self.result = int(result)
        entry = _ardupilotmega.enums["MAV_RESULT"].get(self.result)
        self.result_name = entry.name if entry is not None else f"MAV_RESULT({self.result})"
        super().__init__(f"command {self.command} refused by the vehicle: {self.result_name}")


class MissionClient:
    """Ground-station side of the mission protocol over a pymavlink connection.

    Parameters
    ----------
    connection : pymavlink.mavutil.mavfile
        An open connection (``mavutil.mavlink_connection``); its ``source_system`` and
        ``source_component`` are this GCS's ids. Use MAVLink 2 (set ``MAVLINK20=1`` before
        importing ``pymavlink.mavutil``) so that ``mission_type`` is carried.
    target_system, target_component : int
        The vehicle; component 0 addresses every component of the system.
    timeouts : ProtocolTimeouts
        The GCS waits ``default_s`` for requests, counts and ACKs, ``item_s`` for items during
        a download, and resends up to ``max_retries`` times.
    progress : callable, optional
        ``progress(operation, done, total)`` as items go (``"upload"``, ``"download"``).
    clock : callable
        Monotonic clock (s).

    Notes
    -----
    Every exchange only takes messages from the target (and, where they carry a target, those
    addressed to this GCS or to everybody), so several ground stations can share one network.
    Messages of other types read meanwhile are dropped (the connection's ``messages`` cache
    still sees them).
    """

    def __init__(self, connection, target_system: int = 1, target_component: int = 1,
                 timeouts: ProtocolTimeouts = SPEC_TIMEOUTS,
                 progress: Optional[Callable] = None, clock: Callable = time.monotonic,
                 logger: Optional[logging.Logger] = None):
        self.conn = connection
        self.target_system = int(target_system)
        self.target_component = int(target_component)
        self.timeouts = timeouts
        self.progress = progress
        self.clock = clock
        self._log = logger or logging.getLogger(__name__)

    # -- operations -----------------------------------------------------------------------
    def upload(self, items: Sequence[MissionItem]) -> None:
        """Upload ``items`` as the vehicle's mission (sent with seq 0..n-1 in order).

        Raises
        ------
        MissionRefused
            With the vehicle's result and the item it refused (e.g. ``MAV_MISSION_UNSUPPORTED``
            at item 2, ``MAV_MISSION_NO_SPACE``, ``MAV_MISSION_DENIED``).
        MissionTimeout
            If the vehicle stops answering.
        """
        items = list(items)
        count = len(items)
        mav = self.conn.mav
        self._drain()

        def send_count():
            mav.mission_count_send(self.target_system, self.target_component, count,
                                   MAV_MISSION_TYPE_MISSION)

        send_count()
        last_sent: Optional[int] = None   # seq of the last item sent (None: only the count)
        highest_sent = -1
        attempts = 1
        while True:
            msg = self._wait(("MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK"),
                             self.timeouts.default_s, self._is_mission_type_mission)
            if msg is None:
                if attempts > self.timeouts.max_retries:
                    what = ("request for item 0" if last_sent is None
                            else f"request or ACK after item {last_sent}")
                    raise MissionTimeout("upload", what, attempts, self.timeouts.default_s)
                attempts += 1
                # Resend what is unanswered: the count, or the last item.
                if last_sent is None:
                    send_count()
                else:
                    self._send_item(items[last_sent], last_sent)
                continue
            if msg.get_type() == "MISSION_ACK":
                if int(msg.type) == MAV_MISSION_ACCEPTED:
                    if highest_sent == count - 1:
                        return
                    continue  # an ACCEPTED before the last item is not ours (stale)
                raise MissionRefused("upload", int(msg.type), last_sent)
            seq = int(msg.seq)
            if not 0 <= seq < count:
                self._log.warning("vehicle requested item %d of a %d-item upload", seq, count)
                continue
            attempts = 1
            self._send_item(items[seq], seq)
            last_sent = seq
            if seq > highest_sent:
                highest_sent = seq
                self._progress("upload", seq + 1, count)

    def download(self) -> list:
        """Download the vehicle's mission.

        Returns
        -------
        list of MissionItem
            Items in order (``current`` = 1 marks the vehicle's current item).

        Raises
        ------
        MissionRefused, MissionTimeout
        """
        mav = self.conn.mav
        reply = self._exchange(
            lambda: mav.mission_request_list_send(self.target_system, self.target_component,
                                                  MAV_MISSION_TYPE_MISSION),
            ("MISSION_COUNT", "MISSION_ACK"), self.timeouts.default_s,
            lambda m: self._is_mission_type_mission(m) and not self._is_accepted_ack(m),
            "download", "MISSION_COUNT")
        if reply.get_type() == "MISSION_ACK":
            raise MissionRefused("download", int(reply.type))
        count = int(reply.count)
        items = []
        for seq in range(count):
            reply = self._exchange(
                lambda s=seq: mav.mission_request_int_send(
                    self.target_system, self.target_component, s, MAV_MISSION_TYPE_MISSION),
                ("MISSION_ITEM_INT", "MISSION_ITEM", "MISSION_ACK"), self.timeouts.item_s,
                lambda m, s=seq: self._is_mission_type_mission(m) and (
                    (m.get_type() == "MISSION_ACK" and not self._is_accepted_ack(m))
                    or (m.get_type() != "MISSION_ACK" and int(m.seq) == s)),
                "download", f"item {seq}")
            if reply.get_type() == "MISSION_ACK":
                raise MissionRefused("download", int(reply.type), seq)
            try:
                items.append(MissionItem.from_message(reply))
            except MissionItemError as exc:
                mav.mission_ack_send(self.target_system, self.target_component, exc.result,
                                     MAV_MISSION_TYPE_MISSION)
                raise MissionRefused("download", exc.result, seq) from exc
            self._progress("download", seq + 1, count)
        mav.mission_ack_send(self.target_system, self.target_component, MAV_MISSION_ACCEPTED,
                             MAV_MISSION_TYPE_MISSION)
        return items

    def clear(self) -> None:
        """Clear the vehicle's mission (``MISSION_CLEAR_ALL`` -> ``MISSION_ACK``).

        Raises
        ------
        MissionRefused, MissionTimeout
        """
        mav = self.conn.mav
        reply = self._exchange(
            lambda: mav.mission_clear_all_send(self.target_system, self.target_component,
                                               MAV_MISSION_TYPE_MISSION),
            ("MISSION_ACK",), self.timeouts.default_s, self._is_mission_type_mission,
            "clear", "MISSION_ACK")
        if int(reply.type) != MAV_MISSION_ACCEPTED:
            raise MissionRefused("clear", int(reply.type))

    def set_current(self, seq: int) -> None:
        """Make item ``seq`` current (``MISSION_SET_CURRENT`` -> ``MISSION_CURRENT``).

        Raises
        ------
        MissionTimeout
            If no ``MISSION_CURRENT`` with ``seq`` arrives; the vehicle's ``STATUSTEXT``
            messages seen meanwhile (the spec's failure report) are in the message.
        """
        mav = self.conn.mav
        texts = []

        def accept(m):
            if m.get_type() == "STATUSTEXT":
                texts.append(str(m.text))
                return False
            return int(m.seq) == seq

        try:
            self._exchange(lambda: mav.mission_set_current_send(
                self.target_system, self.target_component, seq),
                ("MISSION_CURRENT", "STATUSTEXT"), self.timeouts.default_s, accept,
                "set current", f"MISSION_CURRENT with seq {seq}")
        except MissionTimeout as exc:
            if texts:
                raise MissionTimeout("set current", exc.waiting_for,
                                     self.timeouts.max_retries + 1, self.timeouts.default_s,
                                     "vehicle said: " + " | ".join(texts[-3:])) from None
            raise

    def start(self, first_item: int = 0, last_item: int = 0) -> None:
        """Start the mission (``COMMAND_LONG`` ``MAV_CMD_MISSION_START`` -> ``COMMAND_ACK``).

        Raises
        ------
        CommandRefused
            If the vehicle answers with another result than ``MAV_RESULT_ACCEPTED``.
        MissionTimeout
        """
        ack = self.command_long(MAV_CMD_MISSION_START, float(first_item), float(last_item))
        if int(ack.result) != MAV_RESULT_ACCEPTED:
            raise CommandRefused(MAV_CMD_MISSION_START, int(ack.result))

    def command_long(self, command: int, *params: float):
        """Send a ``COMMAND_LONG`` (up to 7 params) and return its final ``COMMAND_ACK``.

        Retransmissions increment ``confirmation``, as the command protocol asks; an
        ``IN_PROGRESS`` ack keeps the wait going.
        """
        values = list(params) + [0.0] * (7 - len(params))
        confirmation = [0]
        mav = self.conn.mav

        def send():
            mav.command_long_send(self.target_system, self.target_component, command,
                                  confirmation[0], *values)
            confirmation[0] = min(confirmation[0] + 1, 255)

        return self._exchange(
            send, ("COMMAND_ACK",), self.timeouts.default_s,
            lambda m: int(m.command) == command and int(m.result) != MAV_RESULT_IN_PROGRESS,
            "command", f"COMMAND_ACK for command {command}")

    def request_home(self) -> Optional[HomePosition]:
        """Ask for ``HOME_POSITION`` (``MAV_CMD_REQUEST_MESSAGE``); None if the vehicle has no
        home, refuses the request, or does not answer within the retries."""
        mav = self.conn.mav
        refused = []

        def accept(m):
            if m.get_type() == "COMMAND_ACK":
                if int(m.command) == MAV_CMD_REQUEST_MESSAGE and int(m.result) not in (
                        MAV_RESULT_ACCEPTED, MAV_RESULT_IN_PROGRESS):
                    refused.append(int(m.result))
                    return True
                return False
            return True

        try:
            reply = self._exchange(
                lambda: mav.command_long_send(self.target_system, self.target_component,
                                              MAV_CMD_REQUEST_MESSAGE, 0,
                                              float(MAVLINK_MSG_ID_HOME_POSITION),
                                              0, 0, 0, 0, 0, 0),
                ("HOME_POSITION", "COMMAND_ACK"), self.timeouts.default_s, accept,
                "home request", "HOME_POSITION")
        except MissionTimeout:
            return None
        if reply.get_type() != "HOME_POSITION":
            return None
        try:
            return HomePosition(int(reply.latitude), int(reply.longitude),
                                reply.altitude / 1000.0)
        except ValueError:
            self._log.warning("vehicle sent an invalid HOME_POSITION: %s", reply)
            return None

    # -- plumbing -------------------------------------------------------------------------
    #: At most this many already-received messages are dropped before an operation starts.
    DRAIN_MAX_MESSAGES = 1000

    def _drain(self) -> None:
        """Drop what has already arrived (e.g. a late ACK of a previous operation), so that an
        operation only sees answers sent after it began."""
        for _ in range(self.DRAIN_MAX_MESSAGES):
            if self.conn.recv_msg() is None:
                return

    def _send_item(self, item: MissionItem, seq: int) -> None:
        f = item.message_fields()
        self.conn.mav.mission_item_int_send(
            self.target_system, self.target_component, seq, f["frame"], f["command"],
            f["current"], f["autocontinue"], f["param1"], f["param2"], f["param3"],
            f["param4"], f["x"], f["y"], f["z"], MAV_MISSION_TYPE_MISSION)

    def _progress(self, operation: str, done: int, total: int) -> None:
        if self.progress is not None:
            self.progress(operation, done, total)

    @staticmethod
    def _is_mission_type_mission(msg) -> bool:
        return int(getattr(msg, "mission_type", MAV_MISSION_TYPE_MISSION)) in (
            MAV_MISSION_TYPE_MISSION, MAV_MISSION_TYPE_ALL)

    @staticmethod
    def _is_accepted_ack(msg) -> bool:
        return msg.get_type() == "MISSION_ACK" and int(msg.type) == MAV_MISSION_ACCEPTED

    def _for_us(self, msg) -> bool:
        if msg.get_srcSystem() != self.target_system:
            return False
        if self.target_component not in (0, msg.get_srcComponent()):
            return False
        if getattr(msg, "target_system", 0) not in (0, self.conn.source_system):
            return False
        if getattr(msg, "target_component", 0) not in (0, self.conn.source_component):
            return False
        return True

    def _wait(self, types, timeout_s: float, accept: Callable):
        """The first message of ``types`` from the target, for us, passing ``accept``; or None
        after ``timeout_s``."""
        deadline = self.clock() + timeout_s
        while True:
            remaining = deadline - self.clock()
            if remaining <= 0:
                return None
            msg = self.conn.recv_match(type=list(types), blocking=True, timeout=remaining)
            if msg is not None and self._for_us(msg) and accept(msg):
                return msg

    def _exchange(self, send: Callable, types, timeout_s: float, accept: Callable,
                  operation: str, waiting_for: str):
        """Send, wait for the answer, resend on timeout up to ``max_retries`` times."""
        attempts = self.timeouts.max_retries + 1
        self._drain()
        for _ in range(attempts):
            send()
            msg = self._wait(types, timeout_s, accept)
            if msg is not None:
                return msg
        raise MissionTimeout(operation, waiting_for, attempts, timeout_s)
