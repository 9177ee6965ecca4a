"""Tests of tools.impair: the seeded decision model, and the UDP relay over real loopback sockets.

Every socket binds 127.0.0.1 port 0 (the kernel picks a free port) unless the test is about port
reuse. Statistical checks use fixed seeds, so they are deterministic in their decisions; their
tolerances are those of the rate (about 4 standard deviations), so a biased model fails them.
Timing checks compare receive and send times taken in this process (time.monotonic) with
tolerances of a few milliseconds.
"""
from __future__ import annotations

import dataclasses
import json
import math
import os
import signal
import socket
import statistics
import subprocess
import sys
import threading
import time

import pytest

from tools.impair import (
    DIRECTIONS,
    Decision,
    DirectionCounts,
    Impairment,
    ImpairmentModel,
    UdpRelay,
    build_parser,
    free_udp_port,
    impairments_from_args,
    parse_address,
    parse_direction_spec,
)

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
LOOPBACK = "127.0.0.1"


# ---------------------------------------------------------------------------------------------
# Helpers
# ---------------------------------------------------------------------------------------------
class Endpoint:
    """A UDP socket on loopback with a thread that records every datagram it receives as
    (monotonic receive time, payload, source address)."""

    def __init__(self, port=0):
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 20)
        self.sock.bind((LOOPBACK, port))
        self.sock.settimeout(0.02)
        self.address = self.sock.getsockname()
        self.received: list[tuple[float, bytes, tuple]] = []
        self._closing = False
        self._thread = threading.Thread(target=self._collect, daemon=True)
        self._thread.start()

    def _collect(self):
        while not self._closing:
            try:
                payload, source = self.sock.recvfrom(65535)
            except socket.timeout:
                continue
            except OSError:
                return
            self.received.append((time.monotonic(), payload, source))

    def send(self, payload, address):
        self.sock.sendto(payload, address)

    def payloads(self):
        return [payload for _, payload, _ in self.received]

    def wait_for(self, count, timeout_s=2.0):
        deadline = time.monotonic() + timeout_s
        while len(self.received) < count and time.monotonic() < deadline:
            time.sleep(0.001)
        return len(self.received) >= count

    def close(self):
        self._closing = True
        self._thread.join(1.0)
        self.sock.close()


@pytest.fixture
def endpoints():
    a, b = Endpoint(), Endpoint()
    try:
        yield a, b
    finally:
        a.close()
        b.close()


def numbered(count, size=32):
    """Payloads b'000042....' of ``size`` bytes carrying their sequence number."""
    return [f"{i:06d}".encode().ljust(size, b".") for i in range(count)]


def b_side(relay):
    """Where B sees the relay's datagrams come from (the B-side socket binds the wildcard address,
    so over loopback its datagrams come from 127.0.0.1)."""
    return (LOOPBACK, relay.b_side_address[1])


def sequence_number(payload):
    return int(payload[:6])


def send_paced(sender, address, payloads, relay, direction, receiver, window=64):
    """Send as fast as the relay and the receiver keep up: at most ``window`` datagrams in flight
    between the sender and the relay's reads and between the relay's sends and the receiver's
    thread, so no socket buffer can overflow whatever the thread scheduling."""
    for i, payload in enumerate(payloads):
        while True:
            counts = relay.counts[direction]
            if i - counts.received < window and counts.forwarded - len(receiver.received) < window:
                break
            time.sleep(0.0002)
        sender.send(payload, address)


def settle(relay, receiver, direction, timeout_s=3.0):
    """Wait until the relay has read everything, sent everything scheduled and the receiver has
    every forwarded copy; return the relay's counts then."""
    deadline = time.monotonic() + timeout_s
    previous = None
    while time.monotonic() < deadline:
        counts = relay.counts[direction]
        if relay.pending == 0 and len(receiver.received) >= counts.forwarded \
                and counts == previous:
            return counts
        previous = counts
        time.sleep(0.02)
    raise AssertionError(f"relay did not settle: {relay.counts[direction]}, pending {relay.pending}")


def assert_conserved(counts: DirectionCounts, pending=0):
    assert counts.received + counts.duplicated == (counts.dropped + counts.no_peer + counts.forwarded
                                                   + counts.send_errors + counts.unsent_at_stop + pending)


