"""Where an MCAP file is damaged: a walk over its records that names the byte offset of the first
one that cannot be right (a length past the end of its chunk or file, a chunk whose CRC does not
match), for the error a reader's failure becomes (``rosbags`` reports such damage as an internal
exception, e.g. "Python int too large to convert to C ssize_t")."""

from __future__ import annotations

import struct
import zlib
from pathlib import Path

__all__ = ["MAGIC", "find_damage"]

MAGIC = b"\x89MCAP0\r\n"
CHUNK = 0x06
FOOTER = 0x02
_RECORD = struct.Struct("<BQ")  # opcode, length of the body


def _inner(body: bytes, start: int) -> str | None:
    """The damage inside an uncompressed chunk's records (``start``: their offset in the file)."""
    pos = 0
    while pos < len(body):
        if pos + _RECORD.size > len(body):
            return f"a record header at byte {start + pos} is cut off by the end of its chunk"
        op, length = _RECORD.unpack_from(body, pos)
        if length > len(body) - pos - _RECORD.size:
            return (f"the record at byte {start + pos} (opcode 0x{op:02x}) claims {length} bytes, past the end of "
                    "its chunk")
        pos += _RECORD.size + length
    return None


def find_damage(path: Path) -> str | None:
    """What is wrong in the MCAP file at ``path`` and at which byte offset (None: nothing found)."""
    data = Path(path).read_bytes()
    if not data.startswith(MAGIC):
        return "it does not start with the MCAP magic"
    pos = len(MAGIC)
    while pos + _RECORD.size <= len(data):
        op, length = _RECORD.unpack_from(data, pos)
        body_at = pos + _RECORD.size
        if length > len(data) - body_at:
            return f"the record at byte {pos} (opcode 0x{op:02x}) claims {length} bytes, past the end of the file"
        if op == FOOTER:
            return None
        if op == CHUNK:
            body = data[body_at:body_at + length]
            _, _, size, crc, n = struct.unpack_from("<QQQII", body, 0)
            compression = body[32:32 + n].decode(errors="replace")
            (records_len,) = struct.unpack_from("<Q", body, 32 + n)
            records_at = 32 + n + 8
            records = body[records_at:records_at + records_len]
            if compression == "":
                if crc and zlib.crc32(records) != crc:
                    where = _inner(records, body_at + records_at)
                    return f"the chunk at byte {pos} fails its CRC check" + (f": {where}" if where else "")
                where = _inner(records, body_at + records_at)
                if where:
                    return f"in the chunk at byte {pos}, {where}"
        pos = body_at + length
    return None
