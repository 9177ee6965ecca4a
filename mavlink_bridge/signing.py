"""MAVLink 2 message signing on the ground-station links: keys, key files, the verifier.

With a key on a link, every received frame must carry a valid signature made with that key and a
timestamp newer than the last one of its stream (link id, system, component); a new stream may
start at most one minute behind the signing clock. Keys come from a key file
(:func:`load_signing_key`), never over the air.
"""
from __future__ import annotations

import collections
import hashlib
import hmac
import os
from dataclasses import dataclass
from typing import Callable, Optional

from .dialect import sailboat as mavlink
from .dialect.sailboat import MAVLINK_IFLAG_SIGNED

SIGNATURE_BLOCK_LEN = mavlink.MAVLINK_SIGNATURE_BLOCK_LEN   # 13: link id, 6-byte time, 6-byte hash
SIGNING_EPOCH_UNIX_S = 1420070400          # 2015-01-01 00:00:00 UTC, the signing time origin
SIGNING_TICKS_PER_S = 100_000              # signing timestamps count 10 us
NEW_STREAM_WINDOW_TICKS = 60 * SIGNING_TICKS_PER_S   # a new stream may lag by one minute
MAX_SIGNING_STREAMS = 256                  # streams remembered per link (oldest forgotten)


def signing_timestamp(unix_time_s: float) -> int:
    """MAVLink 2 signing timestamp for a Unix time: 10 us units since 2015-01-01 UTC, >= 0."""
    return max(0, int((unix_time_s - SIGNING_EPOCH_UNIX_S) * SIGNING_TICKS_PER_S))


@dataclass(frozen=True)
class SigningKey:
    """A MAVLink 2 signing key and the link id this side stamps on what it signs.

    Attributes
    ----------
    secret_key : bytes
        The 32-byte secret shared with the ground stations.
    link_id : int
        0-255, carried in each outgoing signature.
    """

    secret_key: bytes
    link_id: int = 0

    def __post_init__(self):
        if not isinstance(self.secret_key, (bytes, bytearray)) or len(self.secret_key) != 32:
            raise ValueError("a MAVLink 2 signing key is exactly 32 bytes")
        if isinstance(self.link_id, bool) or not isinstance(self.link_id, int) or not (
                0 <= self.link_id <= 255):
            raise ValueError(f"signing link id must be an integer 0-255, got {self.link_id!r}")
        object.__setattr__(self, "secret_key", bytes(self.secret_key))

    def __repr__(self) -> str:   # never print the secret
        return f"SigningKey(secret_key=<32 bytes>, link_id={self.link_id})"


def load_signing_key(path) -> bytes:
    """Read a signing key file: 64 hexadecimal digits (whitespace ignored).

    Parameters
    ----------
    path : str or os.PathLike

    Returns
    -------
    bytes
        The 32-byte key.

    Raises
    ------
    ValueError
        If the file does not hold exactly 32 bytes in hex.
    OSError
        If it cannot be read.
    """
    with open(path, encoding="ascii", errors="replace") as fh:
        text = "".join(fh.read().split())
    if text.lower().startswith("0x"):
        text = text[2:]
    try:
        key = bytes.fromhex(text)
    except ValueError:
        raise ValueError(f"{os.fspath(path)}: a signing key file holds 64 hexadecimal digits")
    if len(key) != 32:
        raise ValueError(f"{os.fspath(path)}: the signing key is {len(key)} bytes, not 32 "
                         "(64 hexadecimal digits)")
    return key


def key_from_passphrase(passphrase: str) -> bytes:
    """The 32-byte key MAVProxy's ``signing setup PASSPHRASE`` derives: SHA-256 of the passphrase."""
    return hashlib.sha256(passphrase.encode("utf-8")).digest()


class SignatureVerifier:
    """Checks received frames against one link's key and keeps the signing clock."""

    def __init__(self, key: SigningKey, unix_clock: Callable[[], float]):
        self.key = key
        self._unix_clock = unix_clock
        self.timestamp = signing_timestamp(unix_clock())
        self._streams: collections.OrderedDict = collections.OrderedDict()

    def current_timestamp(self) -> int:
        self.timestamp = max(self.timestamp, signing_timestamp(self._unix_clock()))
        return self.timestamp

    def check(self, message) -> Optional[str]:
        """None if ``message`` is validly signed and new, else the rejection reason."""
        header = message.get_header()
        if not header.incompat_flags & MAVLINK_IFLAG_SIGNED:
            return "unsigned"
        frame = bytes(message.get_msgbuf())
        if len(frame) < SIGNATURE_BLOCK_LEN + 12:
            return "bad_signature"
        expected = hashlib.sha256(self.key.secret_key + frame[:-6]).digest()[:6]
        if not hmac.compare_digest(expected, frame[-6:]):
            return "bad_signature"
        link_id = frame[-SIGNATURE_BLOCK_LEN]
        stamp = int.from_bytes(frame[-12:-6], "little")
        stream = (link_id, header.srcSystem, header.srcComponent)
        last = self._streams.get(stream)
        if last is not None:
            if stamp <= last:
                return "replayed"
        elif stamp + NEW_STREAM_WINDOW_TICKS < self.current_timestamp():
            return "stale_timestamp"
        self._streams[stream] = stamp
        self._streams.move_to_end(stream)
        while len(self._streams) > MAX_SIGNING_STREAMS:
            self._streams.popitem(last=False)
        self.timestamp = max(self.timestamp, stamp)
        return None


def normalise_key(value, where: str) -> SigningKey:
    if isinstance(value, SigningKey):
        return value
    if isinstance(value, (bytes, bytearray)):
        return SigningKey(bytes(value))
    if isinstance(value, tuple) and len(value) == 2:
        return SigningKey(bytes(value[0]), int(value[1]))
    raise ValueError(f"{where}: expected a SigningKey, 32 key bytes or (key, link_id), "
                     f"got {type(value).__name__}")
