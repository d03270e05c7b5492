"""Test helpers for the core: a small expression table with one channel per thesis
expression, so hand-computed numbers can be read off single channels."""

from __future__ import annotations

from pathlib import Path

from aria.actions.actionfile import parse_action_file
from aria.expressions import ChannelSet, CreatedExpression, ExpressionTable

DATA = Path(__file__).parent / "data"
PROJECT = Path(__file__).resolve().parent.parent


def plain_expressions(channels: ChannelSet | None = None) -> ExpressionTable:
    """The names Tabela I.3 uses, each on its own channel(s)."""
    channels = channels or ChannelSet()
    return ExpressionTable(channels, [
        CreatedExpression("pisca", {"blink_left": 1.0, "blink_right": 1.0}),
        CreatedExpression("rotx", {"head_x": 1.0}),
        CreatedExpression("roty", {"head_y": 1.0}),
        CreatedExpression("rotz", {"head_z": 1.0}),
        CreatedExpression("rotY", {"head_y": 1.0}),
        CreatedExpression("olho_hor", {"eyes_horizontal": 1.0}),
        CreatedExpression("bocejo", {"ahh": 1.0}),
        CreatedExpression("assobio", {"ohh": 1.0}),
        CreatedExpression("triste", {"smile_left": -1.0, "smile_right": -1.0}),
        CreatedExpression("feliz", {"smile_left": 1.0, "smile_right": 1.0}),
        CreatedExpression("medo", {"brow_left": 1.0, "brow_right": 1.0}),
    ])


def actions(text: str, expressions: ExpressionTable | None = None, path: str = "test.actions"):
    table = expressions or plain_expressions()
    return parse_action_file(text, path, lambda e: table.resolve(e) is not None)


def load_tool(name: str):
    """A script of tools/ as a module (``load_tool("figures").figures()``)."""
    import importlib.util
    spec = importlib.util.spec_from_file_location(f"tool_{name}", PROJECT / "tools" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module
