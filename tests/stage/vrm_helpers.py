"""Helpers of the VRM tests."""

from __future__ import annotations

from pathlib import Path


def rewrite_glb(path: Path, out: Path, edit) -> Path:
    """Copy a glTF binary with its JSON chunk changed by ``edit(doc)`` (or
    ``edit(doc, blob)``, which may append to the binary chunk's bytearray):
    test files built from the spec's structure."""
    import json
    import struct
    data = path.read_bytes()
    length = struct.unpack("<I", data[12:16])[0]
    doc = json.loads(data[20:20 + length])
    rest = data[20 + length:]
    blob = bytearray(rest[8:8 + struct.unpack("<I", rest[:4])[0]]) if rest else bytearray()
    if edit.__code__.co_argcount == 2:
        edit(doc, blob)
        blob.extend(b"\0" * (-len(blob) % 4))
        doc["buffers"][0]["byteLength"] = len(blob)
        rest = struct.pack("<I", len(blob)) + b"BIN\0" + bytes(blob)
    else:
        edit(doc)
    text = json.dumps(doc).encode()
    text += b" " * (-len(text) % 4)
    body = struct.pack("<I", len(text)) + b"JSON" + text + rest
    out.write_bytes(b"glTF" + struct.pack("<II", 2, 12 + len(body)) + body)
    return out
