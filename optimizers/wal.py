"""Read an SQLite write-ahead log without SQLite: how much of it SQLite will replay, and whether it is torn.

SQLite replays a WAL up to its last intact commit frame and silently drops the rest, so a log cut or
damaged after a crash loses commits without a word.  :func:`inspect_wal` reads the log's header and frames
(salts and cumulative checksums) as the file format defines them
(https://www.sqlite.org/fileformat.html#the_write_ahead_log), *before* SQLite opens the database, and
says what SQLite will keep and whether the part it drops belongs to the current log (torn) or is merely
stale frames of an earlier cycle of the log (normal).
"""

from __future__ import annotations

import struct
from dataclasses import dataclass
from pathlib import Path

__all__ = ["WalState", "inspect_wal"]

_WAL_MAGIC = (0x377F0682, 0x377F0683)  # checksums little-endian / big-endian words
_WAL_HEADER, _FRAME_HEADER = 32, 24


@dataclass(frozen=True)
class WalState:
    """What the write-ahead log next to a store holds (:func:`inspect_wal`), before SQLite replays it.

    ``committed_frames``: frames up to the last intact commit frame (SQLite replays these);
    ``discarded_bytes``: bytes after them that SQLite will drop; ``torn``: some of those bytes belong to the
    current log (a partial frame, a damaged frame with the log's salt, or a log without a valid header),
    i.e. the log was cut or damaged, not merely left with stale frames of an earlier cycle.
    """

    exists: bool
    size: int = 0
    committed_frames: int = 0
    discarded_bytes: int = 0
    torn: bool = False
    reason: str = ""


def _checksum(data: bytes, s0: int, s1: int, big_endian: bool) -> tuple[int, int]:
    words = struct.unpack((">" if big_endian else "<") + f"{len(data) // 4}I", data)
    for i in range(0, len(words), 2):
        s0 = (s0 + words[i] + s1) & 0xFFFFFFFF
        s1 = (s1 + words[i + 1] + s0) & 0xFFFFFFFF
    return s0, s1


def inspect_wal(store_path: str | Path) -> WalState:
    """Read ``<store>-wal``'s header and frames (checksums included) without SQLite; see :class:`WalState`."""
    wal = Path(str(store_path) + "-wal")
    try:
        data = wal.read_bytes()
    except FileNotFoundError:
        return WalState(False)
    size = len(data)
    if size == 0:
        return WalState(True)
    if size < _WAL_HEADER:
        return WalState(True, size, 0, size, True, f"the log is {size} bytes, shorter than its header")
    magic, version, page_size, _, salt1, salt2, c1, c2 = struct.unpack(">8I", data[:_WAL_HEADER])
    if magic not in _WAL_MAGIC or not (512 <= page_size <= 65536 and page_size & (page_size - 1) == 0):
        return WalState(True, size, 0, size, True, "the log's header is damaged")
    big = magic == _WAL_MAGIC[1]
    s0, s1 = _checksum(data[:24], 0, 0, big)
    if (s0, s1) != (c1, c2):
        return WalState(True, size, 0, size, True, "the log's header is damaged")
    frame = _FRAME_HEADER + page_size
    offset, n, committed, committed_end = _WAL_HEADER, 0, 0, _WAL_HEADER
    torn, reason = False, ""
    while True:
        if offset + frame > size:
            if offset < size:  # a partial frame: cut, or a kill in the middle of a write
                torn, reason = True, f"the log ends in a partial frame ({size - offset} of {frame} bytes)"
            break
        page_no, db_size, f_salt1, f_salt2, f1, f2 = struct.unpack(">6I", data[offset:offset + _FRAME_HEADER])
        if (f_salt1, f_salt2) != (salt1, salt2):
            break  # a stale frame of an earlier cycle of the log: legitimately ignored
        s0, s1 = _checksum(data[offset:offset + 8], s0, s1, big)
        s0, s1 = _checksum(data[offset + _FRAME_HEADER:offset + frame], s0, s1, big)
        if (s0, s1) != (f1, f2) or page_no == 0:
            torn, reason = True, f"frame {n} of the log is damaged"
            break
        n += 1
        offset += frame
        if db_size:
            committed, committed_end = n, offset
    return WalState(True, size, committed, size - committed_end, torn, reason)
