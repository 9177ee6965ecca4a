"""STATUSTEXT chunking per MAVLink 2's long-statustext rules (``id`` and ``chunk_seq``)."""
from __future__ import annotations

STATUSTEXT_CHUNK_BYTES = 50   # width of STATUSTEXT.text


def split_statustext(text: str, max_chunks: int = 10) -> list[bytes]:
    """Split ``text`` (UTF-8) into STATUSTEXT chunks per MAVLink 2's long-statustext rules.

    A text of at most 50 bytes is one chunk (sent with ``id`` 0). A longer one becomes chunks of
    at most 50 bytes, cut between UTF-8 characters; the last chunk must be shorter than 50 bytes
    so that its NUL padding marks the end, so an empty chunk is appended when the text fills its
    last chunk exactly. At most ``max_chunks`` chunks: a longer text is cut at a character
    boundary first.

    Returns
    -------
    list of bytes
        The chunks' text fields in order (``chunk_seq`` 0, 1, ...).
    """
    data = text.encode("utf-8", errors="replace")
    if len(data) <= STATUSTEXT_CHUNK_BYTES:
        return [data]
    limit = max_chunks * STATUSTEXT_CHUNK_BYTES - 1   # leave room for the terminating NUL
    if len(data) > limit:
        cut = limit
        while cut > 0 and (data[cut] & 0xC0) == 0x80:   # do not split a multi-byte character
            cut -= 1
        data = data[:cut]
    chunks = []
    start = 0
    while start < len(data):
        end = min(start + STATUSTEXT_CHUNK_BYTES, len(data))
        while end < len(data) and end > start and (data[end] & 0xC0) == 0x80:
            end -= 1
        chunks.append(data[start:end])
        start = end
    if len(chunks[-1]) == STATUSTEXT_CHUNK_BYTES:
        chunks.append(b"")
    return chunks
