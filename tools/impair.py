"""Link impairment relay: a UDP relay between two MAVLink endpoints that drops, delays, jitters,
duplicates and reorders datagrams at configured, seeded rates and counts what it did.

Placement::

    endpoint A  --->  listen socket  [ relay ]  B-side socket  --->  endpoint B (target)
    (udpout)    <---                 [       ]                <---  (udpin)

A sends to the relay's listen address. The relay learns A's address from the first datagram, as a
``udpin`` end would, and re-learns it whenever a datagram arrives from another address (A moved or
restarted on a new ephemeral port). Everything from A is forwarded to the target B from a second,
ephemeral socket; everything arriving on that socket (B's replies) goes back to the last known A.
Datagrams from B that arrive before any A is known have nowhere to go and are counted as
``no_peer``. The B-side socket accepts datagrams from any source: it is an ephemeral port that only
B learns about, and B may answer from another address than the one it was sent to (a target
``0.0.0.0`` or a host name answers from ``127.0.0.1``, for instance).

Each direction (``a_to_b``, ``b_to_a``) has its own :class:`Impairment` and its own random stream.
The impairment model of one datagram, in this order:

1. loss: dropped with probability ``loss``;
2. delay: ``delay_s + jitter_s * (2 u - 1)`` with ``u`` uniform in [0, 1), so "20 +- 10 ms" means
   uniform in [10, 30] ms (mean 20 ms, standard deviation ``jitter_s / sqrt(3)`` = 5.77 ms);
3. order: with ``preserve_order=True`` (the default; real networks mostly keep order, since their
   jitter comes from queues) a datagram is never delivered before the one received before it in
   the same direction, so jitter alone never reorders: a datagram whose drawn delay would overtake
   its predecessor waits for it instead (in a stream denser than ``2 jitter_s`` the delay then
   exceeds the drawn one). With ``preserve_order=False`` each datagram keeps its drawn delay and
   jitter reorders freely;
4. reorder: with probability ``reorder`` the datagram is held back a further ``reorder_delay_s``
   outside the order constraint, so the datagrams that follow within that time overtake it;
5. duplicate: with probability ``duplicate`` a second copy is sent right after the first, at the
   same scheduled time (duplicates on real links come from link-layer retransmission and arrive
   adjacent).

Deliveries are kept in a heap by scheduled time and sent by one selector-driven thread, so delays
are met to about a millisecond (``selectors`` waits in whole milliseconds, rounded up; the
measured lateness is in the counts). Four uniform variates are drawn per received datagram
whatever the configuration, so the decisions are a pure function of the seed, the direction and
the sequence of arrival times, and changing one rate leaves the other decisions of the stream
unchanged. :class:`ImpairmentModel` exposes that decision function for tests.

Library use::

    from tools.impair import Impairment, UdpRelay

    link = Impairment(loss=0.1, delay_s=0.020, jitter_s=0.010, seed=1)
    with UdpRelay(listen=("127.0.0.1", 0), target=("127.0.0.1", 14550),
                  a_to_b=link, b_to_a=link) as relay:
        port = relay.listen_address[1]     # point endpoint A at this port
        ...
        print(relay.counts["a_to_b"].dropped)

Command line: ``python -m tools.impair --help``. See ``docs/impair.md``.
"""
from __future__ import annotations

import argparse
import dataclasses
import heapq
import json
import math
import selectors
import signal
import socket
import sys
import threading
import time
from typing import Optional

from tools.impairment import (  # noqa: F401  (the model is part of this module's API)
    DIRECTIONS, Decision, DirectionCounts, FINE_WAIT_S, Impairment, ImpairmentModel,
    MAIN_POLL_S, MAX_DATAGRAM_BYTES, MAX_DELAY_S, MAX_READS_PER_WAKE, SOCKET_BUFFER_BYTES,
    STOP_JOIN_TIMEOUT_S, check_address, free_udp_port, open_udp_socket, parse_address,
    resolve_address)


# ---------------------------------------------------------------------------------------------
# The relay
# ---------------------------------------------------------------------------------------------
_A_SIDE, _B_SIDE, _WAKE = "a", "b", "wake"


