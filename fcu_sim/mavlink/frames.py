"""Split a UDP datagram into MAVLink frames (pure).

A datagram may hold several frames, garbage between them, or a truncated frame at the
end. :func:`split_frames` returns the complete frames (still unchecked: the CRC and the
signature are checked later) and the number of bytes it had to skip. It never raises.

Frame layout (MAVLink devguide, "Serialization"):

* v2: ``0xFD len incompat compat seq sysid compid msgid[3] payload[len] crc[2]
  [signature 13 if incompat & 1]`` (10 + len + 2 (+ 13) bytes);
* v1: ``0xFE len seq sysid compid msgid payload[len] crc[2]`` (6 + len + 2 bytes).
"""

from __future__ import annotations

STX_V2 = 0xFD
STX_V1 = 0xFE
IFLAG_SIGNED = 0x01
SIGNATURE_LEN = 13


def frame_length(buf: bytes, i: int) -> int:
    """Length of the frame starting at ``buf[i]`` (an STX), or 0 if the header is cut."""
    if buf[i] == STX_V2:
        if len(buf) - i < 10:
            return 0
        n = 10 + buf[i + 1] + 2
        if buf[i + 2] & IFLAG_SIGNED:
            n += SIGNATURE_LEN
        return n
    if len(buf) - i < 6:
        return 0
    return 6 + buf[i + 1] + 2


def split_frames(buf: bytes) -> tuple[list[bytes], int]:
    """Return (complete frames in order, bytes skipped as garbage or truncation)."""
    frames: list[bytes] = []
    skipped = 0
    i, n = 0, len(buf)
    while i < n:
        if buf[i] not in (STX_V2, STX_V1):
            i += 1
            skipped += 1
            continue
        length = frame_length(buf, i)
        if length == 0 or i + length > n:
            skipped += n - i  # truncated frame at the end of the datagram
            break
        frames.append(bytes(buf[i:i + length]))
        i += length
    return frames, skipped


def is_signed(frame: bytes) -> bool:
    return frame[0] == STX_V2 and bool(frame[2] & IFLAG_SIGNED)


def header_ids(frame: bytes) -> tuple[int, int, int]:
    """(sysid, compid, msgid) from a complete frame's header."""
    if frame[0] == STX_V2:
        return frame[5], frame[6], frame[7] | (frame[8] << 8) | (frame[9] << 16)
    return frame[3], frame[4], frame[5]
