"""Expressions layer (thesis 3.2, 4.3): the basic library, created expressions, the rig."""

from aria.expressions.library import BASIC_CHANNELS, ChannelSet
from aria.expressions.created import CreatedExpression, ExpressionTable

__all__ = ["BASIC_CHANNELS", "ChannelSet", "CreatedExpression", "ExpressionTable"]