class UdpRelay:
    """UDP relay between endpoint A (sends to ``listen``) and endpoint B (at ``target``).

    Parameters
    ----------
    listen : (str, int) or str
        Address the relay listens on for A, ``(host, port)`` or ``"HOST:PORT"``; port 0 lets the
        kernel choose (read it back from :attr:`listen_address` after :meth:`start`).
    target : (str, int) or str
        Address of endpoint B (a listening ``udpin`` end).
    a_to_b, b_to_a : Impairment, optional
        Impairment of each direction; default none. The same object may be given to both.

    Notes
    -----
    Sockets are opened by :meth:`start` and always closed by :meth:`stop`, which the context
    manager calls on exit, exception or not. A relay runs once: start it again and it raises.
    All timing uses ``time.monotonic``.
    """

    def __init__(self, listen, target, a_to_b: Optional[Impairment] = None,
                 b_to_a: Optional[Impairment] = None):
        self._listen_request = check_address(listen, "listen")
        self._target_request = check_address(target, "target")
        impairments = {"a_to_b": a_to_b if a_to_b is not None else Impairment(),
                       "b_to_a": b_to_a if b_to_a is not None else Impairment()}
        self._models = {name: ImpairmentModel(imp, name) for name, imp in impairments.items()}
        self._counts = {name: DirectionCounts() for name in DIRECTIONS}
        self._lock = threading.Lock()          # guards counts, models and the A address
        self._lifecycle_lock = threading.Lock()
        self._heap: list = []                  # (due_s, sequence, direction, destination, payload, delay_s)
        self._sequence = 0
        self._a_address = None
        self._peer_changes = 0
        self._listen_socket = None
        self._b_socket = None
        self._wake_reader = None
        self._wake_writer = None
        self._selector = None
        self._target_address = None
        self._thread: Optional[threading.Thread] = None
        self._stopping = False
        self._started = False
        self._stopped = False
        self._error: Optional[BaseException] = None

    # -- lifecycle ------------------------------------------------------------------------------
    def start(self) -> "UdpRelay":
        """Open and bind both sockets and start the relay thread. Returns the relay.

        Raises
        ------
        OSError
            When a socket cannot be bound (e.g. the listen port is taken); nothing stays open.
        RuntimeError
            When the relay was started before.
        """
        with self._lifecycle_lock:
            if self._started:
                raise RuntimeError("a UdpRelay runs once: create a new one to start again")
            self._started = True
            opened = []
            try:
                listen_family, listen_sockaddr = resolve_address(*self._listen_request, passive=True)
                target_family, self._target_address = resolve_address(*self._target_request, passive=False)
                self._listen_socket = open_udp_socket(listen_family, listen_sockaddr)
                opened.append(self._listen_socket)
                wildcard = ("::", 0) if target_family == socket.AF_INET6 else ("0.0.0.0", 0)
                self._b_socket = open_udp_socket(target_family, wildcard)
                opened.append(self._b_socket)
                self._wake_reader, self._wake_writer = socket.socketpair()
                opened += [self._wake_reader, self._wake_writer]
                self._wake_reader.setblocking(False)
                self._wake_writer.setblocking(False)
                self._selector = selectors.DefaultSelector()
                self._selector.register(self._listen_socket, selectors.EVENT_READ, _A_SIDE)
                self._selector.register(self._b_socket, selectors.EVENT_READ, _B_SIDE)
                self._selector.register(self._wake_reader, selectors.EVENT_READ, _WAKE)
                self._thread = threading.Thread(target=self._run, name="udp-impair-relay", daemon=True)
                self._thread.start()
            except BaseException:
                if self._selector is not None:
                    self._selector.close()
                for sock in opened:
                    sock.close()
                self._stopped = True
                raise
        return self

    def stop(self) -> None:
        """Stop the relay thread and close every socket (idempotent).

        Copies still scheduled are discarded and counted in ``unsent_at_stop``.

        Raises
        ------
        RuntimeError
            After closing everything, if the relay thread had failed (the cause is chained).
        """
        self._shutdown()
        if self._error is not None:
            raise RuntimeError("the relay thread failed") from self._error

    def _shutdown(self) -> None:
        with self._lifecycle_lock:
            if self._stopped or not self._started:
                self._stopped = True
                return
            self._stopped = True
            self._stopping = True
            try:
                try:
                    self._wake_writer.send(b"x")
                except OSError:
                    pass  # the wake pipe is full: the thread is awake anyway
                if self._thread is not None:
                    self._thread.join(STOP_JOIN_TIMEOUT_S)
            finally:
                with self._lock:
                    for entry in self._heap:
                        self._counts[entry[2]].unsent_at_stop += 1
                    self._heap.clear()
                self._selector.close()
                for sock in (self._listen_socket, self._b_socket, self._wake_reader, self._wake_writer):
                    sock.close()

    def __enter__(self) -> "UdpRelay":
        return self.start()

    def __exit__(self, exc_type, exc, traceback) -> None:
        self._shutdown()
        if exc_type is None and self._error is not None:
            raise RuntimeError("the relay thread failed") from self._error

    # -- state ----------------------------------------------------------------------------------
    @property
    def listen_address(self):
        """The address A sends to, as bound (the real port when 0 was asked for)."""
        if self._listen_socket is None:
            raise RuntimeError("the relay is not started")
        return self._listen_socket.getsockname()

    @property
    def b_side_address(self):
        """Local address of the socket that talks to B (B sees datagrams coming from it)."""
        if self._b_socket is None:
            raise RuntimeError("the relay is not started")
        return self._b_socket.getsockname()

    @property
    def target_address(self):
        """The resolved address of B."""
        return self._target_address

    @property
    def a_address(self):
        """The last address heard from A, or None before the first datagram."""
        with self._lock:
            return self._a_address

    @property
    def peer_changes(self) -> int:
        """How many times A's address changed after it was first learned."""
        with self._lock:
            return self._peer_changes

    @property
    def counts(self) -> dict:
        """Snapshot ``{"a_to_b": DirectionCounts, "b_to_a": DirectionCounts}``."""
        with self._lock:
            return {name: dataclasses.replace(counts) for name, counts in self._counts.items()}

    @property
    def pending(self) -> int:
        """Copies scheduled and not yet sent."""
        with self._lock:
            return len(self._heap)

    @property
    def running(self) -> bool:
        """True while the relay thread is alive."""
        return self._thread is not None and self._thread.is_alive()

    @property
    def error(self) -> Optional[BaseException]:
        """The exception that ended the relay thread, if any."""
        return self._error

    def impairment(self, direction: str) -> Impairment:
        """The impairment currently applied in ``direction``."""
        with self._lock:
            return self._models[direction].impairment

    def set_impairment(self, a_to_b: Optional[Impairment] = None,
                       b_to_a: Optional[Impairment] = None) -> None:
        """Change the impairment of one or both directions while running (e.g. ``loss=1.0`` for an
        outage, then back). A new decision stream starts from the new impairment's seed; datagrams
        already scheduled keep their schedule, and with ``preserve_order`` the new stream still
        waits for them."""
        with self._lock:
            for name, impairment in (("a_to_b", a_to_b), ("b_to_a", b_to_a)):
                if impairment is None:
                    continue
                model = ImpairmentModel(impairment, name)
                model.order_horizon_s = self._models[name].order_horizon_s
                self._models[name] = model

    def drain(self, timeout_s: float = 1.0) -> bool:
        """Wait until every scheduled copy has been sent, at most ``timeout_s`` s. Returns True
        when nothing is pending."""
        deadline = time.monotonic() + timeout_s
        while self.pending:
            if time.monotonic() >= deadline or not self.running:
                return self.pending == 0
            time.sleep(0.0005)
        return True

    # -- the relay thread -----------------------------------------------------------------------
    def _run(self) -> None:
        try:
            while not self._stopping:
                wait_s = self._send_due()
                if wait_s is None:
                    events = self._selector.select(None)
                elif wait_s > FINE_WAIT_S:
                    # selectors round the timeout up to whole milliseconds: wake up to
                    # FINE_WAIT_S early and finish the wait below with a fine sleep.
                    events = self._selector.select(wait_s - FINE_WAIT_S)
                else:
                    events = self._selector.select(0)
                    if not events:
                        time.sleep(wait_s)
                        continue
                for key, _ in events:
                    if key.data == _WAKE:
                        try:
                            self._wake_reader.recv(64)
                        except OSError:
                            pass  # nothing left to read: the wake-up already happened
                    else:
                        self._read(key.fileobj, key.data)
        except BaseException as exc:  # recorded and re-raised by stop()
            self._error = exc

    def _send_due(self):
        """Send every copy whose time has come; return the wait until the next one (None: none)."""
        heap = self._heap
        now = time.monotonic()
        while heap and heap[0][0] <= now:
            with self._lock:
                due_s, _, direction, destination, payload, delay_s = heapq.heappop(heap)
            sock = self._b_socket if direction == "a_to_b" else self._listen_socket
            lateness_s = now - due_s
            # Counted before the send, so that a receiver that has the datagram sees it counted.
            with self._lock:
                counts = self._counts[direction]
                counts.forwarded += 1
                counts.bytes_forwarded += len(payload)
                counts.delay_sum_s += delay_s
                counts.lateness_sum_s += lateness_s
                if lateness_s > counts.lateness_max_s:
                    counts.lateness_max_s = lateness_s
            try:
                sock.sendto(payload, destination)
            except OSError:
                with self._lock:
                    counts.forwarded -= 1
                    counts.bytes_forwarded -= len(payload)
                    counts.delay_sum_s -= delay_s
                    counts.lateness_sum_s -= lateness_s
                    counts.send_errors += 1
            now = time.monotonic()
        if not heap:
            return None
        return max(0.0, heap[0][0] - time.monotonic())

    def _read(self, sock, side) -> None:
        direction = "a_to_b" if side == _A_SIDE else "b_to_a"
        for _ in range(MAX_READS_PER_WAKE):
            try:
                payload, source = sock.recvfrom(MAX_DATAGRAM_BYTES)
            except (BlockingIOError, InterruptedError):
                return
            except OSError:
                continue  # an ICMP error reported on the socket (Windows, IP_RECVERR): skip it
            arrival_s = time.monotonic()
            with self._lock:
                counts = self._counts[direction]
                counts.received += 1
                counts.bytes_received += len(payload)
                if side == _A_SIDE:
                    if source != self._a_address:
                        if self._a_address is not None:
                            self._peer_changes += 1
                        self._a_address = source
                    destination = self._target_address
                else:
                    destination = self._a_address
                    if destination is None:
                        counts.no_peer += 1
                        continue
                decision = self._models[direction].decide(arrival_s)
                if decision.dropped:
                    counts.dropped += 1
                    continue
                if decision.delay_s > 0.0:
                    counts.delayed += 1
                if decision.reordered:
                    counts.reordered += 1
                if decision.duplicated:
                    counts.duplicated += 1
                for _copy in range(decision.copies):
                    self._sequence += 1
                    heapq.heappush(self._heap, (decision.delivery_s, self._sequence, direction,
                                                destination, payload, decision.delay_s))


