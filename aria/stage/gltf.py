"""glTF 2.0 reading and writing: pygltflib for the JSON and the container, a
small numpy accessor reader for the data (pygltflib does not decode
accessors), and a writer for the generator that builds the shipped actors.

What the stage needs is loaded into plain immutable arrays: the node tree,
meshes (triangles, with vertex colours baked from the material), morph
targets with their names (``mesh.extras.targetNames``, the convention every
exporter uses), skins and animations. A file we cannot use is rejected with
one line naming it (:class:`GltfError`)."""

from __future__ import annotations

import base64
import json
import os
import struct
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pygltflib

from aria.errors import FileError
from aria.stage.gltf_materials import Material, images, materials

_COMPONENTS = {5120: np.int8, 5121: np.uint8, 5122: np.int16, 5123: np.uint16, 5125: np.uint32, 5126: np.float32}
_SIZES = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT2": 4, "MAT3": 9, "MAT4": 16}
# Normalised integer accessors map to [0, 1] or [-1, 1] (glTF 2.0 §3.11).
_NORMALISE = {np.int8: 127.0, np.uint8: 255.0, np.int16: 32767.0, np.uint16: 65535.0}
# Extensions that change how geometry must be decoded: without them we would
# draw garbage, so they are refused rather than ignored.
_SUPPORTED_REQUIRED: frozenset[str] = frozenset()


class GltfError(FileError):
    """A glTF file that cannot be used, reported as ``path:0: what is wrong``."""

    def __init__(self, path: str | Path, message: str):
        super().__init__(FileError.single(path, 0, message).problems)


@dataclass(frozen=True)
class GltfNode:
    name: str
    parent: int                      # -1 for a root
    translation: tuple[float, float, float]
    rotation: tuple[float, float, float, float]   # x, y, z, w
    scale: tuple[float, float, float]
    matrix: np.ndarray               # (4, 4) local matrix (T·R·S, or the file's matrix)
    mesh: int | None
    skin: int | None


@dataclass(frozen=True)
class Primitive:
    positions: np.ndarray            # (n, 3) float32
    normals: np.ndarray              # (n, 3) float32
    colors: np.ndarray               # (n, 3) float32, material colour × COLOR_0, sRGB
    gloss: float                     # 1 − roughness: how shiny the material is
    indices: np.ndarray              # (m,) uint32, triangles
    target_positions: np.ndarray     # (targets, n, 3) float32 deltas
    target_normals: np.ndarray       # (targets, n, 3) float32 deltas
    joints: np.ndarray | None = None   # (n, 4) int, skin joint numbers
    weights: np.ndarray | None = None  # (n, 4) float32
    double_sided: bool = False         # the material's doubleSided: draw back faces too
    uvs: np.ndarray | None = None      # (n, 2) float32 TEXCOORD_0
    material: int | None = None        # index into GltfModel.materials


@dataclass(frozen=True)
class GltfMesh:
    name: str
    primitives: tuple[Primitive, ...]
    target_names: tuple[str, ...]
    default_weights: tuple[float, ...]


@dataclass(frozen=True)
class GltfSkin:
    name: str
    joints: tuple[int, ...]          # node indices
    inverse_bind: np.ndarray         # (joints, 4, 4)


@dataclass(frozen=True)
class AnimationChannel:
    node: int
    path: str                        # translation | rotation | scale | weights
    interpolation: str               # LINEAR | STEP | CUBICSPLINE
    times: np.ndarray                # (k,)
    values: np.ndarray               # (k, width) or (k, 3, width) for CUBICSPLINE (in-tangent, value, out-tangent)


@dataclass(frozen=True)
class GltfAnimation:
    name: str
    channels: tuple[AnimationChannel, ...]
    extras: dict[str, Any]


@dataclass(frozen=True)
class GltfModel:
    path: Path
    nodes: tuple[GltfNode, ...]
    meshes: tuple[GltfMesh, ...]
    skins: tuple[GltfSkin, ...]
    animations: tuple[GltfAnimation, ...]
    order: tuple[int, ...] = ()      # node indices, parents before children
    materials: tuple[Material, ...] = ()
    images: tuple[np.ndarray, ...] = ()   # (h, w, 4) uint8 RGBA, as stored (sRGB colour, linear normals)

    @property
    def node_names(self) -> tuple[str, ...]:
        return tuple(n.name for n in self.nodes)

    def node_index(self, name: str) -> int:
        return self.node_names.index(name)

    def morph_target_names(self) -> dict[str, tuple[str, ...]]:
        """Node name → its mesh's morph target names, for nodes that have any."""
        return {n.name: self.meshes[n.mesh].target_names for n in self.nodes
                if n.mesh is not None and self.meshes[n.mesh].target_names}


