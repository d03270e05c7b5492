"""A pure undo/redo stack of immutable states (the expression editor's)."""

from __future__ import annotations

from typing import Generic, TypeVar

T = TypeVar("T")


class UndoStack(Generic[T]):
    """Records states *before* each edit.

    ``record(state, key)`` is called before an edit with the state it will
    change; consecutive records with the same non-None ``key`` (one slider
    dragged over many frames) make one step, until :meth:`seal` (the slider
    is released) or any other record, undo or redo."""

    def __init__(self, limit: int = 200):
        self.limit = limit
        self._undo: list[T] = []
        self._redo: list[T] = []
        self._key: object | None = None

    def record(self, state: T, key: object | None = None) -> None:
        if key is not None and key == self._key:
            return
        self._undo.append(state)
        if len(self._undo) > self.limit:
            del self._undo[0]
        self._redo.clear()
        self._key = key

    def seal(self) -> None:
        self._key = None

    def undo(self, current: T) -> T | None:
        """The state to go back to (``current`` becomes redoable), or None."""
        self._key = None
        if not self._undo:
            return None
        self._redo.append(current)
        return self._undo.pop()

    def redo(self, current: T) -> T | None:
        self._key = None
        if not self._redo:
            return None
        self._undo.append(current)
        return self._redo.pop()

    @property
    def can_undo(self) -> bool:
        return bool(self._undo)

    @property
    def can_redo(self) -> bool:
        return bool(self._redo)

    def clear(self) -> None:
        self._undo.clear()
        self._redo.clear()
        self._key = None