# ---------------------------------------------------------------------------------------------
# Configuration
# ---------------------------------------------------------------------------------------------
@pytest.mark.parametrize("kwargs, message", [
    (dict(loss=1.5), "loss"),
    (dict(loss=-0.1), "loss"),
    (dict(duplicate=float("nan")), "duplicate"),
    (dict(reorder=2), "reorder"),
    (dict(delay_s=-0.001), "delay_s"),
    (dict(delay_s=61.0), "delay_s"),
    (dict(delay_s=float("inf")), "delay_s"),
    (dict(delay_s=0.010, jitter_s=0.020), "jitter_s"),
    (dict(jitter_s=0.005), "jitter_s"),
    (dict(reorder_delay_s=0.0), "reorder_delay_s"),
    (dict(preserve_order="yes"), "preserve_order"),
    (dict(seed=-1), "seed"),
    (dict(seed=1.5), "seed"),
    (dict(loss=True), "loss"),
    (dict(loss="0.1"), "loss"),
])
def test_impairment_rejects_invalid_values_naming_the_field(kwargs, message):
    with pytest.raises(ValueError, match=message):
        Impairment(**kwargs)


def test_impairment_defaults_are_transparent_and_normalised():
    default = Impairment()
    assert default.is_transparent
    assert (default.loss, default.delay_s, default.jitter_s, default.duplicate, default.reorder,
            default.reorder_delay_s, default.preserve_order, default.seed) == \
        (0.0, 0.0, 0.0, 0.0, 0.0, 0.02, True, 0)
    edge = Impairment(loss=1, delay_s=0.02, jitter_s=0.02, seed=3)
    assert isinstance(edge.loss, float) and edge.loss == 1.0 and not edge.is_transparent
    assert "20 +- 20 ms" in edge.describe()


def test_address_and_direction_spec_parsing():
    assert parse_address("127.0.0.1:14550") == ("127.0.0.1", 14550)
    assert parse_address("[::1]:15000") == ("::1", 15000)
    for bad in ("127.0.0.1", ":5", "host:x", "host:70000"):
        with pytest.raises(ValueError, match="address"):
            parse_address(bad)
    assert parse_direction_spec("loss=0.2, delay-ms=50,preserve-order=false,seed=4") == \
        dict(loss=0.2, delay_s=0.05, preserve_order=False, seed=4)
    with pytest.raises(ValueError, match="KEY=VALUE"):
        parse_direction_spec("los=0.2")
    with pytest.raises(ValueError, match="not a valid delay-ms"):
        parse_direction_spec("delay-ms=fast")
    args = build_parser().parse_args(["--listen", "127.0.0.1:1", "--target", "127.0.0.1:2",
                                      "--loss", "0.1", "--delay-ms", "20", "--jitter-ms", "10",
                                      "--b-to-a", "loss=0.5,jitter-ms=0"])
    impairments = impairments_from_args(args)
    assert impairments["a_to_b"] == Impairment(loss=0.1, delay_s=0.02, jitter_s=0.01)
    assert impairments["b_to_a"] == Impairment(loss=0.5, delay_s=0.02, jitter_s=0.0)


# ---------------------------------------------------------------------------------------------
# The decision model (no sockets, synthetic arrival times)
# ---------------------------------------------------------------------------------------------
def decisions(impairment, direction="a_to_b", count=20000, spacing_s=0.1):
    model = ImpairmentModel(impairment, direction)
    return [model.decide(i * spacing_s) for i in range(count)]


def test_same_seed_and_input_give_the_same_decisions_and_other_seeds_or_directions_do_not():
    impairment = Impairment(loss=0.1, delay_s=0.02, jitter_s=0.01, duplicate=0.05, reorder=0.05, seed=7)
    first = decisions(impairment)
    assert first == decisions(impairment)
    assert first != decisions(dataclasses.replace(impairment, seed=8))
    assert first != decisions(impairment, "b_to_a")
    assert decisions(impairment, "b_to_a") == decisions(impairment, "b_to_a")
    # Four variates per datagram whatever the rates: switching loss off keeps the other
    # decisions of the surviving datagrams (common random numbers).
    lossless = decisions(dataclasses.replace(impairment, loss=0.0))
    kept = [(a.duplicated, a.reordered, round(a.delay_s, 12)) for a in first if not a.dropped]
    same = [(b.duplicated, b.reordered, round(b.delay_s, 12)) for a, b in zip(first, lossless)
            if not a.dropped]
    assert kept == same


