"""Link URLs and the port and id conventions of the vehicle and ground-station links.

URLs are spelled as pymavlink and MAVProxy spell them:

| URL | meaning |
| --- | --- |
| ``udpin:HOST:PORT`` | listen on HOST:PORT (``0.0.0.0`` for every interface; port 0 picks a free port); replies go to every address heard from |
| ``udpout:HOST:PORT`` | send to HOST:PORT from an ephemeral port; replies arrive on that port |
| ``udp:HOST:PORT`` | legacy spelling of ``udpin`` |
| ``tcp:HOST:PORT`` | connect to a TCP server |
| ``tcpin:HOST:PORT`` | accept one TCP client at a time on HOST:PORT |
| ``/dev/ttyUSB0`` or ``/dev/ttyUSB0,57600`` or ``COM3,57600`` | serial device, optional ``,BAUD`` (default 115200) |
"""
from __future__ import annotations

import re
from dataclasses import dataclass

from .dialect import sailboat as mavlink


# ---------------------------------------------------------------------------------------------
# Port and id conventions
# ---------------------------------------------------------------------------------------------
VEHICLE_LINK_PORT = 9005
"""Default UDP port of the vehicle link for instance 0. It stays clear, for every instance number,
of ArduPilot SITL's 5760 + 10 N (TCP) and 9002/9003 + 10 N (JSON physics) and of the ground
stations' 14550 + 10 N, because 9005 differs from each of them modulo 10."""

GCS_PORT = 14550
"""UDP port where ground stations listen by default (instance 0)."""

INSTANCE_PORT_STEP = 10
"""Port offset per instance (ArduPilot's ``-I N`` convention)."""

AUTOPILOT_COMPONENT_ID = mavlink.MAV_COMP_ID_AUTOPILOT1
"""Component id of the autopilot on both of its links (1)."""

BOARD_COMPONENT_ID = mavlink.MAV_COMP_ID_PERIPHERAL
"""Component id of the sensor-and-servo board (or the SITL standing in for it) on the vehicle
link (158, "generic autopilot peripheral")."""

DEFAULT_BAUD = 115200
"""Serial rate used when a serial URL gives none, bit/s (pymavlink's default)."""

MAX_READS_PER_RECV = 1000
"""Most transport reads in one :meth:`Link.recv` call, so a flooded link cannot stall the caller."""

MAX_RESCANS_PER_READ = 64
"""Most rescans after a false start marker per transport read. Real traffic needs a few; the cap
keeps a hostile datagram made of marker bytes from costing quadratic time (beyond it, the
rest of the read is skipped frame by frame, as pymavlink does)."""

STREAM_WRITE_TIMEOUT_S = 0.5
"""Longest a TCP write waits for socket buffer space, s; then the packet counts as a send failure."""


def instance_port(base: int, instance: int) -> int:
    """Return the port of instance ``instance`` for a base port: ``base + 10 * instance``.

    Parameters
    ----------
    base : int
        Port of instance 0, 1-65535.
    instance : int
        Instance number (``-I/--instance``), 0 or more.

    Raises
    ------
    ValueError
        If an argument is not an integer, out of range, or the result exceeds 65535.
    """
    for name, value in (("base", base), ("instance", instance)):
        if isinstance(value, bool) or not isinstance(value, int):
            raise ValueError(f"{name} must be an integer, got {value!r}")
    if not 1 <= base <= 65535:
        raise ValueError(f"base port {base} is outside 1-65535")
    if instance < 0:
        raise ValueError(f"instance {instance} is negative")
    port = base + INSTANCE_PORT_STEP * instance
    if port > 65535:
        raise ValueError(f"instance {instance} puts base port {base} at {port}, beyond 65535")
    return port


def default_system_id(instance: int) -> int:
    """Return the vehicle's MAVLink system id for an instance: ``1 + instance`` (1-255)."""
    if isinstance(instance, bool) or not isinstance(instance, int) or not 0 <= instance <= 254:
        raise ValueError(f"instance {instance!r} gives no valid system id (1-255)")
    return 1 + instance


def default_vehicle_urls(instance: int = 0, host: str = "127.0.0.1") -> tuple[str, str]:
    """Return the default (SITL side, autopilot side) vehicle-link URLs of an instance.

    The SITL (standing in for the boat's board) listens with ``udpin``; the autopilot sends to it
    with ``udpout`` and its first heartbeat tells the SITL where to reply.
    """
    port = instance_port(VEHICLE_LINK_PORT, instance)
    return f"udpin:{host}:{port}", f"udpout:{host}:{port}"


def default_gcs_url(instance: int = 0, host: str = "127.0.0.1") -> str:
    """Return the autopilot's default ground-station URL: ``udpout:127.0.0.1:14550 + 10 N``."""
    return f"udpout:{host}:{instance_port(GCS_PORT, instance)}"


