"""The UDP impairment relay's model: constants, per-direction impairments (loss, delay, jitter,
duplication, reordering, corruption, rate), the seeded decisions per datagram, the counts, and
the address helpers. The relay itself and its command line are :mod:`tools.impair`
(docs/impair.md)."""
from __future__ import annotations

import dataclasses
import math
import socket
from dataclasses import dataclass

import numpy as np

# ---------------------------------------------------------------------------------------------
# Constants
# ---------------------------------------------------------------------------------------------
DIRECTIONS = ("a_to_b", "b_to_a")
"""The two directions of a relay, in the order of their random streams (child 0 and child 1 of the
impairment's seed)."""

MAX_DELAY_S = 60.0
"""Upper bound of ``delay_s``, ``jitter_s`` and ``reorder_delay_s``, s. Held datagrams stay in
memory; a minute is already far beyond any link the project emulates."""

MAX_DATAGRAM_BYTES = 65535
"""Receive buffer size, bytes: the largest UDP payload, so no datagram is ever truncated."""

SOCKET_BUFFER_BYTES = 1 << 20
"""Requested SO_RCVBUF and SO_SNDBUF of both relay sockets, bytes (the kernel caps the request at
net.core.rmem_max / wmem_max). Large enough to absorb bursts of thousands of small frames."""

MAX_READS_PER_WAKE = 256
"""Most datagrams read from one socket before due deliveries are sent again, so a flood on one
side cannot postpone scheduled deliveries by more than one batch."""

MAIN_POLL_S = 0.25
"""Longest wait of the command line's main loop between checks of the relay thread, s."""

FINE_WAIT_S = 0.001
"""Last part of a wait for a scheduled delivery that is slept with ``time.sleep`` (nanosecond
resolution) rather than waited in a selector (millisecond resolution, rounded up), s. Sockets are
polled just before; a datagram arriving during this sleep is read at most this late."""

STOP_JOIN_TIMEOUT_S = 5.0
"""How long :meth:`UdpRelay.stop` waits for the relay thread before closing the sockets anyway, s."""

_VARIATES_PER_DATAGRAM = 4
"""Uniform variates consumed per received datagram: loss, jitter, duplicate, reorder (fixed, so
the stream of decisions does not depend on which impairments are enabled)."""

_VARIATE_BLOCK_DATAGRAMS = 256
"""Datagrams' worth of variates drawn from the generator at once (PCG64 doubles are drawn one
64-bit output each, so block draws give the same sequence as single draws)."""