def test_decision_rates_and_uniform_jitter_match_the_configuration():
    count = 20000
    impairment = Impairment(loss=0.1, delay_s=0.020, jitter_s=0.010, duplicate=0.02, reorder=0.05,
                            reorder_delay_s=0.03, seed=1)
    result = decisions(impairment, count=count)   # 100 ms apart: the order wait never applies
    for rate, observed in ((0.1, sum(d.dropped for d in result)),
                           (0.9 * 0.02, sum(d.duplicated for d in result)),
                           (0.9 * 0.05, sum(d.reordered for d in result))):
        sigma = math.sqrt(count * rate * (1 - rate))
        assert abs(observed - count * rate) < 4 * sigma, (rate, observed)
    assert all(d.copies == 0 and math.isnan(d.delivery_s) for d in result if d.dropped)
    plain = [d.delay_s for d in result if not d.dropped and not d.reordered]
    assert 0.010 <= min(plain) < 0.0101 and 0.0299 < max(plain) <= 0.030
    assert statistics.mean(plain) == pytest.approx(0.020, abs=0.0002)
    assert statistics.pstdev(plain) == pytest.approx(0.010 / math.sqrt(3), rel=0.03)
    held = [d.delay_s for d in result if d.reordered]
    assert 0.040 <= min(held) and max(held) <= 0.060


def test_preserve_order_keeps_jittered_deliveries_in_order_and_reorder_alone_breaks_it():
    jittered = Impairment(delay_s=0.020, jitter_s=0.010, seed=2)
    ordered = decisions(jittered, count=5000, spacing_s=0.001)
    times = [d.delivery_s for d in ordered]
    assert times == sorted(times)
    assert all(d.delay_s >= 0.010 for d in ordered)
    free = decisions(dataclasses.replace(jittered, preserve_order=False), count=5000, spacing_s=0.001)
    free_times = [d.delivery_s for d in free]
    assert free_times != sorted(free_times)
    held = decisions(dataclasses.replace(jittered, reorder=0.05), count=5000, spacing_s=0.001)
    not_held = [d.delivery_s for d in held if not d.reordered]
    assert not_held == sorted(not_held)
    assert any(d.reordered for d in held)


def test_model_rejects_an_unknown_direction_or_a_non_impairment():
    with pytest.raises(ValueError, match="direction"):
        ImpairmentModel(Impairment(), "sideways")
    with pytest.raises(TypeError):
        ImpairmentModel({"loss": 0.1})
    assert Decision(False, 0.0, 1.0, True, False).copies == 2


# ---------------------------------------------------------------------------------------------
# The relay on loopback
# ---------------------------------------------------------------------------------------------
def test_pass_through_forwards_everything_in_order_both_ways(endpoints):
    a, b = endpoints
    count = 1000
    with UdpRelay((LOOPBACK, 0), b.address) as relay:
        listen = relay.listen_address
        send_paced(a, listen, numbered(count), relay, "a_to_b", b)
        up = settle(relay, b, "a_to_b")
        assert relay.a_address == a.address
        # B answers to the address it heard from: the relay's B-side socket.
        assert {source for _, _, source in b.received} == {b_side(relay)}
        replies = [payload.replace(b".", b"r") for payload in numbered(count)]
        send_paced(b, b_side(relay), replies, relay, "b_to_a", a)
        down = settle(relay, a, "b_to_a")
    assert b.payloads() == numbered(count)
    assert a.payloads() == replies
    assert {source for _, _, source in a.received} == {listen}
    for counts in (up, down):
        assert (counts.received, counts.forwarded, counts.dropped, counts.duplicated,
                counts.reordered, counts.delayed) == (count, count, 0, 0, 0, 0)
        assert counts.bytes_received == counts.bytes_forwarded == 32 * count
        assert_conserved(counts)


def test_empty_and_largest_datagrams_pass_byte_for_byte(endpoints):
    a, b = endpoints
    payloads = [b"", b"\xfd", bytes(range(256)) * 6, os.urandom(65507)]   # 65507: IPv4 UDP maximum
    with UdpRelay((LOOPBACK, 0), b.address, a_to_b=Impairment(delay_s=0.002)) as relay:
        for payload in payloads:
            a.send(payload, relay.listen_address)
        assert b.wait_for(len(payloads))
        for payload in payloads:
            b.send(payload, b_side(relay))
        assert a.wait_for(len(payloads))
        counts = relay.counts
    assert b.payloads() == payloads and a.payloads() == payloads
    assert counts["a_to_b"].bytes_forwarded == counts["b_to_a"].bytes_forwarded == sum(map(len, payloads))


