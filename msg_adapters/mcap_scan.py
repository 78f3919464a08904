"""Reading a damaged MCAP file record by record, keeping every intact chunk (for ``recover``).

The ``mcap`` package's readers stop at the first bad record. This scanner instead checks each
chunk's CRC. After a damaged or torn record it resyncs on the next offset where a whole chunk
with a valid CRC starts. It keeps the schemas, channels and messages it can trust, and it
reports what it dropped: each bad chunk's time range where its header is readable, and a torn
tail.
"""

from __future__ import annotations

import struct
import zlib
from dataclasses import dataclass, field

__all__ = ["scan", "ScanResult"]

_MAGIC = b"\x89MCAP0\r\n"
_REC = struct.Struct("<BQ")
_MSG_HEAD = struct.Struct("<HIQQ")
_CHUNK_HEAD = struct.Struct("<QQQI")
_U16, _U32, _U64 = struct.Struct("<H"), struct.Struct("<I"), struct.Struct("<Q")


@dataclass
class ScanResult:
    schemas: dict = field(default_factory=dict)    # id -> (name, encoding, data)
    channels: dict = field(default_factory=dict)   # id -> (topic, schema id, encoding, meta)
    messages: list = field(default_factory=list)   # (channel id, seq, log ns, publish ns, data)
    dropped: list = field(default_factory=list)    # (file offset, start ns, end ns, reason)
    torn_tail: bool = False                        # the file ends inside a record

    @property
    def lost_anything(self) -> bool:
        return bool(self.dropped) or self.torn_tail


def _string(buf: bytes, at: int) -> tuple[str, int]:
    (n,) = _U32.unpack_from(buf, at)
    end = at + 4 + n
    if end > len(buf):
        raise ValueError("string past the record")
    return buf[at + 4:end].decode("utf-8"), end


def _schema(body: bytes, out: ScanResult) -> None:
    (sid,) = _U16.unpack_from(body, 0)
    name, at = _string(body, 2)
    enc, at = _string(body, at)
    (n,) = _U32.unpack_from(body, at)
    out.schemas[sid] = (name, enc, body[at + 4:at + 4 + n])


def _channel(body: bytes, out: ScanResult) -> None:
    cid, sid = struct.unpack_from("<HH", body, 0)
    topic, at = _string(body, 4)
    enc, at = _string(body, at)
    (n,) = _U32.unpack_from(body, at)
    at += 4
    end, meta = at + n, {}
    while at < end:
        k, at = _string(body, at)
        v, at = _string(body, at)
        meta[k] = v
    out.channels[cid] = (topic, sid, enc, meta)


def _records(buf: bytes, out: ScanResult, inside_chunk: bool) -> None:
    """The records of a chunk (trusted: its CRC was checked)."""
    pos = 0
    while pos + 9 <= len(buf):
        op, length = _REC.unpack_from(buf, pos)
        body = buf[pos + 9:pos + 9 + length]
        if len(body) < length:
            raise ValueError("record past the chunk")
        _one(op, body, out)
        pos += 9 + length


def _one(op: int, body: bytes, out: ScanResult) -> None:
    if op == 0x03:
        _schema(body, out)
    elif op == 0x04:
        _channel(body, out)
    elif op == 0x05:
        cid, seq, log, pub = _MSG_HEAD.unpack_from(body, 0)
        out.messages.append((cid, seq, log, pub, bytes(body[22:])))


def _chunk(buf: bytes, pos: int, length: int) -> tuple[bytes, int, int]:
    """(records, start ns, end ns) of the chunk whose body starts at pos, CRC checked."""
    start, end, size, crc = _CHUNK_HEAD.unpack_from(buf, pos)
    comp, at = _string(buf, pos + 28)
    (n,) = _U64.unpack_from(buf, at)
    data = buf[at + 8:at + 8 + n]
    if at + 8 + n > pos + length or len(data) < n:
        raise ValueError("chunk records past the record")
    if comp == "zstd":
        import zstandard
        records = zstandard.ZstdDecompressor().decompress(data, max_output_size=size)
    elif comp == "":
        records = data
    else:
        raise ValueError(f"compression {comp!r}")
    if len(records) != size or (crc and zlib.crc32(records) != crc):
        raise ValueError("chunk CRC mismatch")
    return records, start, end


def _try_chunk_at(buf: bytes, pos: int):
    """A whole, valid chunk record at pos: (records, start, end, next pos), or None."""
    if pos + 9 > len(buf) or buf[pos] != 0x06:
        return None
    _, length = _REC.unpack_from(buf, pos)
    if length < 41 or pos + 9 + length > len(buf):
        return None
    try:
        records, start, end = _chunk(buf, pos + 9, length)
    except Exception:  # noqa: BLE001 - not a chunk here
        return None
    return records, start, end, pos + 9 + length


def scan(data: bytes) -> ScanResult:
    out = ScanResult()
    if not data.startswith(_MAGIC):
        raise ValueError("not an MCAP file (no magic)")
    pos, n = len(_MAGIC), len(data)
    while pos < n:
        if pos + 9 > n:
            out.torn_tail = n - pos not in (0, len(_MAGIC)) or data[pos:] != _MAGIC
            break
        op, length = _REC.unpack_from(data, pos)
        end = pos + 9 + length
        if op == 0x0F or op == 0x02:  # DataEnd / Footer: the data section is over
            break
        if op == 0x06:
            got = _try_chunk_at(data, pos)
            if got is not None:
                records, _, _, end = got
                _records(records, out, True)
                pos = end
                continue
            head = None
            if pos + 9 + 16 <= n:
                head = struct.unpack_from("<QQ", data, pos + 9)
            nxt = _resync(data, pos + 1)
            if nxt is None and end > n:
                out.torn_tail = True  # the writer was killed inside this chunk
                break
            out.dropped.append((pos, head[0] if head else None, head[1] if head else None,
                                "damaged chunk"))
            if nxt is None:
                break
            pos = nxt
            continue
        if end > n or op not in (0x01, 0x03, 0x04, 0x05, 0x07, 0x08, 0x09, 0x0A, 0x0B,
                                 0x0C, 0x0D, 0x0E):
            nxt = _resync(data, pos + 1)
            if nxt is None:
                out.torn_tail = True
                break
            out.dropped.append((pos, None, None, f"unreadable record (opcode {op:#x})"))
            pos = nxt
            continue
        try:
            _one(op, data[pos + 9:end], out)
        except Exception:  # noqa: BLE001 - a damaged schema/channel/message outside chunks
            out.dropped.append((pos, None, None, f"unreadable record (opcode {op:#x})"))
        pos = end
    return out


def _resync(data: bytes, start: int):
    """The next offset from ``start`` where a whole, valid chunk begins, or None."""
    pos = data.find(b"\x06", start)
    while pos != -1:
        if _try_chunk_at(data, pos) is not None:
            return pos
        pos = data.find(b"\x06", pos + 1)
    return None
