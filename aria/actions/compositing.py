"""Compositing of action groups (thesis 3.3.2, Tabela 3.2; SPEC §2) as a pure function.

For every group, lowest priority first, with opacity o = 1 − transparency:
    over: v ← o·g + (1 − o·k)·v        add: v ← v + o·g
where g is the group's summed contribution and k its coverage in [0, 1]: the
envelope acts as premultiplied alpha (Porter–Duff "over")."""

from __future__ import annotations

import numpy as np

OVER, ADD = "over", "add"
BLEND_MODES = (OVER, ADD)


def composite_groups(g: np.ndarray, coverage: np.ndarray, transparency: np.ndarray,
                     additive: np.ndarray, base: np.ndarray | None = None) -> np.ndarray:
    """Accumulate groups in order.

    ``g`` and ``coverage`` have shape (..., groups, channels); ``transparency`` and
    ``additive`` (bool) have shape (..., groups). Returns (..., channels)."""
    g = np.asarray(g, dtype=float)
    coverage = np.asarray(coverage, dtype=float)
    opacity = (1.0 - np.asarray(transparency, dtype=float))[..., None]
    additive = np.asarray(additive, dtype=bool)[..., None]
    # Each group is v ← keep·v + o·g, keep = 1 − o·k (over) or 1 (add): both factors for
    # every group at once, then two operations a group (the same numbers as the formulas above).
    add_on = opacity * g
    keep = 1.0 - opacity * coverage
    if additive.any():
        keep = np.where(additive, 1.0, keep)
    if base is None:
        v = np.zeros(g.shape[:-2] + g.shape[-1:])
    else:
        v = np.array(np.broadcast_to(base, g.shape[:-2] + g.shape[-1:]), dtype=float)
    for j in range(g.shape[-2]):
        v *= keep[..., j, :]
        v += add_on[..., j, :]
    return v