def test_replies_before_a_is_known_are_counted_and_a_moving_is_relearned(endpoints):
    a, b = endpoints
    moved = Endpoint()
    try:
        with UdpRelay((LOOPBACK, 0), b.address) as relay:
            b.send(b"early", b_side(relay))
            deadline = time.monotonic() + 1.0
            while relay.counts["b_to_a"].no_peer == 0 and time.monotonic() < deadline:
                time.sleep(0.001)
            a.send(b"hello", relay.listen_address)
            assert b.wait_for(1)
            b.send(b"to-a", b_side(relay))
            assert a.wait_for(1)
            moved.send(b"hello again", relay.listen_address)
            assert b.wait_for(2)
            b.send(b"to-moved", b_side(relay))
            assert moved.wait_for(1)
            assert relay.a_address == moved.address and relay.peer_changes == 1
            counts = relay.counts["b_to_a"]
    finally:
        moved.close()
    assert a.payloads() == [b"to-a"] and moved.payloads() == [b"to-moved"]
    assert (counts.received, counts.no_peer, counts.forwarded) == (3, 1, 2)
    assert_conserved(counts)


def test_loss_rate_over_5000_datagrams_is_within_statistical_tolerance(endpoints):
    a, b = endpoints
    count, loss = 5000, 0.1
    with UdpRelay((LOOPBACK, 0), b.address, a_to_b=Impairment(loss=loss, seed=11)) as relay:
        send_paced(a, relay.listen_address, numbered(count), relay, "a_to_b", b)
        counts = settle(relay, b, "a_to_b")
    sigma = math.sqrt(count * loss * (1 - loss))   # 21.2 datagrams
    print(f"loss: configured {loss:.3f}, dropped {counts.dropped}/{count} = {counts.dropped / count:.4f}")
    assert abs(counts.dropped - count * loss) < 4 * sigma
    received = [sequence_number(p) for p in b.payloads()]
    assert len(received) == count - counts.dropped == counts.forwarded
    assert received == sorted(received) and len(set(received)) == len(received)
    assert_conserved(counts)


def measure_one_way_delays(a, b, relay, count, spacing_s):
    """Send ``count`` numbered datagrams from A, ``spacing_s`` apart; return {sequence: delay_s}."""
    sent_at = {}
    start = time.monotonic()
    for i, payload in enumerate(numbered(count)):
        while time.monotonic() < start + i * spacing_s:
            time.sleep(0.0002)
        sent_at[i] = time.monotonic()
        a.send(payload, relay.listen_address)
    settle(relay, b, "a_to_b")
    return {sequence_number(payload): t - sent_at[sequence_number(payload)]
            for t, payload, _ in b.received}


def test_delay_and_jitter_measured_at_the_receiver(endpoints):
    a, b = endpoints
    # Up to three tries: a try in which the relay's thread was woken more than 5 ms late (the
    # machine busy with other tests: a full CI run measured 4.2 ms late on average, 34 ms at
    # worst, and a widened spread) measures the machine, not the impairment; the last try is
    # judged whatever its lateness.
    for attempt in range(3):
        if attempt:
            b.received.clear()
        impairment = Impairment(delay_s=0.020, jitter_s=0.010, preserve_order=False, seed=5)
        with UdpRelay((LOOPBACK, 0), b.address, a_to_b=impairment) as relay:
            delays = measure_one_way_delays(a, b, relay, count=400, spacing_s=0.002)
            counts = relay.counts["a_to_b"]
        if counts.lateness_max_s < 0.005:
            break
    values = sorted(delays.values())
    mean_ms, sd_ms = 1e3 * statistics.mean(values), 1e3 * statistics.pstdev(values)
    q1_ms, median_ms, q3_ms = (1e3 * q for q in statistics.quantiles(values, n=4))
    within = sum(0.010 - 1e-4 <= v <= 0.031 for v in values) / len(values)
    print(f"delay 20 +- 10 ms uniform: measured mean {mean_ms:.2f} ms, sd {sd_ms:.2f} ms "
          f"(uniform: 5.77), quartiles {q1_ms:.2f} / {median_ms:.2f} / {q3_ms:.2f} ms (15 / 20 / 25), "
          f"min {1e3 * values[0]:.2f} ms, max {1e3 * values[-1]:.2f} ms, {100 * within:.1f} % in "
          f"[10, 31] ms; relay lateness mean {1e3 * counts.mean_lateness_s:.3f} ms, "
          f"max {1e3 * counts.lateness_max_s:.3f} ms")
    assert len(values) == 400 and counts.delayed == 400
    assert values[0] >= 0.010 - 1e-4                 # never early
    # Robust to a few datagrams caught in a scheduling stall of a loaded machine, and to the
    # relay's own lateness (its thread woken late on a loaded machine shifts every delay: the
    # median came out 22.3 ms in a full CI run), which the relay measures and reports.
    late_ms = 1e3 * counts.mean_lateness_s
    assert mean_ms - late_ms == pytest.approx(20.0, abs=2.0)
    assert median_ms - late_ms == pytest.approx(20.0, abs=1.5)
    assert q3_ms - q1_ms == pytest.approx(10.0, abs=1.5)
    assert within >= 0.95
    arrival_order = [sequence_number(p) for p in b.payloads()]
    assert arrival_order != sorted(arrival_order)     # jitter alone reorders without preserve_order