def _trs_matrix(t: tuple[float, ...], r: tuple[float, ...], s: tuple[float, ...]) -> np.ndarray:
    x, y, z, w = r
    n = (x * x + y * y + z * z + w * w) ** 0.5 or 1.0
    x, y, z, w = x / n, y / n, z / n, w / n
    rot = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                    [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                    [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
    m = np.eye(4)
    m[:3, :3] = rot * np.asarray(s)[None, :]
    m[:3, 3] = t
    return m


class _Reader:
    """Decodes accessors of one loaded file into numpy arrays."""

    def __init__(self, path: Path, gltf: pygltflib.GLTF2):
        self.path = path
        self.gltf = gltf
        self._buffers: dict[int, bytes] = {}

    def fail(self, message: str) -> GltfError:
        return GltfError(self.path, message)

    def buffer(self, index: int) -> bytes:
        if index in self._buffers:
            return self._buffers[index]
        try:
            buf = self.gltf.buffers[index]
        except IndexError:
            raise self.fail(f"buffer {index} does not exist") from None
        if buf.uri is None:
            data = self.gltf.binary_blob()
            if data is None:
                raise self.fail(f"buffer {index} has no data (missing BIN chunk)")
        elif buf.uri.startswith("data:"):
            try:
                data = base64.b64decode(buf.uri.split(",", 1)[1])
            except (IndexError, ValueError):
                raise self.fail(f"buffer {index}: malformed data URI") from None
        else:
            try:
                data = (self.path.parent / buf.uri).read_bytes()
            except OSError as exc:
                raise self.fail(f"buffer {index}: cannot read {buf.uri!r}: {exc.strerror}") from None
        if len(data) < buf.byteLength:
            raise self.fail(f"buffer {index} is {len(data)} bytes, the file says {buf.byteLength}")
        self._buffers[index] = data
        return data

    def accessor(self, index: int) -> np.ndarray:
        """The accessor as an array of shape (count,) or (count, components)."""
        try:
            acc = self.gltf.accessors[index]
        except (IndexError, TypeError):
            raise self.fail(f"accessor {index} does not exist") from None
        dtype = _COMPONENTS.get(acc.componentType)
        width = _SIZES.get(acc.type)
        if dtype is None or width is None:
            raise self.fail(f"accessor {index}: unsupported component type {acc.componentType} / {acc.type}")
        count = acc.count
        if acc.bufferView is None:
            out = np.zeros((count, width), dtype=dtype)
        else:
            out = self._view(index, acc.bufferView, acc.byteOffset or 0, dtype, width, count)
        if acc.sparse is not None and acc.sparse.count:
            out = out.copy()
            sp = acc.sparse
            idx_dtype = _COMPONENTS.get(sp.indices.componentType)
            if idx_dtype is None:
                raise self.fail(f"accessor {index}: bad sparse index type")
            idx = self._view(index, sp.indices.bufferView, sp.indices.byteOffset or 0, idx_dtype, 1,
                             sp.count).reshape(-1)
            vals = self._view(index, sp.values.bufferView, sp.values.byteOffset or 0, dtype, width, sp.count)
            if idx.size and int(idx.max()) >= count:
                raise self.fail(f"accessor {index}: sparse index out of range")
            out[idx.astype(np.int64)] = vals
        if acc.normalized and dtype in _NORMALISE:
            out = np.maximum(out.astype(np.float32) / _NORMALISE[dtype], -1.0)
        return out.reshape(count) if width == 1 else out

    def _view(self, acc_index: int, view_index: int, offset: int, dtype: type, width: int,
              count: int) -> np.ndarray:
        try:
            view = self.gltf.bufferViews[view_index]
        except (IndexError, TypeError):
            raise self.fail(f"accessor {acc_index}: buffer view {view_index} does not exist") from None
        data = self.buffer(view.buffer)
        item = np.dtype(dtype).itemsize
        stride = view.byteStride or item * width
        start = (view.byteOffset or 0) + offset
        need = stride * (count - 1) + item * width if count else 0
        if start + need > (view.byteOffset or 0) + view.byteLength or start + need > len(data):
            raise self.fail(f"accessor {acc_index} reads past the end of buffer view {view_index}")
        if count == 0:
            return np.zeros((0, width), dtype=dtype)
        raw = np.frombuffer(data, dtype=np.uint8, count=need, offset=start)
        if stride == item * width:
            return raw.view(dtype).reshape(count, width).copy()
        # Interleaved data: gather rows through a strided view.
        padded = np.frombuffer(data, dtype=np.uint8, count=min(len(data) - start, stride * count), offset=start)
        rows = np.lib.stride_tricks.as_strided(padded, shape=(count, item * width), strides=(stride, 1))
        return rows.copy().view(dtype).reshape(count, width)


def _triangles(reader: _Reader, mode: int | None, indices: np.ndarray, where: str) -> np.ndarray:
    mode = 4 if mode is None else mode
    if mode == 4:
        if len(indices) % 3:
            raise reader.fail(f"{where}: {len(indices)} indices is not a whole number of triangles")
        return indices
    if mode == 5:   # strip: alternate winding to keep faces consistent
        tri = [(indices[i], indices[i + 1], indices[i + 2]) if i % 2 == 0 else
               (indices[i + 1], indices[i], indices[i + 2]) for i in range(len(indices) - 2)]
        return np.array(tri, dtype=np.uint32).reshape(-1)
    if mode == 6:   # fan
        tri = [(indices[0], indices[i], indices[i + 1]) for i in range(1, len(indices) - 1)]
        return np.array(tri, dtype=np.uint32).reshape(-1)
    raise reader.fail(f"{where}: unsupported primitive mode {mode} (only triangles are drawn)")


def _smooth_normals(positions: np.ndarray, indices: np.ndarray) -> np.ndarray:
    tri = indices.reshape(-1, 3)
    p = positions.astype(np.float64)
    face = np.cross(p[tri[:, 1]] - p[tri[:, 0]], p[tri[:, 2]] - p[tri[:, 0]])
    normals = np.zeros_like(p)
    for k in range(3):
        np.add.at(normals, tri[:, k], face)
    length = np.linalg.norm(normals, axis=1, keepdims=True)
    return (normals / np.where(length > 0, length, 1.0)).astype(np.float32)


def _primitive(reader: _Reader, prim: Any, where: str, target_count: int) -> Primitive:
    attrs = prim.attributes
    if attrs.POSITION is None:
        raise reader.fail(f"{where}: no POSITION attribute")
    positions = reader.accessor(attrs.POSITION).astype(np.float32).reshape(-1, 3)
    n = len(positions)
    if prim.indices is not None:
        indices = reader.accessor(prim.indices).astype(np.uint32).reshape(-1)
    else:
        indices = np.arange(n, dtype=np.uint32)
    indices = _triangles(reader, prim.mode, indices, where)
    if indices.size and int(indices.max()) >= n:
        raise reader.fail(f"{where}: index {int(indices.max())} beyond its {n} vertices")
    normals = (reader.accessor(attrs.NORMAL).astype(np.float32).reshape(-1, 3) if attrs.NORMAL is not None
               else _smooth_normals(positions, indices))
    color = np.array([1.0, 1.0, 1.0], dtype=np.float32)
    gloss = 0.2
    double_sided = False
    if prim.material is not None:
        try:
            material = reader.gltf.materials[prim.material]
        except IndexError:
            raise reader.fail(f"{where}: material {prim.material} does not exist") from None
        double_sided = bool(material.doubleSided)
        pbr = material.pbrMetallicRoughness
        if pbr is not None:
            if pbr.baseColorFactor is not None:
                color = np.asarray(pbr.baseColorFactor[:3], dtype=np.float32)
            if pbr.roughnessFactor is not None:
                gloss = 1.0 - float(pbr.roughnessFactor)
    # glTF colours are linear; the shader works in linear light.
    colors = np.broadcast_to(color, (n, 3)).astype(np.float32)
    if attrs.COLOR_0 is not None:
        vc = reader.accessor(attrs.COLOR_0).astype(np.float32).reshape(n, -1)[:, :3]
        colors = colors * vc
    targets = prim.targets or []
    if len(targets) != target_count:
        raise reader.fail(f"{where}: {len(targets)} morph targets, but the mesh names {target_count}")
    tpos = np.zeros((len(targets), n, 3), dtype=np.float32)
    tnrm = np.zeros((len(targets), n, 3), dtype=np.float32)
    for k, target in enumerate(targets):
        get = target.get if isinstance(target, dict) else lambda key, t=target: getattr(t, key, None)
        if get("POSITION") is not None:
            tpos[k] = reader.accessor(get("POSITION")).reshape(n, 3)
        if get("NORMAL") is not None:
            tnrm[k] = reader.accessor(get("NORMAL")).reshape(n, 3)
    joints = weights = None
    if attrs.JOINTS_0 is not None:
        joints = reader.accessor(attrs.JOINTS_0).astype(np.int64).reshape(n, 4)
        if attrs.WEIGHTS_0 is None:
            raise reader.fail(f"{where}: JOINTS_0 without WEIGHTS_0")
        weights = reader.accessor(attrs.WEIGHTS_0).astype(np.float32).reshape(n, 4)
    uvs = (reader.accessor(attrs.TEXCOORD_0).astype(np.float32).reshape(n, 2) if attrs.TEXCOORD_0 is not None
           else None)
    return Primitive(positions, normals, colors, gloss, indices, tpos, tnrm, joints, weights, double_sided, uvs,
                     prim.material)


def load_gltf(path: str | Path) -> GltfModel:
    """Read a ``.glb`` or ``.gltf`` file; :class:`GltfError` names the file on any problem."""
    path = Path(path)
    try:
        head = path.read_bytes()[:12]
    except OSError as exc:
        raise GltfError(path, f"cannot read: {exc.strerror}") from None
    is_binary = head[:4] == b"glTF"
    if path.suffix.lower() == ".glb" and not is_binary:
        raise GltfError(path, "not a glTF binary file (no 'glTF' header)")
    if is_binary:
        version, length = struct.unpack("<II", head[4:12]) if len(head) == 12 else (0, 0)
        if version != 2:
            raise GltfError(path, f"glTF version {version} is not supported (only 2.0)")
        if length != path.stat().st_size:
            raise GltfError(path, f"truncated glTF binary: header says {length} bytes, file has "
                                  f"{path.stat().st_size}")
    try:
        # by content, not suffix: a .vrm is a glTF binary too
        gltf = pygltflib.GLTF2.load_binary(str(path)) if is_binary else pygltflib.GLTF2.load_json(str(path))
    except Exception as exc:   # pygltflib raises whatever its parsers raise
        raise GltfError(path, f"not a readable glTF file ({type(exc).__name__}: {exc})".splitlines()[0]) from None
    if gltf is None:
        raise GltfError(path, "not a readable glTF file")
    version = (gltf.asset.version if gltf.asset else "") or ""
    if not version.startswith("2."):
        raise GltfError(path, f"glTF version {version or '?'} is not supported (only 2.0)")
    for ext in gltf.extensionsRequired or []:
        if ext not in _SUPPORTED_REQUIRED:
            raise GltfError(path, f"requires unsupported extension {ext}")
    reader = _Reader(path, gltf)
    try:
        return _model(path, gltf, reader)
    except GltfError:
        raise
    except (TypeError, KeyError, IndexError, ValueError, AttributeError, OverflowError) as exc:
        # a field of the wrong kind (a null index, a string count): the file is malformed, not the loader
        raise GltfError(path, f"malformed glTF ({type(exc).__name__}: {exc})".splitlines()[0]) from None


def _model(path: Path, gltf: pygltflib.GLTF2, reader: _Reader) -> GltfModel:
    parents, order = _tree(gltf, reader)
    nodes = _nodes(gltf, reader, parents)
    meshes = tuple(_mesh(reader, mesh, m) for m, mesh in enumerate(gltf.meshes))
    skins = tuple(_skin(reader, skin, k, len(nodes)) for k, skin in enumerate(gltf.skins))
    animations = tuple(_animation(reader, anim, a, len(nodes)) for a, anim in enumerate(gltf.animations))
    return GltfModel(path, nodes, meshes, skins, animations, order, materials(gltf), images(reader))


def _tree(gltf: pygltflib.GLTF2, reader: _Reader) -> tuple[list[int], tuple[int, ...]]:
    """Each node's parent (−1 for a root) and the nodes ordered parents first."""
    parents = [-1] * len(gltf.nodes)
    for i, node in enumerate(gltf.nodes):
        for child in node.children or []:
            if not 0 <= child < len(gltf.nodes) or parents[child] != -1 or child == i:
                raise reader.fail(f"node {i}: bad child {child} (nodes must form a tree)")
            parents[child] = i
    depth = [0] * len(gltf.nodes)
    for i in range(len(gltf.nodes)):
        j, steps = i, 0
        while parents[j] != -1:
            j, steps = parents[j], steps + 1
            if steps > len(gltf.nodes):
                raise reader.fail(f"node {i} is its own ancestor (nodes must form a tree)")
        depth[i] = steps
    return parents, tuple(sorted(range(len(gltf.nodes)), key=lambda k: (depth[k], k)))


_IDENTITY = [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]


def _nodes(gltf: pygltflib.GLTF2, reader: _Reader, parents: list[int]) -> tuple[GltfNode, ...]:
    names: list[str] = []
    for i, node in enumerate(gltf.nodes):
        name = node.name or f"node_{i}"
        if name in names:
            raise reader.fail(f"node name {name!r} is used twice (actors address nodes by name)")
        names.append(name)
    nodes = []
    for i, node in enumerate(gltf.nodes):
        name = names[i]
        t = tuple(float(v) for v in (node.translation or (0.0, 0.0, 0.0)))
        r = tuple(float(v) for v in (node.rotation or (0.0, 0.0, 0.0, 1.0)))
        s = tuple(float(v) for v in (node.scale or (1.0, 1.0, 1.0)))
        if node.matrix is not None and list(node.matrix) != _IDENTITY:
            matrix = np.asarray(node.matrix, dtype=float).reshape(4, 4).T   # column-major in the file
        else:
            matrix = _trs_matrix(t, r, s)
        if node.mesh is not None and not 0 <= node.mesh < len(gltf.meshes):
            raise reader.fail(f"node {name!r}: mesh {node.mesh} does not exist")
        if node.skin is not None and not 0 <= node.skin < len(gltf.skins):
            raise reader.fail(f"node {name!r}: skin {node.skin} does not exist")
        nodes.append(GltfNode(name, parents[i], t, r, s, matrix, node.mesh, node.skin))
    return tuple(nodes)


def _mesh(reader: _Reader, mesh: Any, m: int) -> GltfMesh:
    extras = mesh.extras if isinstance(mesh.extras, dict) else {}
    count = max((len(p.targets or []) for p in mesh.primitives), default=0)
    target_names = tuple(str(x) for x in extras.get("targetNames", ()))
    if not target_names:
        target_names = tuple(f"target_{k}" for k in range(count))
    if len(target_names) != count:
        raise reader.fail(f"mesh {mesh.name or m!r}: {len(target_names)} target names for {count} targets")
    prims = tuple(_primitive(reader, p, f"mesh {mesh.name or m!r} primitive {k}", count)
                  for k, p in enumerate(mesh.primitives))
    weights = tuple(float(w) for w in (mesh.weights or [0.0] * count))
    return GltfMesh(mesh.name or f"mesh_{m}", prims, target_names, weights)


def _skin(reader: _Reader, skin: Any, k: int, node_count: int) -> GltfSkin:
    joints = tuple(skin.joints)
    if any(not 0 <= j < node_count for j in joints):
        raise reader.fail(f"skin {k}: joint beyond the {node_count} nodes")
    if skin.inverseBindMatrices is not None:
        ibm = reader.accessor(skin.inverseBindMatrices).astype(float).reshape(-1, 4, 4).transpose(0, 2, 1)
    else:
        ibm = np.broadcast_to(np.eye(4), (len(joints), 4, 4)).copy()
    if len(ibm) != len(joints):
        raise reader.fail(f"skin {k}: {len(ibm)} inverse bind matrices for {len(joints)} joints")
    return GltfSkin(skin.name or f"skin_{k}", joints, ibm)


def _animation(reader: _Reader, anim: Any, a: int, node_count: int) -> GltfAnimation:
    channels = []
    name = anim.name or f"animation_{a}"
    for c, ch in enumerate(anim.channels):
        where = f"animation {name!r} channel {c}"
        if ch.target is None or ch.target.node is None:
            continue   # a channel for an extension's target: nothing we can drive
        if not 0 <= ch.target.node < node_count:
            raise reader.fail(f"{where}: node {ch.target.node} does not exist")
        try:
            sampler = anim.samplers[ch.sampler]
        except (IndexError, TypeError):
            raise reader.fail(f"{where}: sampler {ch.sampler} does not exist") from None
        channels.append(_channel(reader, sampler, ch.target, where))
    extras = anim.extras if isinstance(anim.extras, dict) else {}
    return GltfAnimation(name, tuple(channels), dict(extras))


def _channel(reader: _Reader, sampler: Any, target: Any, where: str) -> AnimationChannel:
    times = reader.accessor(sampler.input).astype(float).reshape(-1)
    values = reader.accessor(sampler.output).astype(float)
    values = values.reshape(len(values), -1)
    interpolation = (sampler.interpolation or "LINEAR").upper()
    if interpolation not in ("LINEAR", "STEP", "CUBICSPLINE"):
        raise reader.fail(f"{where}: unknown interpolation {interpolation}")
    if len(times) == 0 or np.any(np.diff(times) <= 0):
        raise reader.fail(f"{where}: key times must increase")
    per_key = 3 if interpolation == "CUBICSPLINE" else 1
    if target.path == "weights":
        width = values.size // (len(times) * per_key)
        values = values.reshape(len(times) * per_key, width)
    elif target.path not in ("translation", "rotation", "scale"):
        raise reader.fail(f"{where}: unknown target path {target.path!r}")
    if len(values) != len(times) * per_key:
        raise reader.fail(f"{where}: {len(values)} values for {len(times)} key times")
    if per_key == 3:
        values = values.reshape(len(times), 3, -1)
    return AnimationChannel(target.node, target.path, interpolation, times, values)


# ---------------------------------------------------------------------------
# Writing (used by tools/make_actors.py and by tests that need odd files)


@dataclass
class MeshData:
    """One primitive to write: sRGB-free linear colours per vertex, optional targets."""

    positions: np.ndarray
    normals: np.ndarray
    indices: np.ndarray
    colors: np.ndarray | None = None
    targets: dict[str, tuple[np.ndarray, np.ndarray]] = field(default_factory=dict)   # name -> (dpos, dnormal)
    roughness: float = 0.8
    double_sided: bool = False
    joints: np.ndarray | None = None
    weights: np.ndarray | None = None


class GlbWriter:
    """Builds a glTF 2.0 binary from nodes, meshes, skins and animations."""

    def __init__(self) -> None:
        self._blob = bytearray()
        self._gltf = pygltflib.GLTF2(asset=pygltflib.Asset(version="2.0", generator="aria tools/make_actors.py"))
        self._gltf.scenes = [pygltflib.Scene(nodes=[])]
        self._gltf.scene = 0
        self._node_index: dict[str, int] = {}

    def _accessor(self, array: np.ndarray, kind: str, component: int, target: int | None = None,
                  bounds: bool = False) -> int:
        data = np.ascontiguousarray(array)
        while len(self._blob) % 4:
            self._blob.append(0)
        view = pygltflib.BufferView(buffer=0, byteOffset=len(self._blob), byteLength=data.nbytes, target=target)
        self._blob.extend(data.tobytes())
        self._gltf.bufferViews.append(view)
        flat = data.reshape(len(data), -1)
        acc = pygltflib.Accessor(bufferView=len(self._gltf.bufferViews) - 1, componentType=component,
                                 count=len(data), type=kind)
        if bounds:
            acc.min = [float(v) for v in flat.min(axis=0)]
            acc.max = [float(v) for v in flat.max(axis=0)]
        self._gltf.accessors.append(acc)
        return len(self._gltf.accessors) - 1

    def add_node(self, name: str, parent: str | None = None, translation=(0.0, 0.0, 0.0),
                 rotation=(0.0, 0.0, 0.0, 1.0), scale=(1.0, 1.0, 1.0)) -> int:
        if name in self._node_index:
            raise ValueError(f"node {name!r} added twice")
        node = pygltflib.Node(name=name, translation=[float(v) for v in translation],
                              rotation=[float(v) for v in rotation], scale=[float(v) for v in scale])
        self._gltf.nodes.append(node)
        index = len(self._gltf.nodes) - 1
        self._node_index[name] = index
        if parent is None:
            self._gltf.scenes[0].nodes.append(index)
        else:
            p = self._gltf.nodes[self._node_index[parent]]
            p.children = (p.children or []) + [index]
        return index

    def set_mesh(self, node: str, name: str, primitives: list[MeshData], target_names: tuple[str, ...] = ()) -> None:
        prims = []
        for part in primitives:
            attrs = pygltflib.Attributes(
                POSITION=self._accessor(part.positions.astype(np.float32), "VEC3", 5126, 34962, bounds=True),
                NORMAL=self._accessor(part.normals.astype(np.float32), "VEC3", 5126, 34962))
            if part.colors is not None:
                attrs.COLOR_0 = self._accessor(part.colors.astype(np.float32), "VEC3", 5126, 34962)
            if part.joints is not None:
                attrs.JOINTS_0 = self._accessor(part.joints.astype(np.uint16), "VEC4", 5123, 34962)
                attrs.WEIGHTS_0 = self._accessor(part.weights.astype(np.float32), "VEC4", 5126, 34962)
            targets = []
            for tname in target_names:
                dpos, dnrm = part.targets.get(tname, (np.zeros_like(part.positions),) * 2)
                targets.append({"POSITION": self._accessor(dpos.astype(np.float32), "VEC3", 5126, 34962,
                                                           bounds=True),
                                "NORMAL": self._accessor(dnrm.astype(np.float32), "VEC3", 5126, 34962)})
            material = pygltflib.Material(
                doubleSided=bool(part.double_sided),
                pbrMetallicRoughness=pygltflib.PbrMetallicRoughness(
                    baseColorFactor=[1.0, 1.0, 1.0, 1.0], metallicFactor=0.0, roughnessFactor=float(part.roughness)))
            self._gltf.materials.append(material)
            prims.append(pygltflib.Primitive(
                attributes=attrs, indices=self._accessor(part.indices.astype(np.uint32).reshape(-1), "SCALAR",
                                                         5125, 34963),
                material=len(self._gltf.materials) - 1, mode=4, targets=targets or None))
        mesh = pygltflib.Mesh(name=name, primitives=prims)
        if target_names:
            mesh.extras = {"targetNames": list(target_names)}
            mesh.weights = [0.0] * len(target_names)
        self._gltf.meshes.append(mesh)
        self._gltf.nodes[self._node_index[node]].mesh = len(self._gltf.meshes) - 1

    def add_skin(self, node: str, joints: list[str], inverse_bind: np.ndarray) -> None:
        ibm = np.asarray(inverse_bind, dtype=np.float32).transpose(0, 2, 1)   # column-major
        skin = pygltflib.Skin(joints=[self._node_index[j] for j in joints],
                              inverseBindMatrices=self._accessor(ibm.reshape(-1, 16), "MAT4", 5126))
        self._gltf.skins.append(skin)
        self._gltf.nodes[self._node_index[node]].skin = len(self._gltf.skins) - 1

    def add_animation(self, name: str, channels: list[tuple[str, str, str, np.ndarray, np.ndarray]],
                      extras: dict[str, Any] | None = None) -> None:
        """channels: (node, path, interpolation, times, values) each."""
        anim = pygltflib.Animation(name=name, channels=[], samplers=[], extras=extras or {})
        for node, path, interpolation, times, values in channels:
            inp = self._accessor(np.asarray(times, dtype=np.float32), "SCALAR", 5126, bounds=True)
            width = np.asarray(values).reshape(len(np.asarray(values)), -1).shape[1] if path != "weights" else 1
            kind = {1: "SCALAR", 3: "VEC3", 4: "VEC4"}[width]
            out = self._accessor(np.asarray(values, dtype=np.float32).reshape(-1, width), kind, 5126)
            anim.samplers.append(pygltflib.AnimationSampler(input=inp, output=out, interpolation=interpolation))
            anim.channels.append(pygltflib.AnimationChannel(
                sampler=len(anim.samplers) - 1,
                target=pygltflib.AnimationChannelTarget(node=self._node_index[node], path=path)))
        self._gltf.animations.append(anim)

    def to_bytes(self) -> bytes:
        self._gltf.buffers = [pygltflib.Buffer(byteLength=len(self._blob))]
        self._gltf.set_binary_blob(bytes(self._blob))
        return b"".join(self._gltf.save_to_bytes())

    def save(self, path: str | Path) -> None:
        write_bytes_atomically(path, self.to_bytes())


def write_bytes_atomically(path: str | Path, data: bytes) -> None:
    """Write atomically: a crash never leaves a half-written asset."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as out:
            out.write(data)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def gltf_json(path: str | Path) -> dict[str, Any]:
    """The JSON chunk of a ``.glb`` (for tests and tools that inspect files)."""
    data = Path(path).read_bytes()
    length = struct.unpack("<I", data[12:16])[0]
    return json.loads(data[20:20 + length])
