"""Aria: a live performance system for virtual singers.

The thesis' three layers are the three sub-packages: :mod:`aria.expressions`,
:mod:`aria.actions` and :mod:`aria.intelligence`; :mod:`aria.stage` draws.
"""

__version__ = "0.1.0"
