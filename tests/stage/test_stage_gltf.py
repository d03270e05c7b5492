"""glTF files: the generated actors round-trip, broken files are refused in
one line naming the file, and the loader decodes what exporters write
(interleaved and sparse accessors, strips, skins)."""

from __future__ import annotations

import json
import struct

import numpy as np
import pygltflib
import pytest

from aria.errors import FileError
from aria.stage.assets import build_asset
from aria.stage.clips import clips_from_gltf
from aria.stage.gltf import GlbWriter, GltfError, MeshData, gltf_json, load_gltf

REQUIRED_CLIPS = {"idle", "bow", "open_arms", "dance", "tap", "jump", "kneel"}


@pytest.mark.parametrize("key", ["giggio", "valquiria"])
def test_generated_actor_round_trips(key, giggio, valquiria):
    actor = giggio if key == "giggio" else valquiria
    model = load_gltf(actor.model_path)
    assert set(model.node_names) == set(actor.rig.node_names), "the model's nodes are the rig's"
    for node in model.nodes:
        rig_node = actor.rig.nodes[actor.rig.node_names.index(node.name)]
        parent = model.nodes[node.parent].name if node.parent >= 0 else None
        assert parent == rig_node.parent
        assert np.allclose(node.translation, rig_node.translation, atol=1e-6)
    targets = model.morph_target_names()
    assert set(targets["mouth"]) == {"ahh", "ohh", "smile_left", "smile_right", "doubt_left", "doubt_right"}
    for node, target in actor.rig.morph_targets:
        assert target in targets[node]
    clips = clips_from_gltf(model, actor.rig)
    assert REQUIRED_CLIPS <= set(clips)
    assert clips["idle"].loop and not clips["bow"].loop
    # every clip animates rig nodes only, with sane keys
    for clip in clips.values():
        assert clip.duration > 0.5
        for track in clip.tracks:
            assert track.node in actor.rig.node_names
            assert np.all(np.diff(track.times) > 0)
    # the JSON says what the loader read
    doc = gltf_json(actor.model_path)
    assert doc["asset"]["version"] == "2.0"
    assert sorted(a["name"] for a in doc["animations"]) == sorted(clips)


def test_the_shipped_faces_have_every_feature(giggio):
    model = load_gltf(giggio.model_path)
    with_mesh = {n.name for n in model.nodes if n.mesh is not None}
    for part in ("head", "hair", "nose", "mouth", "jaw", "eye_left", "pupil_left", "lid_upper_left",
                 "lid_lower_left", "brow_left", "torso", "neck", "shoulder_left", "elbow_left", "hand_left",
                 "leg_left", "knee_left", "foot_left"):
        assert part in with_mesh, part
    asset = build_asset(giggio.name, model, giggio.rig)
    assert 3000 < len(asset.indices) // 3 < 40000, "a real character, cheap enough for llvmpipe"
    assert asset.morph_vertices > 200


def _writer_with_triangle() -> GlbWriter:
    w = GlbWriter()
    w.add_node("root")
    w.add_node("tri", "root", translation=(0, 1, 0))
    p = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], float)
    n = np.array([[0, 0, 1]] * 3, float)
    w.set_mesh("tri", "tri", [MeshData(p, n, np.array([0, 1, 2]),
                                       targets={"up": (np.array([[0, 0.5, 0]] * 3, float), np.zeros((3, 3)))})],
               ("up",))
    return w


def test_writer_and_loader_agree(tmp_path):
    path = tmp_path / "tri.glb"
    _writer_with_triangle().save(path)
    model = load_gltf(path)
    assert model.node_names == ("root", "tri")
    assert model.nodes[1].parent == 0
    assert model.meshes[0].target_names == ("up",)
    prim = model.meshes[0].primitives[0]
    assert np.allclose(prim.target_positions[0][:, 1], 0.5)
    assert list(prim.indices) == [0, 1, 2]


def _fails(path, *words):
    with pytest.raises(GltfError) as info:
        load_gltf(path)
    message = str(info.value)
    assert "\n" not in message, "one line"
    assert message.startswith(str(path)), "names the file"
    for word in words:
        assert word in message
    assert isinstance(info.value, FileError)
    return message