def test_jitter_with_preserve_order_delays_but_never_reorders(endpoints):
    a, b = endpoints
    impairment = Impairment(delay_s=0.020, jitter_s=0.010, seed=6)
    with UdpRelay((LOOPBACK, 0), b.address, a_to_b=impairment) as relay:
        delays = measure_one_way_delays(a, b, relay, count=300, spacing_s=0.002)
    arrival_order = [sequence_number(p) for p in b.payloads()]
    values = list(delays.values())
    print(f"delay 20 +- 10 ms, order kept, 2 ms spacing: mean {1e3 * statistics.mean(values):.2f} ms, "
          f"median {1e3 * statistics.median(values):.2f} ms, min {1e3 * min(values):.2f} ms, "
          f"max {1e3 * max(values):.2f} ms")
    assert arrival_order == list(range(300))
    assert min(values) >= 0.010 - 1e-4
    # Waiting for predecessors lengthens the delays beyond the drawn ones, up to delay + jitter.
    assert 20.0 <= 1e3 * statistics.median(values) <= 31.0


def test_duplicates_are_counted_and_received(endpoints):
    a, b = endpoints
    count, rate = 2000, 0.05
    with UdpRelay((LOOPBACK, 0), b.address, a_to_b=Impairment(duplicate=rate, seed=3)) as relay:
        send_paced(a, relay.listen_address, numbered(count), relay, "a_to_b", b)
        counts = settle(relay, b, "a_to_b")
    received = [sequence_number(p) for p in b.payloads()]
    twice = {n for n in set(received) if received.count(n) == 2}
    print(f"duplicate: configured {rate}, duplicated {counts.duplicated}/{count}")
    assert abs(counts.duplicated - count * rate) < 4 * math.sqrt(count * rate * (1 - rate))
    assert set(received) == set(range(count)) and max(map(received.count, twice), default=0) <= 2
    assert len(received) == count + counts.duplicated == counts.forwarded
    assert len(twice) == counts.duplicated
    assert received == sorted(received)            # the copy follows its original at once
    assert_conserved(counts)


def test_reorder_happens_at_the_configured_rate(endpoints):
    a, b = endpoints
    count, rate = 2000, 0.05
    impairment = Impairment(reorder=rate, reorder_delay_s=0.010, seed=4)
    with UdpRelay((LOOPBACK, 0), b.address, a_to_b=impairment) as relay:
        send_paced(a, relay.listen_address, numbered(count), relay, "a_to_b", b)
        counts = settle(relay, b, "a_to_b")
    arrival_order = [sequence_number(p) for p in b.payloads()]
    highest, overtaken = -1, 0
    for n in arrival_order:
        if n < highest:
            overtaken += 1
        highest = max(highest, n)
    print(f"reorder: configured {rate}, held back {counts.reordered}/{count}, "
          f"arrived after a later datagram {overtaken}")
    assert sorted(arrival_order) == list(range(count))
    assert abs(counts.reordered - count * rate) < 4 * math.sqrt(count * rate * (1 - rate))
    # Every held datagram is overtaken except those held in the last 10 ms of the stream.
    assert counts.reordered - 3 <= overtaken <= counts.reordered
    assert counts.delayed == counts.reordered
    assert_conserved(counts)