# ---------------------------------------------------------------------------------------------
# Command line
# ---------------------------------------------------------------------------------------------
_EXAMPLES = """\
examples:
  # the vehicle link: the SITL listens (udpin) on 9005, the autopilot is pointed (udpout) at
  # 15005 instead; 10 % loss and 20 +- 10 ms delay both ways:
  python -m tools.impair --listen 127.0.0.1:15005 --target 127.0.0.1:9005 \\
      --loss 0.1 --delay-ms 20 --jitter-ms 10 --duplicate 0.01 --reorder 0.01 --seed 1

  # the GCS link: the autopilot sends (udpout) to 14550 as usual, the ground station listens
  # on 14560; lossy telemetry (autopilot to ground station) only, for 60 s, counts as JSON:
  python -m tools.impair --listen 127.0.0.1:14550 --target 127.0.0.1:14560 \\
      --a-to-b loss=0.3,delay-ms=50 --duration 60 --json counts.json

per-direction SPEC: comma-separated KEY=VALUE with KEY one of
  loss, delay-ms, jitter-ms, duplicate, reorder, reorder-delay-ms, preserve-order (true/false), seed;
  it overrides the common options for that direction only.
"""

_SPEC_KEYS = {
    "loss": ("loss", float, 1.0),
    "delay-ms": ("delay_s", float, 1e-3),
    "jitter-ms": ("jitter_s", float, 1e-3),
    "duplicate": ("duplicate", float, 1.0),
    "reorder": ("reorder", float, 1.0),
    "reorder-delay-ms": ("reorder_delay_s", float, 1e-3),
    "preserve-order": ("preserve_order", bool, None),
    "seed": ("seed", int, None),
}


