"""Helpers of the VRM tests."""

from __future__ import annotations

from pathlib import Path


def rewrite_glb(path: Path, out: Path, edit) -> Path:
    """Copy a glTF binary with its JSON chunk changed by ``edit(doc)`` (the
    binary chunk kept as it is): test files built from the spec's structure."""
    import json
    import struct
    data = path.read_bytes()
    length = struct.unpack("<I", data[12:16])[0]
    doc = json.loads(data[20:20 + length])
    edit(doc)
    text = json.dumps(doc).encode()
    text += b" " * (-len(text) % 4)
    rest = data[20 + length:]
    body = struct.pack("<I", len(text)) + b"JSON" + text + rest
    out.write_bytes(b"glTF" + struct.pack("<II", 2, 12 + len(body)) + body)
    return out
