"""The rig (thesis 4.3.2, Appendix I ``MicroExpression``; SPEC §1): how a vector
of basic-library intensities becomes node transforms and morph weights.

A micro-expression is linear in its intensity w (angles × w, translation × w,
scale 1 + w·(s − 1), displacements × w) and contributions on one node add, so
the whole rig is one matrix product followed by building rotations. A
:class:`Limit` then clamps a node's summed angle or a morph target's summed
weight to the range its geometry was built for (an eye turns no further than
its socket shows, a mouth opens no less than closed), so extrapolated
intensities never tear the face."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from aria.expressions.library import ChannelSet
from aria.expressions.vrm import ExpressionLayer
from aria.expressions.transforms import (compose, quaternion_matrix, rotation_vector,
                                         rotation_x, rotation_y, rotation_z)


@dataclass(frozen=True)
class Node:
    """A scene node in its neutral pose; rotation is a glTF quaternion (x, y, z, w)."""

    name: str
    parent: str | None = None
    translation: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rotation: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 1.0)
    scale: tuple[float, float, float] = (1.0, 1.0, 1.0)


@dataclass(frozen=True)
class MicroExpression:
    """What one basic expression does to one node at intensity 1 (Appendix I).

    Unset fields do nothing. ``axis_rotation`` is (x, y, z, angle) about an
    arbitrary axis; ``morph`` holds vertex displacements, for the vertices in
    ``index`` or for all vertices when ``index`` is empty; ``morph_target`` names
    a morph target of the node's mesh, driven with weight ``target_weight`` × w.
    """

    expression: str
    object: str
    translation: tuple[float, float, float] | None = None
    rotation_x: float | None = None
    rotation_y: float | None = None
    rotation_z: float | None = None
    axis_rotation: tuple[float, float, float, float] | None = None
    scale: tuple[float, float, float] | None = None
    morph: tuple[tuple[float, float, float], ...] = ()
    index: tuple[int, ...] = ()
    morph_target: str | None = None
    target_weight: float = 1.0


@dataclass(frozen=True)
class Limit:
    """The range of one node angle (``field`` rotation_x/y/z) or, with
    ``target``, of the summed weight of the node's morph target."""

    object: str
    field: str
    low: float
    high: float
    target: str | None = None


LIMIT_FIELDS = ("rotation_x", "rotation_y", "rotation_z")


# Columns of the linear rig matrix, per node.
_RX, _RY, _RZ, _T, _S, _AX = 0, 1, 2, slice(3, 6), slice(6, 9), slice(9, 12)
_FIELDS = 12


@dataclass(frozen=True)
class RigPose:
    """Node transforms and morph state for one vector, or for a batch of them
    (leading axes of every array)."""

    nodes: tuple[str, ...]
    local: np.ndarray          # (..., nodes, 4, 4)
    world: np.ndarray          # (..., nodes, 4, 4), actor space
    morph_targets: tuple[tuple[str, str], ...]   # (node, target) per column
    morph_weights: np.ndarray  # (..., targets)
    displacements: dict[str, np.ndarray] = field(default_factory=dict)  # node -> (..., verts, 3)

    def node_index(self, name: str) -> int:
        return self.nodes.index(name)

    def target_weight(self, node: str, target: str) -> np.ndarray:
        return self.morph_weights[..., self.morph_targets.index((node, target))]