def parse_direction_spec(spec: str) -> dict:
    """Parse a per-direction override ``"loss=0.2,delay-ms=50"`` into Impairment keyword arguments
    (milliseconds converted to seconds). Raises ValueError naming the bad item."""
    overrides = {}
    for item in filter(None, (part.strip() for part in spec.split(","))):
        key, sep, value = item.partition("=")
        key = key.strip().replace("_", "-")
        if not sep or key not in _SPEC_KEYS:
            raise ValueError(f"{item!r}: expected KEY=VALUE with KEY one of {', '.join(_SPEC_KEYS)}")
        field_name, kind, scale = _SPEC_KEYS[key]
        value = value.strip()
        try:
            if kind is bool:
                if value.lower() not in ("true", "false", "1", "0", "yes", "no"):
                    raise ValueError(value)
                overrides[field_name] = value.lower() in ("true", "1", "yes")
            elif kind is int:
                overrides[field_name] = int(value)
            else:
                overrides[field_name] = float(value) * scale
        except ValueError:
            raise ValueError(f"{item!r}: {value!r} is not a valid {key}") from None
    return overrides


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``python -m tools.impair``."""
    parser = argparse.ArgumentParser(
        prog="python -m tools.impair",
        description="UDP relay between MAVLink endpoint A (which sends to --listen) and endpoint B "
                    "(--target) that drops, delays, jitters, duplicates and reorders datagrams at "
                    "seeded rates and prints counts of what it did. Delay is uniform in "
                    "[delay - jitter, delay + jitter].",
        epilog=_EXAMPLES, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--listen", required=True, metavar="HOST:PORT",
                        help="address endpoint A sends to (the relay learns A from its datagrams)")
    parser.add_argument("--target", required=True, metavar="HOST:PORT",
                        help="address of endpoint B (a listening udpin end)")
    common = parser.add_argument_group("impairment, both directions")
    common.add_argument("--loss", type=float, default=0.0, help="drop probability, 0-1 (default 0)")
    common.add_argument("--delay-ms", type=float, default=0.0, help="base one-way delay, ms (default 0)")
    common.add_argument("--jitter-ms", type=float, default=0.0,
                        help="half-width of the uniform delay spread, ms, at most --delay-ms (default 0)")
    common.add_argument("--duplicate", type=float, default=0.0, help="duplicate probability, 0-1 (default 0)")
    common.add_argument("--reorder", type=float, default=0.0,
                        help="probability that a datagram is held back and overtaken, 0-1 (default 0)")
    common.add_argument("--reorder-delay-ms", type=float, default=20.0,
                        help="hold-back of a reordered datagram, ms (default 20)")
    common.add_argument("--preserve-order", action=argparse.BooleanOptionalAction, default=True,
                        help="jitter never reorders (default); --no-preserve-order lets it")
    common.add_argument("--seed", type=int, default=0, help="seed of the decision streams (default 0)")
    per_direction = parser.add_argument_group("per-direction overrides")
    per_direction.add_argument("--a-to-b", default="", metavar="SPEC", help="overrides for A to B")
    per_direction.add_argument("--b-to-a", default="", metavar="SPEC", help="overrides for B to A")
    run = parser.add_argument_group("run")
    run.add_argument("--interval", type=float, default=5.0,
                     help="seconds between count reports, 0 for none until exit (default 5)")
    run.add_argument("--duration", type=float, default=None, help="exit after this many seconds")
    run.add_argument("--json", metavar="FILE", default=None, help="write the final counts to FILE as JSON")
    return parser


def impairments_from_args(args) -> dict:
    """``{"a_to_b": Impairment, "b_to_a": Impairment}`` from parsed arguments (ValueError if invalid)."""
    common = dict(loss=args.loss, delay_s=args.delay_ms * 1e-3, jitter_s=args.jitter_ms * 1e-3,
                  duplicate=args.duplicate, reorder=args.reorder,
                  reorder_delay_s=args.reorder_delay_ms * 1e-3, preserve_order=args.preserve_order,
                  seed=args.seed)
    result = {}
    for name, spec in (("a_to_b", args.a_to_b), ("b_to_a", args.b_to_a)):
        try:
            overrides = parse_direction_spec(spec)
        except ValueError as exc:
            raise ValueError(f"--{name.replace('_', '-')}: {exc}") from None
        result[name] = Impairment(**{**common, **overrides})
    return result


def _report(relay: UdpRelay, elapsed_s: float, stream) -> None:
    counts = relay.counts
    for name in DIRECTIONS:
        print(f"[{elapsed_s:8.1f} s] {name}: {counts[name].summary()}", file=stream)
    stream.flush()


def main(argv=None) -> int:
    """Run the relay until SIGINT, SIGTERM or ``--duration``; print counts periodically and at exit.

    Returns
    -------
    int
        0 on a clean exit, 1 if the relay failed, 2 for bad arguments (through argparse).
    """
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        listen = parse_address(args.listen)
        target = parse_address(args.target)
        impairments = impairments_from_args(args)
    except ValueError as exc:
        parser.error(str(exc))
    if args.interval < 0 or not math.isfinite(args.interval):
        parser.error(f"--interval {args.interval} must be >= 0")
    if args.duration is not None and not args.duration >= 0:
        parser.error(f"--duration {args.duration} must be >= 0")

    stop_requested = threading.Event()

    def request_stop(signum, _frame):
        stop_requested.set()

    previous = {sig: signal.signal(sig, request_stop) for sig in (signal.SIGINT, signal.SIGTERM)}
    relay = UdpRelay(listen, target, impairments["a_to_b"], impairments["b_to_a"])
    status = 0
    try:
        try:
            relay.start()
        except OSError as exc:
            print(f"impair: cannot open the relay sockets: {exc}", file=sys.stderr)
            return 1
        print(f"impair: A -> {relay.listen_address[0]}:{relay.listen_address[1]} -> "
              f"B at {relay.target_address[0]}:{relay.target_address[1]} "
              f"(from {relay.b_side_address[0]}:{relay.b_side_address[1]})", flush=True)
        for name in DIRECTIONS:
            print(f"impair: {name}: {impairments[name].describe()}", flush=True)
        started_s = time.monotonic()
        next_report_s = started_s + args.interval if args.interval > 0 else math.inf
        end_s = started_s + args.duration if args.duration is not None else math.inf
        while not stop_requested.is_set():
            now = time.monotonic()
            if now >= end_s:
                break
            if now >= next_report_s:
                _report(relay, now - started_s, sys.stdout)
                next_report_s += args.interval * max(1, math.ceil((now - next_report_s) / args.interval))
            stop_requested.wait(min(MAIN_POLL_S, max(0.0, min(next_report_s, end_s) - now)))
            if not relay.running:
                break
        elapsed_s = time.monotonic() - started_s
    finally:
        try:
            relay.stop()
        except RuntimeError as exc:
            print(f"impair: {exc}: {exc.__cause__!r}", file=sys.stderr)
            status = 1
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    print("impair: final counts", flush=True)
    _report(relay, elapsed_s, sys.stdout)
    print(f"impair: A address {relay.a_address}, A address changes {relay.peer_changes}", flush=True)
    if args.json:
        counts = relay.counts
        with open(args.json, "w", encoding="utf-8") as handle:
            json.dump({"elapsed_s": round(elapsed_s, 3), "peer_changes": relay.peer_changes,
                       "impairments": {name: dataclasses.asdict(impairments[name]) for name in DIRECTIONS},
                       "counts": {name: counts[name].as_dict() for name in DIRECTIONS}},
                      handle, indent=2)
    return status


if __name__ == "__main__":
    sys.exit(main())