def test_stop_releases_both_ports_even_after_an_exception_in_the_with_block():
    port = free_udp_port()
    target = Endpoint()
    try:
        with pytest.raises(ZeroDivisionError):
            with UdpRelay((LOOPBACK, port), target.address,
                          a_to_b=Impairment(delay_s=1.0)) as relay:
                b_side = relay.b_side_address
                probe = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
                try:
                    with pytest.raises(OSError):          # taken while the relay runs
                        probe.bind((LOOPBACK, port))
                finally:
                    probe.close()
                with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sender:
                    for _ in range(5):
                        sender.sendto(b"held", (LOOPBACK, port))
                deadline = time.monotonic() + 1.0
                while relay.pending < 5 and time.monotonic() < deadline:
                    time.sleep(0.001)
                1 / 0
        assert not relay.running
        counts = relay.counts["a_to_b"]
        assert (counts.received, counts.forwarded, counts.unsent_at_stop) == (5, 0, 5)
        assert_conserved(counts)
        for address in ((LOOPBACK, port), ("0.0.0.0", b_side[1])):
            with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as rebind:
                rebind.bind(address)
        relay.stop()                                      # idempotent
        with pytest.raises(RuntimeError, match="runs once"):
            relay.start()
    finally:
        target.close()


def open_descriptors():
    return len(os.listdir("/proc/self/fd")) if os.path.isdir("/proc/self/fd") else None


def test_a_taken_listen_port_raises_and_leaves_nothing_open():
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as holder:
        holder.bind((LOOPBACK, 0))
        before = open_descriptors()
        relay = UdpRelay(holder.getsockname(), (LOOPBACK, free_udp_port()))
        with pytest.raises(OSError):
            relay.start()
        assert not relay.running
        relay.stop()
        assert open_descriptors() == before


def test_set_impairment_switches_an_outage_on_and_off(endpoints):
    a, b = endpoints
    with UdpRelay((LOOPBACK, 0), b.address) as relay:
        a.send(b"before", relay.listen_address)
        assert b.wait_for(1)
        relay.set_impairment(a_to_b=Impairment(loss=1.0))
        for _ in range(20):
            a.send(b"lost", relay.listen_address)
        deadline = time.monotonic() + 1.0
        while relay.counts["a_to_b"].received < 21 and time.monotonic() < deadline:
            time.sleep(0.001)
        relay.set_impairment(a_to_b=Impairment())
        a.send(b"after", relay.listen_address)
        assert b.wait_for(2)
        assert relay.impairment("a_to_b") == Impairment()
        counts = relay.counts["a_to_b"]
    assert b.payloads() == [b"before", b"after"]
    assert (counts.received, counts.dropped, counts.forwarded) == (22, 20, 2)