# ---------------------------------------------------------------------------------------------
# URL parsing
# ---------------------------------------------------------------------------------------------
class LinkUrlError(ValueError):
    """A link URL that this package cannot open, with the reason and the accepted forms."""


ACCEPTED_FORMS = ("udpin:HOST:PORT", "udpout:HOST:PORT", "udp:HOST:PORT", "tcp:HOST:PORT",
                  "tcpin:HOST:PORT", "/dev/DEVICE[,BAUD]", "COMn[,BAUD]")

_SOCKET_SCHEMES = {"udpin": "udpin", "udp": "udpin", "udpout": "udpout", "tcp": "tcp", "tcpin": "tcpin"}
_UNSUPPORTED_SCHEMES = ("udpbcast", "mcast", "ws", "wss", "wsserver", "uds", "unix", "csv")
_WINDOWS_PORT = re.compile(r"^(COM\d+|\\\\\.\\COM\d+)$", re.IGNORECASE)


@dataclass(frozen=True)
class LinkAddress:
    """A parsed, validated link URL.

    Attributes
    ----------
    kind : str
        ``"udpin"``, ``"udpout"``, ``"tcp"``, ``"tcpin"`` or ``"serial"``.
    host : str or None
        Host name or IPv4 address (socket kinds).
    port : int or None
        Port, 0-65535 (0, "any free port", only for ``udpin`` and ``tcpin``).
    device : str or None
        Serial device path (``serial``).
    baud : int or None
        Serial rate, bit/s (``serial``).
    """

    kind: str
    host: str | None = None
    port: int | None = None
    device: str | None = None
    baud: int | None = None

    @property
    def url(self) -> str:
        """The canonical URL (pymavlink spelling; serial as ``DEVICE,BAUD``)."""
        if self.kind == "serial":
            return f"{self.device},{self.baud}"
        return f"{self.kind}:{self.host}:{self.port}"


def _accepted() -> str:
    return "accepted forms: " + ", ".join(ACCEPTED_FORMS)


def parse_link_url(url: str, baud: int | None = None) -> LinkAddress:
    """Parse and validate a link URL.

    Parameters
    ----------
    url : str
        See the module docstring for the accepted forms.
    baud : int, optional
        Serial rate, bit/s, for a serial URL without ``,BAUD`` (or equal to it). Not allowed with
        socket URLs.

    Returns
    -------
    LinkAddress

    Raises
    ------
    LinkUrlError
        With the reason and the accepted forms.
    """
    if not isinstance(url, str) or not url.strip():
        raise LinkUrlError(f"empty link URL {url!r}; {_accepted()}")
    text = url.strip()
    scheme, has_colon, rest = text.partition(":")
    scheme_lower = scheme.lower()
    if has_colon and scheme_lower in _SOCKET_SCHEMES:
        kind = _SOCKET_SCHEMES[scheme_lower]
        if baud is not None:
            raise LinkUrlError(f"{url!r}: a baud rate applies to serial links only")
        host, has_port, port_text = rest.rpartition(":")
        if not has_port or not host:
            raise LinkUrlError(f"{url!r}: expected {scheme_lower}:HOST:PORT; {_accepted()}")
        if ":" in host or host.startswith("["):
            raise LinkUrlError(f"{url!r}: IPv6 addresses are not supported by pymavlink's sockets")
        if not port_text.isdigit():
            raise LinkUrlError(f"{url!r}: port {port_text!r} is not a number")
        port = int(port_text)
        if not 0 <= port <= 65535:
            raise LinkUrlError(f"{url!r}: port {port} is outside 0-65535")
        if port == 0 and kind not in ("udpin", "tcpin"):
            raise LinkUrlError(f"{url!r}: port 0 (any free port) only makes sense for udpin and tcpin")
        return LinkAddress(kind=kind, host=host, port=port)
    if has_colon and scheme_lower in _UNSUPPORTED_SCHEMES:
        raise LinkUrlError(f"{url!r}: {scheme_lower}: links are not supported here; {_accepted()}")
    device, has_comma, baud_text = text.partition(",")
    if not (device.startswith("/") or _WINDOWS_PORT.match(device)):
        raise LinkUrlError(f"unrecognised link URL {url!r}; {_accepted()}")
    url_baud = None
    if has_comma:
        if not baud_text.isdigit() or int(baud_text) <= 0:
            raise LinkUrlError(f"{url!r}: baud rate {baud_text!r} is not a positive integer")
        url_baud = int(baud_text)
    if baud is not None:
        if isinstance(baud, bool) or not isinstance(baud, int) or baud <= 0:
            raise LinkUrlError(f"baud rate {baud!r} is not a positive integer")
        if url_baud is not None and url_baud != baud:
            raise LinkUrlError(f"{url!r}: URL baud {url_baud} disagrees with baud argument {baud}")
    chosen = url_baud if url_baud is not None else baud if baud is not None else DEFAULT_BAUD
    return LinkAddress(kind="serial", device=device, baud=chosen)