# ---------------------------------------------------------------------------------------------
# Configuration
# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Impairment:
    """Impairment of one direction of a link. Validated on construction (:class:`ValueError`).

    Parameters
    ----------
    loss : float
        Probability that a datagram is dropped, 1, range [0, 1], default 0.
    delay_s : float
        Base one-way delay added by the relay, s, range [0, 60], default 0.
    jitter_s : float
        Half-width of the uniform delay spread, s, range [0, delay_s], default 0: the delay is
        uniform in [delay_s - jitter_s, delay_s + jitter_s] (standard deviation jitter_s/sqrt(3)).
        It may not exceed ``delay_s``, since a delay cannot be negative and clipping would bias
        the mean.
    duplicate : float
        Probability that a forwarded datagram is sent twice (the copy right after the original),
        1, range [0, 1], default 0.
    reorder : float
        Probability that a forwarded datagram is held back by ``reorder_delay_s`` so that the
        datagrams after it overtake it, 1, range [0, 1], default 0.
    reorder_delay_s : float
        Extra delay of a held-back datagram, s, range (0, 60], default 0.02 (overtaken by the
        datagrams of the next 20 ms: two to ten MAVLink frames of a typical 10-50 Hz stream).
    preserve_order : bool
        True (default): jitter never reorders, each datagram that is not held back waits for its
        predecessor; reordering happens only through ``reorder``. False: every datagram keeps its
        own drawn delay, so jitter reorders datagrams spaced closer than ``2 jitter_s``.
    seed : int
        Seed of the decision streams, integer >= 0, default 0. Each direction of a relay uses its
        own child of ``numpy.random.SeedSequence(seed)``, so one Impairment given to both
        directions still draws independent decisions.
    """

    loss: float = 0.0
    delay_s: float = 0.0
    jitter_s: float = 0.0
    duplicate: float = 0.0
    reorder: float = 0.0
    reorder_delay_s: float = 0.02
    preserve_order: bool = True
    seed: int = 0

    def __post_init__(self):
        for name in ("loss", "duplicate", "reorder"):
            value = _check_real(name, getattr(self, name))
            if not 0.0 <= value <= 1.0:
                raise ValueError(f"Impairment.{name}={value!r} is a probability: it must be in [0, 1]")
        delay = _check_real("delay_s", self.delay_s)
        if not 0.0 <= delay <= MAX_DELAY_S:
            raise ValueError(f"Impairment.delay_s={delay!r} s must be in [0, {MAX_DELAY_S:g}] s")
        jitter = _check_real("jitter_s", self.jitter_s)
        if not 0.0 <= jitter <= delay:
            raise ValueError(
                f"Impairment.jitter_s={jitter!r} s must be in [0, delay_s={delay!r}] s: the delay is "
                f"uniform in [delay_s - jitter_s, delay_s + jitter_s] and cannot be negative "
                f"(give a delay of at least the jitter, e.g. 20 +- 10 ms)")
        hold = _check_real("reorder_delay_s", self.reorder_delay_s)
        if not 0.0 < hold <= MAX_DELAY_S:
            raise ValueError(f"Impairment.reorder_delay_s={hold!r} s must be in (0, {MAX_DELAY_S:g}] s")
        if not isinstance(self.preserve_order, (bool, np.bool_)):
            raise ValueError(f"Impairment.preserve_order={self.preserve_order!r} must be True or False")
        if isinstance(self.seed, (bool, np.bool_)) or not isinstance(self.seed, (int, np.integer)) \
                or self.seed < 0:
            raise ValueError(f"Impairment.seed={self.seed!r} must be an integer >= 0")
        # Normalise numpy scalars and ints to plain Python types (frozen: through object.__setattr__).
        for name in ("loss", "delay_s", "jitter_s", "duplicate", "reorder", "reorder_delay_s"):
            object.__setattr__(self, name, float(getattr(self, name)))
        object.__setattr__(self, "preserve_order", bool(self.preserve_order))
        object.__setattr__(self, "seed", int(self.seed))

    @property
    def is_transparent(self) -> bool:
        """True when this impairment forwards every datagram at once, unchanged and in order."""
        return self.loss == 0.0 and self.delay_s == 0.0 and self.duplicate == 0.0 \
            and self.reorder == 0.0

    def describe(self) -> str:
        """One line for humans, in percent and milliseconds."""
        order = "order kept" if self.preserve_order else "jitter may reorder"
        return (f"loss {100 * self.loss:g} %, delay {1e3 * self.delay_s:g} +- {1e3 * self.jitter_s:g} ms "
                f"(uniform, {order}), duplicate {100 * self.duplicate:g} %, reorder "
                f"{100 * self.reorder:g} % (held {1e3 * self.reorder_delay_s:g} ms), seed {self.seed}")


def _check_real(name, value) -> float:
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ValueError(f"Impairment.{name}={value!r} must be a real number")
    value = float(value)
    if not math.isfinite(value):
        raise ValueError(f"Impairment.{name}={value!r} must be finite")
    return value


# ---------------------------------------------------------------------------------------------
# Decisions
# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Decision:
    """What the model decided for one received datagram.

    Attributes
    ----------
    dropped : bool
        The datagram is lost (then every other field is False / 0).
    delay_s : float
        Time from arrival to the scheduled delivery of its first copy, s: drawn delay and jitter,
        plus any wait for the predecessor (``preserve_order``), plus ``reorder_delay_s`` if held.
    delivery_s : float
        Scheduled delivery time, s, on the clock of the arrival times (``arrival_s + delay_s``;
        NaN when dropped).
    duplicated : bool
        A second copy is sent right after the first, at the same scheduled time.
    reordered : bool
        Held back by ``reorder_delay_s`` so that later datagrams overtake it.
    """

    dropped: bool
    delay_s: float
    delivery_s: float
    duplicated: bool
    reordered: bool

    @property
    def copies(self) -> int:
        """Number of datagrams this decision sends (0, 1 or 2)."""
        if self.dropped:
            return 0
        return 2 if self.duplicated else 1


