"""Contract frames straight to records: the receiving side of the vehicle link without pymavlink's
per-frame objects.

pymavlink's parser builds a message object (header object, payload copies, field lists) for every
frame before :func:`mavlink_bridge.vehicle_link.decode` turns it into a record; in the two-process
run that was most of the autopilot's CPU time (docs/performance.md). :class:`ContractFrameDecoder`
reads one MAVLink 2 frame of a contract message from a datagram (header, CRC with the message's
CRC_EXTRA, payload unpacked with the message's own ``struct``, truncated payloads zero-filled and
extension bytes past the known fields ignored, as pymavlink does) and gives the record through
the same decoders and validation as the pymavlink path.

It only takes the plain case: an unsigned MAVLink 2 frame (incompatibility flags 0) of a contract
message, complete within the datagram, with a good CRC and content that makes a valid record.
Anything else (other messages, MAVLink 1, signed frames, bad CRC, truncation, garbage, invalid
content) is left to pymavlink's parser, which counts and rejects it as it always did, so the two
paths give the same records, counters and rejection reasons (tests/test_fast_paths.py).
"""
from __future__ import annotations

import struct
from collections import namedtuple

from .dialect import sailboat as mavlink
from .vehicle_link import (DECODE_ERRORS, DEFAULT_CONFIG, InvalidRecordError, VehicleLinkConfig,
                           contract_decoders, frame_checksum as _checksum)

#: MAVLink 2 header after the start marker: length, incompat flags, compat flags, sequence,
#: system id, component id, message id (24 bits, low 16 then high 8).
_HEADER = struct.Struct("<BBBBBBHB")
#: Start marker, header and checksum of a MAVLink 2 frame, bytes.
_HEADER_LEN = 10
_CRC_LEN = 2
_MARKER_V2 = mavlink.PROTOCOL_MARKER_V2
_CRC = struct.Struct("<H")
#: What a decoder raises on content that makes no valid record.
_REJECTED = (InvalidRecordError,) + DECODE_ERRORS


def _field_reader(message_type):
    """A function: unpacked payload (wire order) -> the message's named fields (arrays as
    lists), read by the decoders as a pymavlink message's attributes."""
    names = message_type.ordered_fieldnames
    fields = namedtuple(f"{message_type.msgname}_fields", names)
    if not any(message_type.array_lengths):
        return fields._make
    spans = []
    k = 0
    for length in message_type.array_lengths:
        spans.append((k, length))
        k += length or 1

    def read(values):
        return fields._make([list(values[k:k + length]) if length else values[k]
                             for k, length in spans])
    return read


class ContractFrameDecoder:
    """Decodes the plain MAVLink 2 frames of the contract messages into records.

    Parameters
    ----------
    config : VehicleLinkConfig, optional
        Actuator scaling (as the link's :class:`~mavlink_bridge.vehicle_link.VehicleLinkCodec`).
    """

    def __init__(self, config: VehicleLinkConfig | None = None) -> None:
        self.config = config if config is not None else DEFAULT_CONFIG
        #: message id -> (its payload struct, payload size, CRC_EXTRA, field reader, decoder)
        self._types = {}
        for msg_id, decoder in contract_decoders().items():
            message_type = mavlink.mavlink_map[msg_id]
            unpacker = message_type.unpacker
            self._types[msg_id] = (unpacker, unpacker.size, bytes((message_type.crc_extra,)),
                                   _field_reader(message_type), decoder)

    def frame_at(self, data: bytes, offset: int):
        """Decode the frame starting at ``data[offset]`` if it is a plain contract frame.

        Returns
        -------
        tuple or None
            ``(end offset, system id, component id, record)``; None when the bytes there are
            anything else (left to pymavlink's parser, see the module docstring).
        """
        end_of_header = offset + _HEADER_LEN
        if data[offset] != _MARKER_V2 or len(data) < end_of_header:
            return None
        length, incompat, _compat, _seq, system, component, id_low, id_high = _HEADER.unpack_from(
            data, offset + 1)
        kind = self._types.get(id_low | id_high << 16)
        end = end_of_header + length + _CRC_LEN
        if kind is None or incompat or len(data) < end:
            return None
        unpacker, size, crc_extra, fields, decoder = kind
        if _checksum(data[offset + 1:end - _CRC_LEN] + crc_extra) != _CRC.unpack_from(
                data, end - _CRC_LEN)[0]:
            return None
        payload = data[end_of_header:end - _CRC_LEN]
        if length < size:
            payload += bytes(size - length)        # MAVLink 2 drops trailing zero bytes
        try:
            record = decoder(fields(unpacker.unpack_from(payload)), self.config)
        except _REJECTED:  # pymavlink's path counts it and says why
            return None
        return end, system, component, record


__all__ = ["ContractFrameDecoder"]
