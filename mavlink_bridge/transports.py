"""Transports of a :class:`mavlink_bridge.links.Link`: read, write, fileno and close over a
plain UDP socket (:class:`UdpTransport`) and over the pymavlink connection objects (TCP client
and server, serial through pyserial) or :class:`mavlink_bridge.posix_serial.PosixSerialPort`.

UDP does not go through ``pymavlink.mavutil``: importing that module also imports numpy and two
complete "all" dialects (about 40 MB of a process's memory, docs/performance.md#footprint), which
the autopilot on a small companion computer cannot spare. :class:`UdpTransport` keeps the
behaviour of ``mavutil.mavudp`` that links rely on (listed in its docstring).
"""
from __future__ import annotations

import contextlib
import errno
import select
import socket
import time

from .link_urls import STREAM_WRITE_TIMEOUT_S
from .posix_serial import PosixSerialPort

#: The largest datagram read at once (the UDP limit), bytes.
UDP_MAX_DATAGRAM = 65535
#: Errors of a non-blocking ``recvfrom`` that mean "nothing to read" (ECONNREFUSED: an ICMP
#: port-unreachable from an earlier send to a peer not listening yet).
_NOTHING_TO_READ = (errno.EAGAIN, errno.EWOULDBLOCK, errno.ECONNREFUSED)


# ---------------------------------------------------------------------------------------------
# Transports: read/write/fileno/close over the pymavlink connection objects
# ---------------------------------------------------------------------------------------------
def _send_all(sock: socket.socket, data: bytes, timeout_s: float) -> bool:
    """Send every byte on a non-blocking stream socket, waiting for room up to ``timeout_s``."""
    view = memoryview(data)
    deadline = time.monotonic() + timeout_s
    while view:
        with contextlib.suppress(BlockingIOError):   # no room yet: wait below
            sent = sock.send(view)
            view = view[sent:]
            continue
        remaining = deadline - time.monotonic()
        if remaining <= 0.0:
            return False
        select.select([], [sock], [], remaining)
    return True


class UdpTransport:
    """A non-blocking UDP socket with ``mavutil.mavudp``'s conventions.

    ``udpin`` (``listen=True``) binds HOST:PORT (``SO_REUSEADDR``) and sends every frame to every
    address heard from; with ``client_timeout_s`` > 0, addresses silent for longer are dropped
    when there are others, one always kept. ``udpout`` sends to HOST:PORT (the name resolved
    once, at the first send that can) from an ephemeral port. A failed send is not an error (the frame is lost, as on the
    air); a read returns ``b""`` when nothing is waiting.

    Parameters
    ----------
    host : str
    port : int
    listen : bool
        True for ``udpin``, False for ``udpout``.
    client_timeout_s : float
        ``udpin``: forget a client silent for this long, s (0 = never).
    """

    datagram = True

    def __init__(self, host: str, port: int, listen: bool, client_timeout_s: float = 0.0) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            if listen:
                self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
                self.sock.bind((host, int(port)))
            self.sock.setblocking(False)
        except OSError:
            self.sock.close()
            raise
        self.listen = listen
        self.host, self.port = host, int(port)
        self.destination = None         # udpout: (address, port), the name resolved once
        self.client_timeout_s = client_timeout_s
        #: udpin: client address -> wall time last heard from, s.
        self.clients: dict = {}

    def read(self) -> bytes:
        try:
            data, address = self.sock.recvfrom(UDP_MAX_DATAGRAM)
        except OSError as error:
            if error.errno in _NOTHING_TO_READ:
                return b""
            raise
        if self.listen:
            self.clients[address] = time.time()
        return data

    def write(self, data: bytes) -> bool:
        if not self.listen:
            with contextlib.suppress(OSError):   # includes a name that does not resolve (yet)
                if self.destination is None:
                    self.destination = (socket.gethostbyname(self.host), self.port)
                self.sock.sendto(data, self.destination)
            return True
        clients = self.clients
        if not clients:
            return False  # udpin: nobody has been heard from yet, so nowhere to send.
        timeout = self.client_timeout_s
        now = time.time() if timeout > 0.0 and len(clients) > 1 else 0.0
        for address, heard in list(clients.items()):
            if now and heard + timeout <= now and len(clients) > 1:
                del clients[address]            # silent too long; at least one client is kept
                continue
            with contextlib.suppress(OSError):
                self.sock.sendto(data, address)
        return True

    def fileno(self) -> int | None:
        return self.sock.fileno()

    def has_peer(self) -> bool:
        return not self.listen or bool(self.clients)

    def local_address(self):
        return self.sock.getsockname()

    def close(self) -> None:
        self.sock.close()


class TcpClientTransport:
    datagram = False

    def __init__(self, connection) -> None:
        self.connection = connection
        self.peer_closed = False

    def _drop(self) -> None:
        if self.connection.port is not None:
            self.connection.port.close()
            self.connection.port = None
        self.peer_closed = True

    def read(self) -> bytes:
        sock = self.connection.port
        if sock is None:
            return b""
        try:
            data = sock.recv(65536)
        except BlockingIOError:
            return b""
        except OSError:
            self._drop()
            raise
        if not data:
            self._drop()  # orderly shutdown by the server
        return data

    def write(self, data: bytes) -> bool:
        sock = self.connection.port
        if sock is None:
            return False
        try:
            return _send_all(sock, data, STREAM_WRITE_TIMEOUT_S)
        except OSError:
            self._drop()
            raise

    def fileno(self) -> int | None:
        return None if self.connection.port is None else self.connection.port.fileno()

    def has_peer(self) -> bool:
        return self.connection.port is not None

    def local_address(self):
        return None if self.connection.port is None else self.connection.port.getsockname()

    def close(self) -> None:
        if self.connection.port is not None:
            self.connection.close()
            self.connection.port = None


