"""NMEA 0183 over serial, TCP or UDP: where the sentences come from and go to
(docs/real-boat.md#nmea-0183-sentences).

URLs (the link URLs of docs/vehicle-link.md, plus a short UDP form):

| URL | input (``NmeaInput``) | output (``NmeaOutput``) |
| --- | --- | --- |
| ``/dev/ttyUSB0,4800`` | serial (NMEA 0183: 4800 bit/s; 38400 for NMEA-HS) | same |
| ``udp:PORT`` | listen on 0.0.0.0:PORT | - |
| ``udp:HOST:PORT``, ``udpin:HOST:PORT`` | listen on HOST:PORT | ``udp:``: send to HOST:PORT |
| ``udpout:HOST:PORT`` | - | send to HOST:PORT |
| ``tcp:HOST:PORT`` | connect to a server (multiplexer, Signal K on 10110) | connect and send |
| ``tcpin:HOST:PORT`` | accept one client | serve one client at a time |
"""
from __future__ import annotations

import contextlib
import re

from .link_urls import LinkUrlError, parse_link_url
from .nmea_decode import NmeaDecoder
from .transports import open_transport

#: Serial rate when the URL gives none, bit/s (NMEA 0183's standard rate).
NMEA_BAUD = 4800
#: The TCP port NMEA multiplexers and Signal K servers serve NMEA 0183 on.
NMEA_TCP_PORT = 10110
_SHORT_UDP = re.compile(r"^udp:(\d+)$", re.IGNORECASE)


def nmea_address(url: str, output: bool = False):
    """Parse an NMEA URL (module docstring) into a ``LinkAddress``.

    Raises
    ------
    LinkUrlError
        For a malformed URL, or one that cannot go in the direction asked.
    """
    text = str(url).strip()
    short = _SHORT_UDP.match(text)
    if short:
        if output:
            raise LinkUrlError(f"{url!r}: an NMEA output needs udp:HOST:PORT")
        text = f"udpin:0.0.0.0:{short.group(1)}"
    elif output and text.lower().startswith("udp:"):
        text = "udpout:" + text[4:]              # sending: udp:HOST:PORT is the destination
    elif output and text.lower().startswith("udpin:"):
        raise LinkUrlError(f"{url!r}: an NMEA output sends: use udp:HOST:PORT")
    elif not output and text.lower().startswith("udpout:"):
        raise LinkUrlError(f"{url!r}: an NMEA input listens: use udp:PORT or udp:HOST:PORT")
    serial = not re.match(r"^(udp|udpin|udpout|tcp|tcpin):", text, re.IGNORECASE)
    return parse_link_url(text, None if not serial or "," in text else NMEA_BAUD)


class NmeaInput:
    """Sentences in: a transport and an :class:`NmeaDecoder`.

    Parameters
    ----------
    url : str
        See the module docstring.

    Raises
    ------
    LinkUrlError, OSError
    """

    def __init__(self, url: str):
        self.address = nmea_address(url)
        self.url = self.address.url
        _, self._transport = open_transport(self.address)
        self.decoder = NmeaDecoder(datagrams=self._transport.datagram)
        self.io_errors = 0

    def fileno(self):
        return self._transport.fileno()

    def read(self, max_reads: int = 1000) -> list:
        """The bytes that have arrived, as read (one item per datagram on UDP), undecoded."""
        chunks = []
        for _ in range(max_reads):
            try:
                data = self._transport.read()
            except OSError:
                self.io_errors += 1
                break
            if not data:
                break
            chunks.append(data)
        return chunks

    def decode(self, chunks, now_s: float) -> list:
        """The records of ``chunks`` (from :meth:`read`), stamped ``now_s``."""
        out = []
        for data in chunks:
            out.extend(self.decoder.feed(data, now_s))
        return out

    def recv(self, now_s: float) -> list:
        """The records of everything that has arrived, stamped ``now_s``."""
        return self.decode(self.read(), now_s)

    def stats(self) -> dict:
        return {**self.decoder.stats(), "io_errors": self.io_errors}

    def close(self):
        self._transport.close()


class NmeaOutput:
    """Sentences out (the SITL's ``--nmea-out``).

    Parameters
    ----------
    url : str
        See the module docstring.
    """

    def __init__(self, url: str):
        self.address = nmea_address(url, output=True)
        self.url = self.address.url
        _, self._transport = open_transport(self.address)
        self.sent = 0
        self.failed = 0

    def send(self, sentences) -> bool:
        """Send sentences (strings with their CR LF) in one write (one datagram on UDP)."""
        if not sentences:
            return True
        if not self._transport.datagram:
            self._poll()
        try:
            ok = self._transport.write("".join(sentences).encode("ascii"))
        except OSError:
            ok = False
        if ok:
            self.sent += len(sentences)
        else:
            self.failed += len(sentences)
        return ok

    def _poll(self):
        """A TCP server accepts its client (and notices it leaving) on read; what a client sends
        to an instrument output is discarded."""
        # A read error (the client gone) shows at the next write, which counts it as failed.
        with contextlib.suppress(OSError):
            for _ in range(16):
                if not self._transport.read():
                    break

    def close(self):
        self._transport.close()