class Rig:
    """A compiled rig: the node tree plus the micro-expressions of every channel."""

    def __init__(self, channels: ChannelSet, nodes: tuple[Node, ...], micro: tuple[MicroExpression, ...],
                 limits: tuple[Limit, ...] = (), expression_layer: ExpressionLayer | None = None):
        self.channels = channels
        # a VRM avatar's expressions (aria.expressions.vrm): morph weights after the micro-expressions' own
        self.expression_layer = expression_layer
        self.nodes = _topological(nodes)
        self.node_names = tuple(n.name for n in self.nodes)
        index = {n: i for i, n in enumerate(self.node_names)}
        self.parents = np.array([index[n.parent] if n.parent else -1 for n in self.nodes], dtype=int)
        self.micro = tuple(micro)

        count = len(self.nodes)
        linear = np.zeros((len(channels), count, _FIELDS))
        targets: list[tuple[str, str]] = []
        target_matrix: list[np.ndarray] = []
        morphs: dict[str, list[tuple[int, np.ndarray, np.ndarray | None]]] = {}
        for m in self.micro:
            if m.expression not in channels:
                raise ValueError(f"micro-expression for unknown channel {m.expression!r}")
            if m.object not in index:
                raise ValueError(f"micro-expression {m.expression!r}: unknown node {m.object!r}")
            c, n = channels.index(m.expression), index[m.object]
            if m.rotation_x is not None:
                linear[c, n, _RX] += m.rotation_x
            if m.rotation_y is not None:
                linear[c, n, _RY] += m.rotation_y
            if m.rotation_z is not None:
                linear[c, n, _RZ] += m.rotation_z
            if m.translation is not None:
                linear[c, n, _T] += m.translation
            if m.scale is not None:
                linear[c, n, _S] += np.asarray(m.scale) - 1.0
            if m.axis_rotation is not None:
                axis = np.asarray(m.axis_rotation[:3], dtype=float)
                norm = np.linalg.norm(axis)
                if norm == 0:
                    raise ValueError(f"micro-expression {m.expression!r}: rotation axis is zero")
                linear[c, n, _AX] += axis / norm * m.axis_rotation[3]
            if m.morph_target is not None:
                key = (m.object, m.morph_target)
                if key not in targets:
                    targets.append(key)
                    target_matrix.append(np.zeros(len(channels)))
                target_matrix[targets.index(key)][c] += m.target_weight
            if m.morph:
                disp = np.asarray(m.morph, dtype=float).reshape(-1, 3)
                idx = np.asarray(m.index, dtype=int) if m.index else None
                if idx is not None and len(idx) != len(disp):
                    raise ValueError(f"micro-expression {m.expression!r}: {len(disp)} displacements "
                                     f"for {len(idx)} indices")
                morphs.setdefault(m.object, []).append((c, disp, idx))
        self._linear = linear.reshape(len(channels), count * _FIELDS)
        self.morph_targets = tuple(targets) + (expression_layer.morph_targets if expression_layer else ())
        self._targets = np.array(target_matrix).T if targets else np.zeros((len(channels), 0))
        self._morphs = morphs
        self.limits = tuple(limits)
        self._angle_limits, self._weight_limits = self._compile_limits(index)
        self._neutral_t = np.array([n.translation for n in self.nodes], dtype=float)
        self._neutral_r = quaternion_matrix(np.array([n.rotation for n in self.nodes], dtype=float))
        self._neutral_s = np.array([n.scale for n in self.nodes], dtype=float)

    def _compile_limits(self, index: dict[str, int]):
        """(node, column, low, high) for angles; (target column, low, high) for weights."""
        angles, weights = [], []
        for limit in self.limits:
            if limit.object not in index:
                raise ValueError(f"limit: unknown node {limit.object!r}")
            if limit.low > limit.high:
                raise ValueError(f"limit on {limit.object!r}: low {limit.low} above high {limit.high}")
            if limit.target is not None:
                if (limit.object, limit.target) not in self.morph_targets:
                    raise ValueError(f"limit: no micro-expression drives morph target {limit.target!r} "
                                     f"of {limit.object!r}")
                weights.append((self.morph_targets.index((limit.object, limit.target)), limit.low, limit.high))
            elif limit.field in LIMIT_FIELDS:
                angles.append((index[limit.object], LIMIT_FIELDS.index(limit.field), limit.low, limit.high))
            else:
                raise ValueError(f"limit on {limit.object!r}: unknown field {limit.field!r}")
        return tuple(angles), tuple(weights)

    def channels_moving(self, node: str) -> tuple[str, ...]:
        return tuple(sorted({m.expression for m in self.micro if m.object == node}))

    def pose(self, vector: np.ndarray, vertex_counts: dict[str, int] | None = None) -> RigPose:
        """Pose the rig for a basic-library vector of shape (channels,) or (..., channels).

        Rotations compose as neutral · Y · X · Z · axis (Y outermost, thesis 4.3.2.1).
        ``vertex_counts`` sizes the explicit displacement morphs per node."""
        v = np.asarray(vector, dtype=float)
        lead = v.shape[:-1]
        lin = (v @ self._linear).reshape(lead + (len(self.nodes), _FIELDS))
        for node, column, low, high in self._angle_limits:
            lin[..., node, column] = np.clip(lin[..., node, column], low, high)
        rot = (self._neutral_r @ rotation_y(lin[..., _RY]) @ rotation_x(lin[..., _RX])
               @ rotation_z(lin[..., _RZ]) @ rotation_vector(lin[..., _AX]))
        local = compose(self._neutral_t + lin[..., _T], rot, self._neutral_s * (1.0 + lin[..., _S]))
        world = np.empty_like(local)
        for i, parent in enumerate(self.parents):   # parents precede children
            world[..., i, :, :] = local[..., i, :, :] if parent < 0 else world[..., parent, :, :] @ local[..., i, :, :]
        displacements = {}
        for node, parts in self._morphs.items():
            size = (vertex_counts or {}).get(node)
            if size is None:
                size = max(int(idx.max()) + 1 if idx is not None else len(d) for _, d, idx in parts)
            acc = np.zeros(lead + (size, 3))
            for c, disp, idx in parts:
                w = v[..., c][..., None, None]
                if idx is None:
                    acc[..., :len(disp), :] += w * disp
                else:
                    acc[..., idx, :] += w * disp
            displacements[node] = acc
        weights = v @ self._targets
        for column, low, high in self._weight_limits:
            weights[..., column] = np.clip(weights[..., column], low, high)
        if self.expression_layer is not None:
            weights = np.concatenate([weights, self.expression_layer.morph_weights(v)], axis=-1)
        return RigPose(self.node_names, local, world, self.morph_targets, weights, displacements)


def _topological(nodes: tuple[Node, ...]) -> tuple[Node, ...]:
    by_name: dict[str, Node] = {}
    for node in nodes:
        if node.name in by_name:
            raise ValueError(f"node {node.name!r} defined twice")
        by_name[node.name] = node
    order: list[Node] = []
    state: dict[str, int] = {}

    def visit(node: Node) -> None:
        mark = state.get(node.name)
        if mark == 2:
            return
        if mark == 1:
            raise ValueError(f"node {node.name!r} is its own ancestor")
        state[node.name] = 1
        if node.parent:
            if node.parent not in by_name:
                raise ValueError(f"node {node.name!r}: unknown parent {node.parent!r}")
            visit(by_name[node.parent])
        state[node.name] = 2
        order.append(node)

    for node in nodes:
        visit(node)
    return tuple(order)