class ImpairmentModel:
    """The seeded decision function of one direction, without sockets or clocks.

    Parameters
    ----------
    impairment : Impairment
        Rates and delays.
    direction : str
        ``"a_to_b"`` or ``"b_to_a"``: selects the child stream of ``impairment.seed``.

    Notes
    -----
    The same impairment, direction and sequence of arrival times always give the same sequence of
    decisions. Arrival times only matter for the delivery times (and, with ``preserve_order``, the
    wait for a predecessor); the drop / duplicate / reorder choices and the drawn jitter depend on
    the datagram's position in the stream alone.
    """

    def __init__(self, impairment: Impairment, direction: str = "a_to_b"):
        if not isinstance(impairment, Impairment):
            raise TypeError(f"impairment must be an Impairment, not {type(impairment).__name__}")
        if direction not in DIRECTIONS:
            raise ValueError(f"direction {direction!r} must be one of {DIRECTIONS}")
        self.impairment = impairment
        self.direction = direction
        child = np.random.SeedSequence(impairment.seed).spawn(len(DIRECTIONS))[DIRECTIONS.index(direction)]
        self._rng = np.random.default_rng(child)
        self._variates: list[float] = []
        self._next_variate = 0
        # Latest scheduled delivery of a datagram that was not held back, s; a datagram under
        # preserve_order is never scheduled before it.
        self.order_horizon_s = -math.inf

    def decide(self, arrival_s: float) -> Decision:
        """Decide the fate of the next datagram of the stream.

        Parameters
        ----------
        arrival_s : float
            Arrival time of the datagram, s (any monotonic clock; the relay uses ``time.monotonic``).

        Returns
        -------
        Decision
        """
        if self._next_variate + _VARIATES_PER_DATAGRAM > len(self._variates):
            self._variates = self._rng.random(_VARIATES_PER_DATAGRAM * _VARIATE_BLOCK_DATAGRAMS).tolist()
            self._next_variate = 0
        i = self._next_variate
        u_loss, u_jitter, u_duplicate, u_reorder = self._variates[i:i + _VARIATES_PER_DATAGRAM]
        self._next_variate = i + _VARIATES_PER_DATAGRAM
        imp = self.impairment
        if u_loss < imp.loss:
            return Decision(dropped=True, delay_s=0.0, delivery_s=math.nan, duplicated=False,
                            reordered=False)
        drawn_delay_s = imp.delay_s + imp.jitter_s * (2.0 * u_jitter - 1.0)  # uniform in delay +- jitter
        reordered = u_reorder < imp.reorder
        if reordered:
            # Held back outside the order constraint, so that the datagrams after it overtake it.
            delivery_s = arrival_s + drawn_delay_s + imp.reorder_delay_s
        else:
            delivery_s = arrival_s + drawn_delay_s
            if imp.preserve_order and delivery_s < self.order_horizon_s:
                delivery_s = self.order_horizon_s
            if delivery_s > self.order_horizon_s:
                self.order_horizon_s = delivery_s
        return Decision(dropped=False, delay_s=delivery_s - arrival_s, delivery_s=delivery_s,
                        duplicated=u_duplicate < imp.duplicate, reordered=reordered)


# ---------------------------------------------------------------------------------------------
# Counts
# ---------------------------------------------------------------------------------------------
@dataclass
class DirectionCounts:
    """What the relay did in one direction (a snapshot when read through :attr:`UdpRelay.counts`).

    Attributes
    ----------
    received : int
        Datagrams read from the incoming socket of this direction.
    bytes_received : int
        Their payload bytes.
    dropped : int
        Datagrams dropped by the ``loss`` rate.
    duplicated : int
        Extra copies scheduled by the ``duplicate`` rate.
    reordered : int
        Datagrams held back by the ``reorder`` rate (each is overtaken by whatever the sender
        sends within ``reorder_delay_s``).
    delayed : int
        Datagrams scheduled with a delay > 0 (drawn delay, wait for a predecessor or hold-back).
    forwarded : int
        Datagrams sent to the far side, duplicate copies included.
    bytes_forwarded : int
        Their payload bytes.
    no_peer : int
        ``b_to_a`` only: datagrams from B that arrived before A was known, discarded.
    send_errors : int
        Sends that failed (the OS refused the datagram; it is lost).
    unsent_at_stop : int
        Copies still scheduled when the relay stopped, discarded.
    delay_sum_s : float
        Sum of the scheduled delays of the forwarded copies, s (``mean_delay_s`` divides it).
    lateness_sum_s : float
        Sum over forwarded copies of (actual send time - scheduled time), s.
    lateness_max_s : float
        Largest such lateness, s: the relay's timing precision.

    Notes
    -----
    Once nothing is pending: ``received + duplicated = dropped + no_peer + forwarded + send_errors
    + unsent_at_stop``.
    """

    received: int = 0
    bytes_received: int = 0
    dropped: int = 0
    duplicated: int = 0
    reordered: int = 0
    delayed: int = 0
    forwarded: int = 0
    bytes_forwarded: int = 0
    no_peer: int = 0
    send_errors: int = 0
    unsent_at_stop: int = 0
    delay_sum_s: float = 0.0
    lateness_sum_s: float = 0.0
    lateness_max_s: float = 0.0

    @property
    def mean_delay_s(self) -> float:
        """Mean scheduled delay of the forwarded copies, s (0 when none was forwarded)."""
        return self.delay_sum_s / self.forwarded if self.forwarded else 0.0

    @property
    def mean_lateness_s(self) -> float:
        """Mean lateness of the forwarded copies behind their schedule, s."""
        return self.lateness_sum_s / self.forwarded if self.forwarded else 0.0

    def as_dict(self) -> dict:
        """Plain dict of the counts plus mean delay and lateness in ms (for JSON)."""
        out = dataclasses.asdict(self)
        out["mean_delay_ms"] = round(1e3 * self.mean_delay_s, 3)
        out["mean_lateness_ms"] = round(1e3 * self.mean_lateness_s, 3)
        out["lateness_max_ms"] = round(1e3 * self.lateness_max_s, 3)
        return out

    def summary(self) -> str:
        """One line for humans."""
        line = (f"received {self.received} forwarded {self.forwarded} dropped {self.dropped} "
                f"duplicated {self.duplicated} reordered {self.reordered} delayed {self.delayed} "
                f"bytes {self.bytes_received}/{self.bytes_forwarded} in/out "
                f"mean delay {1e3 * self.mean_delay_s:.2f} ms late mean {1e3 * self.mean_lateness_s:.2f} "
                f"max {1e3 * self.lateness_max_s:.2f} ms")
        extras = [f"{name} {getattr(self, name)}" for name in ("no_peer", "send_errors", "unsent_at_stop")
                  if getattr(self, name)]
        return line + (" " + " ".join(extras) if extras else "")


