"""Transports of a :class:`mavlink_bridge.links.Link`: read, write, fileno and close over the
pymavlink connection objects (UDP, TCP client and server, serial through pyserial or
:class:`mavlink_bridge.posix_serial.PosixSerialPort`)."""
from __future__ import annotations

import contextlib
import os
import select
import socket
import time

# MAVLink 2 before pymavlink's mavutil is imported (it reads MAVLINK20 once, at import).
os.environ["MAVLINK20"] = "1"

from pymavlink import mavutil  # noqa: E402

from .link_urls import STREAM_WRITE_TIMEOUT_S  # noqa: E402
from .posix_serial import PosixSerialPort  # noqa: E402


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
    datagram = True

    def __init__(self, connection: mavutil.mavudp) -> None:
        self.connection = connection

    def read(self) -> bytes:
        data = self.connection.recv()
        return bytes(data) if data else b""

    def write(self, data: bytes) -> bool:
        connection = self.connection
        if connection.udp_server and not connection.clients:
            return False  # udpin: nobody has been heard from yet, so nowhere to send.
        connection.write(data)
        return True

    def fileno(self) -> int | None:
        return self.connection.port.fileno()

    def has_peer(self) -> bool:
        return not self.connection.udp_server or bool(self.connection.clients)

    def local_address(self):
        return self.connection.port.getsockname()

    def close(self) -> None:
        self.connection.close()


class TcpClientTransport:
    datagram = False

    def __init__(self, connection: mavutil.mavtcp) -> None:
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

    def __init__(self, connection: mavutil.mavtcpin) -> None:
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
            mavutil.set_close_on_exec(client.fileno())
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

    def __init__(self, connection: mavutil.mavserial) -> None:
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


def pyserial_available() -> bool:
    """Return True if pyserial (needed by pymavlink's serial connection) can be imported."""
    try:
        import serial  # noqa: F401
    except ImportError:
        return False
    return True