def test_broken_files_are_refused_in_one_line(tmp_path):
    good = _writer_with_triangle().to_bytes()
    text = tmp_path / "text.glb"
    text.write_text("hello, I am not a model")
    _fails(text, "glTF")
    truncated = tmp_path / "truncated.glb"
    truncated.write_bytes(good[: len(good) // 2])
    _fails(truncated, "truncated")
    missing = tmp_path / "missing.glb"
    _fails(missing, "cannot read")
    # valid container, bad JSON
    bad_json = tmp_path / "badjson.glb"
    body = b'{"asset": {"version": "2.0"}, "nodes": [ '
    body += b" " * (-len(body) % 4)
    bad_json.write_bytes(b"glTF" + struct.pack("<II", 2, 20 + len(body)) + struct.pack("<II", len(body), 0x4E4F534A)
                         + body)
    _fails(bad_json, "not a readable glTF")


def _edit_json(tmp_path, name, change) -> object:
    """A copy of a good file with its JSON edited."""
    src = tmp_path / "src.glb"
    _writer_with_triangle().save(src)
    gltf = pygltflib.GLTF2().load(str(src))
    change(gltf)
    out = tmp_path / name
    gltf.save_binary(str(out))
    return out


def test_unsupported_or_inconsistent_content_is_refused(tmp_path):
    def draco(g):
        g.extensionsRequired = ["KHR_draco_mesh_compression"]
    _fails(_edit_json(tmp_path, "draco.glb", draco), "KHR_draco_mesh_compression")

    def version(g):
        g.asset.version = "1.0"
    _fails(_edit_json(tmp_path, "v1.glb", version), "version")

    def lines(g):
        g.meshes[0].primitives[0].mode = 1
    _fails(_edit_json(tmp_path, "lines.glb", lines), "mode")

    def overrun(g):
        g.accessors[0].count = 1000
    _fails(_edit_json(tmp_path, "overrun.glb", overrun), "past the end")

    def cycle(g):
        g.nodes[1].children = [0]
    _fails(_edit_json(tmp_path, "cycle.glb", cycle), "tree")


def test_interleaved_sparse_and_strip_data(tmp_path):
    # two positions interleaved with normals, a sparse morph target, a triangle strip
    positions = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]], np.float32)
    normals = np.tile(np.array([0, 0, 1], np.float32), (4, 1))
    inter = np.hstack([positions, normals]).astype(np.float32).tobytes()
    sparse_idx = np.array([3], np.uint16).tobytes() + b"\0\0"
    sparse_val = np.array([[0, 0, 0.25]], np.float32).tobytes()
    idx = np.array([0, 1, 2, 3], np.uint16).tobytes()
    blob = inter + sparse_idx + sparse_val + idx
    o1, o2, o3 = len(inter), len(inter) + len(sparse_idx), len(inter) + len(sparse_idx) + len(sparse_val)
    doc = {
        "asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}],
        "nodes": [{"name": "quad", "mesh": 0}],
        "buffers": [{"byteLength": len(blob)}],
        "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": len(inter), "byteStride": 24},
                        {"buffer": 0, "byteOffset": o1, "byteLength": 2},
                        {"buffer": 0, "byteOffset": o2, "byteLength": len(sparse_val)},
                        {"buffer": 0, "byteOffset": o3, "byteLength": len(idx)}],
        "accessors": [
            {"bufferView": 0, "byteOffset": 0, "componentType": 5126, "count": 4, "type": "VEC3",
             "min": [0, 0, 0], "max": [1, 1, 0]},
            {"bufferView": 0, "byteOffset": 12, "componentType": 5126, "count": 4, "type": "VEC3"},
            {"componentType": 5126, "count": 4, "type": "VEC3", "min": [0, 0, 0], "max": [0, 0, 0.25],
             "sparse": {"count": 1, "indices": {"bufferView": 1, "componentType": 5123},
                        "values": {"bufferView": 2}}},
            {"bufferView": 3, "componentType": 5123, "count": 4, "type": "SCALAR"}],
        "meshes": [{"name": "quad", "extras": {"targetNames": ["bulge"]},
                    "primitives": [{"attributes": {"POSITION": 0, "NORMAL": 1}, "indices": 3, "mode": 5,
                                    "targets": [{"POSITION": 2}]}]}],
    }
    data = json.dumps(doc).encode()
    data += b" " * (-len(data) % 4)
    glb = (b"glTF" + struct.pack("<II", 2, 12 + 8 + len(data) + 8 + len(blob))
           + struct.pack("<II", len(data), 0x4E4F534A) + data + struct.pack("<II", len(blob), 0x004E4942) + blob)
    path = tmp_path / "quad.glb"
    path.write_bytes(glb)
    model = load_gltf(path)
    prim = model.meshes[0].primitives[0]
    assert np.allclose(prim.positions, positions) and np.allclose(prim.normals, normals)
    assert len(prim.indices) == 6, "a four-vertex strip is two triangles"
    assert np.allclose(prim.target_positions[0][3], [0, 0, 0.25]) and not prim.target_positions[0][:3].any()
    assert model.meshes[0].target_names == ("bulge",)