class TcpServerTransport:
    """``tcpin``: one client at a time; when it leaves, the next connection is accepted."""

    datagram = False

    def __init__(self, connection) -> None:
        self.connection = connection
        self.accepted_clients = 0

    def _drop_client(self) -> None:
        connection = self.connection
        if connection.port is not None:
            connection.port.close()
            connection.port = None
        connection.fd = connection.listen.fileno()

    def read(self) -> bytes:
        connection = self.connection
        if connection.port is None:
            try:
                client, _address = connection.listen.accept()
            except (BlockingIOError, InterruptedError):
                return b""
            client.setblocking(False)
            client.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            client.set_inheritable(False)
            connection.port = client
            connection.fd = client.fileno()
            self.accepted_clients += 1
        try:
            data = connection.port.recv(65536)
        except BlockingIOError:
            return b""
        except OSError:
            self._drop_client()
            raise
        if not data:
            self._drop_client()
        return data

    def write(self, data: bytes) -> bool:
        sock = self.connection.port
        if sock is None:
            return False
        try:
            return _send_all(sock, data, STREAM_WRITE_TIMEOUT_S)
        except OSError:
            self._drop_client()
            raise

    def fileno(self) -> int | None:
        connection = self.connection
        return connection.port.fileno() if connection.port is not None else connection.listen.fileno()

    def has_peer(self) -> bool:
        return self.connection.port is not None

    def local_address(self):
        return self.connection.listen.getsockname()

    def close(self) -> None:
        self.connection.close()
        self.connection.port = None


class PyserialTransport:
    datagram = False

    def __init__(self, connection) -> None:
        self.connection = connection

    def read(self) -> bytes:
        return bytes(self.connection.port.read(4096))

    def write(self, data: bytes) -> bool:
        return self.connection.port.write(data) == len(data)

    def fileno(self) -> int | None:
        return self.connection.fd

    def has_peer(self) -> bool:
        return True

    def local_address(self):
        return None

    def close(self) -> None:
        self.connection.close()


class PosixSerialTransport:
    datagram = False

    def __init__(self, port: PosixSerialPort) -> None:
        self.port = port

    def read(self) -> bytes:
        return self.port.read(4096)

    def write(self, data: bytes) -> bool:
        return self.port.write(data)

    def fileno(self) -> int | None:
        return self.port.fd

    def has_peer(self) -> bool:
        return self.port.fd is not None

    def local_address(self):
        return None

    def close(self) -> None:
        self.port.close()


def open_transport(address, *, source_system: int = 255, source_component: int = 0,
                   serial_backend: str = "auto", udp_timeout: float = 0.0, retries: int = 3,
                   retry_delay: float = 0.2):
    """Open the transport of a parsed link URL (``link_urls.LinkAddress``).

    Returns
    -------
    (connection, transport)
        The pymavlink connection underneath (None for UDP and the termios serial port) and the
        transport; ``source_system`` and ``source_component`` only matter to pymavlink's own
        helpers on the connection. The transports carry bytes, so NMEA uses them too.

    Raises
    ------
    ValueError
        For an unknown or unavailable serial backend.
    OSError
        If the transport cannot be opened.
    """
    if address.kind in ("udpin", "udpout"):
        # A plain socket: no pymavlink.mavutil (and hence no numpy) in the process.
        return None, UdpTransport(address.host, address.port, address.kind == "udpin", udp_timeout)
    if address.kind == "serial":
        if serial_backend not in ("auto", "pyserial", "termios"):
            raise ValueError(f"unknown serial backend {serial_backend!r}")
        use_pyserial = serial_backend == "pyserial" or (serial_backend == "auto"
                                                        and pyserial_available())
        if not use_pyserial:
            return None, PosixSerialTransport(PosixSerialPort(address.device, address.baud))
        if not pyserial_available():
            raise ValueError("serial_backend='pyserial' but pyserial is not installed")
    from pymavlink import mavutil    # TCP and pyserial only (see the module docstring)

    common = dict(source_system=source_system, source_component=source_component)
    if address.kind == "serial":
        connection = mavutil.mavlink_connection(address.device, baud=address.baud, **common)
        return connection, PyserialTransport(connection)
    if address.kind == "tcp":
        connection = mavutil.mavlink_connection(address.url, retries=retries,
                                                reconnect_delay=retry_delay, **common)
        return connection, TcpClientTransport(connection)
    connection = mavutil.mavlink_connection(address.url, **common)
    return connection, TcpServerTransport(connection)


def pyserial_available() -> bool:
    """Return True if pyserial (needed by pymavlink's serial connection) can be imported."""
    try:
        import serial  # noqa: F401
    except ImportError:
        return False
    return True