def test_mavlink_heartbeats_pass_intact_between_pymavlink_endpoints():
    os.environ["MAVLINK20"] = "1"
    from pymavlink import mavutil
    from pymavlink.dialects.v20 import common as mavlink2

    vehicle = mavutil.mavlink_connection(f"udpin:{LOOPBACK}:0", source_system=1, dialect="common")
    vehicle_port = vehicle.port.getsockname()[1]
    impairment = Impairment(delay_s=0.005, jitter_s=0.004, duplicate=0.1, reorder=0.1,
                            reorder_delay_s=0.003, seed=9)
    count = 50
    with UdpRelay((LOOPBACK, 0), (LOOPBACK, vehicle_port), a_to_b=impairment,
                  b_to_a=impairment) as relay:
        gcs = mavutil.mavlink_connection(f"udpout:{LOOPBACK}:{relay.listen_address[1]}",
                                         source_system=255, dialect="common")
        try:
            for i in range(count):
                gcs.mav.heartbeat_send(mavlink2.MAV_TYPE_GCS, mavlink2.MAV_AUTOPILOT_INVALID, 0, i, 0)
                time.sleep(0.001)
            at_vehicle = []
            deadline = time.monotonic() + 2.0
            while time.monotonic() < deadline and len(at_vehicle) < count + relay.counts["a_to_b"].duplicated:
                message = vehicle.recv_match(type="HEARTBEAT", blocking=True, timeout=0.1)
                if message is not None:
                    at_vehicle.append(message)
            for i in range(count):     # the udpin end answers to the relay's B-side socket
                vehicle.mav.heartbeat_send(mavlink2.MAV_TYPE_SURFACE_BOAT, mavlink2.MAV_AUTOPILOT_GENERIC,
                                           0, i, mavlink2.MAV_STATE_ACTIVE)
            at_gcs = []
            deadline = time.monotonic() + 2.0
            while time.monotonic() < deadline and len(at_gcs) < count + relay.counts["b_to_a"].duplicated:
                message = gcs.recv_match(type="HEARTBEAT", blocking=True, timeout=0.1)
                if message is not None:
                    at_gcs.append(message)
            counts = relay.counts
        finally:
            gcs.close()
    vehicle.close()
    for received, direction, sender_system in ((at_vehicle, "a_to_b", 255), (at_gcs, "b_to_a", 1)):
        assert len(received) == count + counts[direction].duplicated
        assert {m.custom_mode for m in received} == set(range(count))
        assert all(m.get_srcSystem() == sender_system for m in received)
        assert counts[direction].reordered > 0 and counts[direction].duplicated > 0
    assert {m.type for m in at_vehicle} == {mavlink2.MAV_TYPE_GCS}
    assert {m.type for m in at_gcs} == {mavlink2.MAV_TYPE_SURFACE_BOAT}
    # pymavlink counts frames it cannot parse (bad CRC, bad length): none may arrive.
    assert vehicle.mav.total_receive_errors == 0 and gcs.mav.total_receive_errors == 0


# ---------------------------------------------------------------------------------------------
# Command line
# ---------------------------------------------------------------------------------------------
def run_cli(args, **kwargs):
    return subprocess.Popen([sys.executable, "-m", "tools.impair", *args], cwd=REPO,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **kwargs)


@pytest.mark.parametrize("stop_signal", [signal.SIGINT, signal.SIGTERM])
def test_cli_relays_prints_counts_and_exits_cleanly_on_a_signal(tmp_path, stop_signal):
    listen_port = free_udp_port()
    b = Endpoint()
    a = Endpoint()
    json_path = tmp_path / "counts.json"
    process = run_cli(["--listen", f"{LOOPBACK}:{listen_port}", "--target", f"{LOOPBACK}:{b.address[1]}",
                       "--loss", "0.5", "--delay-ms", "2", "--seed", "1", "--interval", "0.2",
                       "--json", str(json_path)])
    try:
        assert process.stdout.readline().startswith("impair: A -> ")
        for _ in range(100):
            a.send(b"x" * 10, (LOOPBACK, listen_port))
            time.sleep(0.001)
        time.sleep(0.5)                       # at least one periodic report
        process.send_signal(stop_signal)
        stdout, stderr = process.communicate(timeout=10)
    finally:
        if process.poll() is None:
            process.kill()
            process.communicate()
        a.close()
        b.close()
    assert process.returncode == 0, stderr
    assert "impair: final counts" in stdout and stdout.count("] a_to_b: received") >= 2
    report = json.loads(json_path.read_text())
    counts = report["counts"]["a_to_b"]
    assert counts["received"] == 100
    assert counts["forwarded"] == len(b.received) == 100 - counts["dropped"]
    assert 25 <= counts["dropped"] <= 75
    assert report["impairments"]["a_to_b"]["delay_s"] == pytest.approx(0.002)
    assert f"a_to_b: received 100 forwarded {counts['forwarded']} dropped {counts['dropped']}" in stdout


def test_cli_help_has_examples_and_bad_values_exit_with_a_message():
    help_text = subprocess.run([sys.executable, "-m", "tools.impair", "--help"], cwd=REPO,
                               capture_output=True, text=True, timeout=30)
    assert help_text.returncode == 0 and "examples:" in help_text.stdout and "--a-to-b" in help_text.stdout
    bad = subprocess.run([sys.executable, "-m", "tools.impair", "--listen", "127.0.0.1:1",
                          "--target", "127.0.0.1:2", "--jitter-ms", "10"], cwd=REPO,
                         capture_output=True, text=True, timeout=30)
    assert bad.returncode == 2 and "jitter_s" in bad.stderr
    assert DIRECTIONS == ("a_to_b", "b_to_a")
