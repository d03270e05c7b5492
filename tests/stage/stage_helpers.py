"""Helpers for the stage tests (a module name no other folder uses)."""

from __future__ import annotations

import numpy as np

def vector(actor, **values: float) -> np.ndarray:
    v = np.zeros(len(actor.channels))
    for name, value in values.items():
        v[actor.channels.index(name)] = value
    return v


def changed(a: np.ndarray, b: np.ndarray, threshold: int = 12) -> np.ndarray:
    """Pixels whose colour differs noticeably (bool, h × w)."""
    return np.abs(a.astype(int) - b.astype(int)).max(axis=2) > threshold
