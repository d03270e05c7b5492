"""Compositing of action groups (thesis 3.3.2, Tabela 3.2; SPEC §2) as a pure function.

For every group, lowest priority first, with opacity o = 1 − transparency:
    over: v ← o·g + (1 − o·k)·v        add: v ← v + o·g
where g is the group's summed contribution and k its coverage in [0, 1]: the
envelope acts as premultiplied alpha (Porter–Duff "over")."""

from __future__ import annotations

import numpy as np

OVER, ADD = "over", "add"
BLEND_MODES = (OVER, ADD)


def composite_groups(g: np.ndarray, k: np.ndarray, transparency: np.ndarray,
                     additive: np.ndarray, base: np.ndarray | None = None) -> np.ndarray:
    """Accumulate groups in order.

    ``g`` and ``k`` have shape (..., groups, channels); ``transparency`` and
    ``additive`` (bool) have shape (..., groups). Returns (..., channels)."""
    g = np.asarray(g, dtype=float)
    k = np.asarray(k, dtype=float)
    opacity = 1.0 - np.asarray(transparency, dtype=float)
    additive = np.asarray(additive, dtype=bool)
    v = np.zeros(g.shape[:-2] + g.shape[-1:]) if base is None else np.array(base, dtype=float)
    for j in range(g.shape[-2]):
        o = opacity[..., j, None]
        og = o * g[..., j, :]
        v = np.where(additive[..., j, None], v + og, og + (1.0 - o * k[..., j, :]) * v)
    return v
