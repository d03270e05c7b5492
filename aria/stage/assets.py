"""An actor's drawable geometry: its glTF model flattened into vertex arrays,
with the bookkeeping that maps a rig pose onto it.

Every vertex carries up to four palette entries and weights: a rigid part
(the usual cartoon singer: a mesh per node) uses its node's entry with weight
1, a skinned mesh uses joint entries (joint world × inverse bind). Each frame
:meth:`ActorAsset.vertices` blends the morph targets and moves every vertex
to stage space with numpy, and the renderer writes the result in one buffer
upload. On llvmpipe, whose vertex stage runs on one thread, that beats
indexing matrix palettes in the vertex shader (measured: 2.7 ms less GL work
per frame for the two singers, for about 0.5 ms of numpy)."""

from __future__ import annotations

import functools
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from aria.expressions.rig import Rig, RigPose
from aria.stage.gltf import GltfError, GltfModel, load_gltf

@dataclass(frozen=True)
class MorphBlock:
    """One morphing primitive: vertices [start, start + n) of the actor's buffer."""

    node: str
    start: int
    base_positions: np.ndarray     # (n, 3) float32
    base_normals: np.ndarray       # (n, 3)
    target_names: tuple[str, ...]
    target_positions: np.ndarray   # (targets, n·3) float32, flattened for one matrix product
    target_normals: np.ndarray     # (targets, n·3)


@dataclass(frozen=True)
class MaterialBatch:
    """Triangles of one textured (or toon) material; not in ActorAsset.indices."""

    material: int                  # index into the model's materials
    double_sided: bool
    indices: np.ndarray            # (t·3,) uint32 into the actor's vertices


@dataclass(frozen=True)
class ActorAsset:
    """Immutable vertex data of one actor plus how to pose it."""

    name: str
    model: GltfModel
    positions: np.ndarray      # (v, 3) float32 (morphing vertices first)
    normals: np.ndarray        # (v, 3) float32
    colors: np.ndarray         # (v, 3) float32, linear RGB
    material: np.ndarray       # (v, 3) float32: gloss, emission, two-sided (0 or 1)
    joints: np.ndarray         # (v, 4) int32 palette entries
    weights: np.ndarray        # (v, 4) float32
    indices: np.ndarray        # (t·3,) uint32: one-sided triangles first, then two-sided
    one_sided: int             # how many indices draw with back faces culled
    morphs: tuple[MorphBlock, ...]
    morph_vertices: int        # the morphing block's size
    rig_index: np.ndarray      # per model node: its rig node index, or −1
    static_local: np.ndarray   # (nodes, 4, 4) model local matrices
    parents: np.ndarray        # per model node
    skin_entries: tuple[tuple[int, int, np.ndarray], ...]   # (palette entry, model node, inverse bind)
    palette_size: int
    runs: tuple[tuple[int, int, int], ...] = ()   # (start, end, palette entry); entry −1: skinned vertices
    uvs: np.ndarray | None = None  # (v, 2) float32 TEXCOORD_0 (zeros where a part has none)
    batches: tuple[MaterialBatch, ...] = ()   # textured or toon triangles, drawn by aria.stage.toon

    def vertices(self, pose: RigPose, palette: np.ndarray) -> np.ndarray:
        """(v, 6) float32 stage-space positions and normals for the pose."""
        out = np.empty((len(self.positions), 6), np.float32)
        morph_p = morph_n = None
        if self.morphs:
            parts = [self.morphed(pose, block) for block in self.morphs]
            morph_p = np.concatenate([p for p, _ in parts]).astype(np.float32)
            morph_n = np.concatenate([n for _, n in parts]).astype(np.float32)
        m = palette.astype(np.float32)
        rot = m[:, :3, :3]
        # normals go through the inverse-transpose; as row vectors that is n @ inverse(R)
        inv = np.linalg.inv(rot)
        for start, end, entry in self.runs:
            if start < self.morph_vertices:
                p, n = morph_p[start:end], morph_n[start:end]
            else:
                p, n = self.positions[start:end], self.normals[start:end]
            if entry >= 0:
                out[start:end, :3] = p @ rot[entry].T + m[entry, :3, 3]
                out[start:end, 3:] = n @ inv[entry]
            else:
                w = self.weights[start:end]
                j = self.joints[start:end]
                blend = np.einsum("vk,vkij->vij", w, m[j])
                nblend = np.einsum("vk,vkij->vij", w, inv[j])
                out[start:end, :3] = np.einsum("vij,vj->vi", blend[:, :3, :3], p) + blend[:, :3, 3]
                out[start:end, 3:] = np.einsum("vi,vij->vj", n, nblend)
        return out

    def palette(self, pose: RigPose, placement: np.ndarray) -> np.ndarray:
        """(palette_size, 4, 4) stage-space matrices for this pose."""
        world_rig = pose.world
        n = len(self.parents)
        world = np.empty((n, 4, 4))
        for i in self.model.order:
            r = self.rig_index[i]
            if r >= 0:
                world[i] = world_rig[r]
            else:
                p = self.parents[i]
                world[i] = self.static_local[i] if p < 0 else world[p] @ self.static_local[i]
        out = np.empty((self.palette_size, 4, 4))
        out[:n] = placement @ world
        for entry, node, ibm in self.skin_entries:
            out[entry] = out[node] @ ibm
        return out

    def morphed(self, pose: RigPose, block: MorphBlock) -> tuple[np.ndarray, np.ndarray]:
        """Positions and normals of one morph block for the pose (CPU blending:
        on llvmpipe a (targets × n·3) product beats morphing in the shader)."""
        positions, normals = block.base_positions, block.base_normals
        if block.target_names:
            w = np.array([_weight(pose, block.node, t) for t in block.target_names], dtype=np.float32)
            if np.any(w):
                n = len(positions)
                positions = positions + (w @ block.target_positions).reshape(n, 3)
                normals = normals + (w @ block.target_normals).reshape(n, 3)
        disp = pose.displacements.get(block.node)
        if disp is not None:
            k = min(len(disp), len(positions))
            positions = positions.copy()
            positions[:k] += disp[:k]
        return positions, normals


