"""Reproducible Windows binaries: the time stamps a PE linker writes, set to zero.

zig's linker stamps the win64 DLL with the build time (COFF header, export and debug
directories) and a CodeView signature derived from it, and offers no flag to leave them out;
without this, two builds of the same sources differ and an FMU's SHA-256 (which a sweep
records to resume) would not survive a rebuild. Windows does not read these fields when it
loads a DLL, and a zero checksum is valid for one.
"""
from __future__ import annotations

import struct

_EXPORT, _DEBUG = 0, 6          # data directory indices
_CODEVIEW = 2                   # IMAGE_DEBUG_TYPE_CODEVIEW


def _file_offset(sections, rva):
    for virtual, size, raw in sections:
        if virtual <= rva < virtual + size:
            return raw + rva - virtual
    raise ValueError(f"RVA {rva:#x} lies in no section")


def without_timestamps(data):
    """``data`` (a PE image) with its time stamps, CodeView signature and checksum zeroed."""
    pe = bytearray(data)
    lfanew = struct.unpack_from("<I", pe, 0x3C)[0]
    if pe[lfanew:lfanew + 4] != b"PE\0\0":
        raise ValueError("not a PE image")
    coff = lfanew + 4
    n_sections, = struct.unpack_from("<H", pe, coff + 2)
    optional_size, = struct.unpack_from("<H", pe, coff + 16)
    optional = coff + 20
    struct.pack_into("<I", pe, coff + 4, 0)               # COFF TimeDateStamp
    magic, = struct.unpack_from("<H", pe, optional)
    struct.pack_into("<I", pe, optional + 64, 0)          # CheckSum
    directories = optional + (112 if magic == 0x20B else 96)
    table = optional + optional_size
    sections = []
    for k in range(n_sections):
        entry = table + 40 * k
        virtual_size, virtual, raw_size, raw = struct.unpack_from("<IIII", pe, entry + 8)
        sections.append((virtual, max(virtual_size, raw_size), raw))
    export_rva, export_size = struct.unpack_from("<II", pe, directories + 8 * _EXPORT)
    if export_size:
        struct.pack_into("<I", pe, _file_offset(sections, export_rva) + 4, 0)
    debug_rva, debug_size = struct.unpack_from("<II", pe, directories + 8 * _DEBUG)
    if debug_size:
        start = _file_offset(sections, debug_rva)
        for entry in range(start, start + debug_size, 28):
            struct.pack_into("<I", pe, entry + 4, 0)      # TimeDateStamp
            kind, size, _, pointer = struct.unpack_from("<IIII", pe, entry + 12)
            if kind == _CODEVIEW and pe[pointer:pointer + 4] == b"RSDS":
                pe[pointer + 4:pointer + 20] = bytes(16)  # the signature GUID
    return bytes(pe)