def test_text_gltf_with_embedded_and_external_buffers(tmp_path):
    src = tmp_path / "tri.glb"
    _writer_with_triangle().save(src)
    gltf = pygltflib.GLTF2().load(str(src))
    gltf.convert_buffers(pygltflib.BufferFormat.DATAURI)
    embedded = tmp_path / "embedded.gltf"
    gltf.save_json(str(embedded))
    assert load_gltf(embedded).meshes[0].target_names == ("up",)
    # the same data in a .bin file next to it
    doc = json.loads(embedded.read_text())
    import base64
    data = base64.b64decode(doc["buffers"][0]["uri"].split(",", 1)[1])
    (tmp_path / "tri.bin").write_bytes(data)
    doc["buffers"][0]["uri"] = "tri.bin"
    external = tmp_path / "external.gltf"
    external.write_text(json.dumps(doc))
    model = load_gltf(external)
    assert np.allclose(model.meshes[0].primitives[0].positions[1], [1, 0, 0])
    (tmp_path / "tri.bin").unlink()
    _fails(external, "tri.bin")


def test_committed_models_are_what_the_generator_writes(tmp_path):
    """tools/make_actors.py is the source of the .glb files: they must not drift.
    Compared with a tolerance: libm and SIMD differ in the last bits between machines."""
    import importlib.util
    from pathlib import Path
    root = Path(__file__).resolve().parents[2]
    spec = importlib.util.spec_from_file_location("make_actors", root / "tools" / "make_actors.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    for key, name, level in [(k, n, lv) for k in ("giggio", "valquiria")
                             for n, lv in ((f"{k}.glb", 1.0), (f"{k}.far.glb", module.FAR_DETAIL))]:
        fresh_path = tmp_path / name
        module.build(key, level).save(fresh_path)
        fresh, committed = load_gltf(fresh_path), load_gltf(root / "actors" / key / name)
        stale = f"actors/{key}/{name} is stale: run tools/make_actors.py"
        assert fresh.node_names == committed.node_names, stale
        assert [m.target_names for m in fresh.meshes] == [m.target_names for m in committed.meshes], stale
        for a, b in zip(fresh.meshes, committed.meshes):
            assert len(a.primitives) == len(b.primitives), stale
            for pa, pb in zip(a.primitives, b.primitives):
                assert pa.positions.shape == pb.positions.shape, stale
                assert np.allclose(pa.positions, pb.positions, atol=1e-5), stale
                assert np.allclose(pa.colors, pb.colors, atol=1e-4), stale
                assert np.array_equal(pa.indices, pb.indices), stale
                assert np.allclose(pa.target_positions, pb.target_positions, atol=1e-5), stale
        assert [x.name for x in fresh.animations] == [x.name for x in committed.animations], stale
        for a, b in zip(fresh.animations, committed.animations):
            for ca, cb in zip(a.channels, b.channels):
                assert np.allclose(ca.values, cb.values, atol=1e-5), stale