def _weight(pose: RigPose, node: str, target: str) -> float:
    try:
        return float(pose.morph_weights[pose.morph_targets.index((node, target))])
    except ValueError:
        return 0.0


def _check_targets(model: GltfModel, rig: Rig) -> None:
    """Micro-expressions that name a morph target must find it on that node's mesh."""
    targets = model.morph_target_names()
    for node, target in rig.morph_targets:
        if target not in targets.get(node, ()):
            raise GltfError(model.path, f"the rig drives morph target {target!r} of node {node!r}, "
                                        f"which the model lacks")


def build_asset(name: str, model: GltfModel, rig: Rig) -> ActorAsset:
    """Flatten ``model`` for drawing with ``rig``; rig nodes are matched by name."""
    rig_index = np.array([rig.node_names.index(n.name) if n.name in rig.node_names else -1 for n in model.nodes])
    _check_targets(model, rig)
    displaced = {m.object for m in rig.micro if m.morph}
    parents = np.array([n.parent for n in model.nodes])
    static_local = np.array([n.matrix for n in model.nodes]) if model.nodes else np.zeros((0, 4, 4))
    n_nodes = len(model.nodes)

    skin_entries: list[tuple[int, int, np.ndarray]] = []
    skin_base: dict[int, int] = {}
    for k, skin in enumerate(model.skins):
        skin_base[k] = n_nodes + len(skin_entries)
        for j, node in enumerate(skin.joints):
            skin_entries.append((n_nodes + len(skin_entries), node, skin.inverse_bind[j]))
    palette_size = n_nodes + len(skin_entries)

    morph_parts, rigid_parts = [], []
    for i, node in enumerate(model.nodes):
        if node.mesh is None:
            continue
        mesh = model.meshes[node.mesh]
        for prim in mesh.primitives:
            morphs = bool(mesh.target_names and np.any(prim.target_positions)) or node.name in displaced
            (morph_parts if morphs else rigid_parts).append((i, node, mesh, prim, morphs))

    arrays: dict[str, list[np.ndarray]] = {k: [] for k in ("p", "n", "c", "m", "j", "w", "i", "i2", "uv")}
    batched: dict[tuple[int, bool], list[np.ndarray]] = {}
    blocks: list[MorphBlock] = []
    runs: list[tuple[int, int, int]] = []
    morph_end = sum(len(prim.positions) for _, _, _, prim, _ in morph_parts)
    count = 0
    for i, node, mesh, prim, morphs in morph_parts + rigid_parts:
        n = len(prim.positions)
        if prim.joints is not None and node.skin is not None:
            joints = (prim.joints + skin_base[node.skin]).astype(np.int32)
            weights = prim.weights / np.maximum(prim.weights.sum(axis=1, keepdims=True), 1e-9)
        else:
            joints = np.zeros((n, 4), np.int32)
            joints[:, 0] = i
            weights = np.zeros((n, 4), np.float32)
            weights[:, 0] = 1.0
        if morphs:
            k = len(mesh.target_names)
            blocks.append(MorphBlock(node.name, count, prim.positions, prim.normals, mesh.target_names,
                                     prim.target_positions.reshape(k, n * 3), prim.target_normals.reshape(k, n * 3)))
        arrays["p"].append(prim.positions)
        arrays["n"].append(prim.normals)
        arrays["c"].append(prim.colors)
        arrays["m"].append(np.tile(np.array([[prim.gloss, 0.0, float(prim.double_sided)]], np.float32), (n, 1)))
        arrays["j"].append(joints)
        arrays["w"].append(weights.astype(np.float32))
        arrays["uv"].append(prim.uvs if prim.uvs is not None else np.zeros((n, 2), np.float32))
        if prim.material is not None and prim.material < len(model.materials) and model.materials[prim.material].textured:
            batched.setdefault((prim.material, prim.double_sided), []).append(prim.indices + count)
        else:
            arrays["i2" if prim.double_sided else "i"].append(prim.indices + count)
        entry = -1 if prim.joints is not None and node.skin is not None else i
        if (runs and runs[-1][2] == entry >= 0 and runs[-1][1] == count and not morphs
                and runs[-1][0] >= morph_end):
            runs[-1] = (runs[-1][0], count + n, entry)        # one matrix product per node, not per part
        else:
            runs.append((count, count + n, entry))
        count += n
    if count == 0:
        raise GltfError(model.path, "the model has no meshes to draw")
    morph_vertices = sum(len(b.base_positions) for b in blocks)
    cat = {k: np.concatenate(v) if v else np.zeros(0, np.uint32) for k, v in arrays.items()}
    one_sided = len(cat["i"])
    indices = np.concatenate([cat["i"], cat["i2"]]).astype(np.uint32)
    batches = tuple(MaterialBatch(material, sided, np.concatenate(parts).astype(np.uint32))
                    for (material, sided), parts in batched.items())
    return ActorAsset(name, model, cat["p"].astype(np.float32), cat["n"].astype(np.float32),
                      cat["c"].astype(np.float32), cat["m"], cat["j"], cat["w"], indices, one_sided,
                      tuple(blocks), morph_vertices, rig_index, static_local, parents, tuple(skin_entries),
                      palette_size, tuple(runs), cat["uv"].astype(np.float32), batches)


@functools.lru_cache(maxsize=16)
def _cached_model(path: str, mtime: float) -> GltfModel:
    return load_gltf(path)


def load_model(path: str | Path) -> GltfModel:
    """:func:`load_gltf`, cached while the file is unchanged (the show loads
    the clips and the stage the meshes from the same file)."""
    p = Path(path)
    try:
        mtime = p.stat().st_mtime
    except OSError as exc:
        raise GltfError(p, f"cannot read: {exc.strerror}") from None
    return _cached_model(str(p.resolve()), mtime)