# ---------------------------------------------------------------------------------------------
# Addresses and ports
# ---------------------------------------------------------------------------------------------
def parse_address(text: str) -> tuple[str, int]:
    """Parse ``HOST:PORT`` (``[V6ADDR]:PORT`` for IPv6) into ``(host, port)``.

    Raises
    ------
    ValueError
        With the offending text, when it is not of that form or the port is not in 0-65535.
    """
    host, sep, port_text = text.rpartition(":")
    if not sep or not host or not port_text:
        raise ValueError(f"address {text!r} must be HOST:PORT, e.g. 127.0.0.1:14550")
    if host.startswith("[") and host.endswith("]"):
        host = host[1:-1]
    try:
        port = int(port_text)
    except ValueError:
        raise ValueError(f"address {text!r}: port {port_text!r} is not an integer") from None
    if not 0 <= port <= 65535:
        raise ValueError(f"address {text!r}: port {port} is not in 0-65535")
    return host, port


def check_address(address, role: str) -> tuple[str, int]:
    if isinstance(address, str):
        return parse_address(address)
    try:
        host, port = address
    except (TypeError, ValueError):
        raise ValueError(f"{role} address {address!r} must be (host, port) or 'HOST:PORT'") from None
    if not isinstance(host, str) or isinstance(port, bool) or not isinstance(port, int) \
            or not 0 <= port <= 65535:
        raise ValueError(f"{role} address {address!r} must be (host: str, port: int in 0-65535)")
    return host, port


def free_udp_port(host: str = "127.0.0.1") -> int:
    """A UDP port that was free on ``host`` a moment ago (bind port 0, read it, release it).

    Another process may take it before the caller binds it; where the code under test accepts
    port 0, binding 0 and reading the port back is race-free and better.
    """
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    with socket.socket(family, socket.SOCK_DGRAM) as probe:
        probe.bind((host, 0))
        return probe.getsockname()[1]


def resolve_address(host: str, port: int, passive: bool):
    flags = socket.AI_PASSIVE if passive else 0
    infos = socket.getaddrinfo(host or None, port, socket.AF_UNSPEC, socket.SOCK_DGRAM, 0, flags)
    # Prefer IPv4 when a name resolves to both, as MAVLink tools do.
    infos.sort(key=lambda info: info[0] != socket.AF_INET)
    family, _, _, _, sockaddr = infos[0]
    return family, sockaddr


def open_udp_socket(family, bind_address):
    sock = socket.socket(family, socket.SOCK_DGRAM)
    try:
        for option in (socket.SO_RCVBUF, socket.SO_SNDBUF):
            try:
                sock.setsockopt(socket.SOL_SOCKET, option, SOCKET_BUFFER_BYTES)
            except OSError:
                pass  # the kernel's default buffer is then used; the relay still works
        sock.bind(bind_address)
        sock.setblocking(False)
    except BaseException:
        sock.close()
        raise
    return sock
