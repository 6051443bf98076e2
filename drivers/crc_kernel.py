"""Compiled checks for the control cycle's reply trains (numba): the Protocol 2.0 CRC over every
reply of a group read (and over the SYNC_WRITE each cycle sends, :func:`crc16_of`).

Why compiled: the CRC is a loop over every byte, about 75 ns a byte in Python; a 6-servo SYNC_READ
answer is 90 bytes. Compiled, checking the whole train costs about half a microsecond. Imported on
the first group transaction only (:func:`smhw.drivers.fastpath.kernels`), so opening a bus or
scanning does not pay numba's start-up. The table is derived from :func:`smhw.protocol.dxl2.crc16`.
"""

from __future__ import annotations

import numba
import numpy as np

from smhw.protocol.dxl2 import crc16

CRC_TABLE = np.array([crc16(bytes((i,))) for i in range(256)], dtype=np.uint16)
"""CRC-16/UMTS of each single byte: the usual byte-at-a-time table, derived from smhw.protocol."""

_jit = numba.njit(cache=True, nogil=True)


@_jit
def crc16_of(data: bytes, start: int, end: int, crc: int, table: np.ndarray) -> int:  # pragma: no cover
    """CRC-16/UMTS of ``data[start:end]``, continuing ``crc`` (0 to start one)."""
    for i in range(start, end):
        crc = ((crc << 8) ^ table[((crc >> 8) ^ data[i]) & 0xFF]) & 0xFFFF
    return crc


@_jit
def dxl2_train_ok(data: bytes, ids: bytes, length: int, table: np.ndarray) -> bool:  # pragma: no cover
    """True when ``data`` is exactly one unstuffed status packet per ID of ``ids``, in order,
    each with ``length`` data bytes, instruction 0x55 and a good CRC."""
    size = 11 + length
    if len(data) != size * len(ids):
        return False
    for k in range(len(ids)):
        p = k * size
        if data[p] != 0xFF or data[p + 1] != 0xFF or data[p + 2] != 0xFD or data[p + 3] != 0:
            return False
        if (
            data[p + 4] != ids[k]
            or data[p + 5] != ((length + 4) & 0xFF)
            or data[p + 6] != ((length + 4) >> 8)
        ):
            return False
        if data[p + 7] != 0x55:
            return False
        crc = crc16_of(data, p, p + size - 2, 0, table)
        if data[p + size - 2] != (crc & 0xFF) or data[p + size - 1] != (crc >> 8):
            return False
    return True


@_jit
def dxl2_fast_train_ok(data: bytes, ids: bytes, length: int, table: np.ndarray) -> bool:  # pragma: no cover
    """True when ``data`` is exactly a FAST_SYNC_READ reply (never stuffed): the 8-byte header
    (broadcast ID, LEN, 0x55), then per ID of ``ids`` in order ``ERR ID data(length) CRC``, each
    segment's CRC continuing the CRC of every byte before it."""
    seg = length + 4
    n = len(ids)
    if len(data) != 8 + n * seg:
        return False
    if data[0] != 0xFF or data[1] != 0xFF or data[2] != 0xFD or data[3] != 0 or data[4] != 0xFE:
        return False
    if data[5] | (data[6] << 8) != len(data) - 7 or data[7] != 0x55:
        return False
    crc = 0
    pos = 0
    for k in range(n):
        end = 8 + k * seg + seg - 2
        if data[8 + k * seg + 1] != ids[k]:
            return False
        crc = crc16_of(data, pos, end, crc, table)
        if data[end] != (crc & 0xFF) or data[end + 1] != (crc >> 8):
            return False
        pos = end
    return True
