"""The IFP/1.0 client library under its short name: ``from aria.ifp import Client``.

The protocol lives in :mod:`aria.intelligence.ifp` (server, auth, clients)."""

from aria.intelligence.ifp.client import AsyncClient, Client, GroupInfo, IFPError, Notice, ProtocolViolation, Response
from aria.intelligence.ifp.protocol import DEFAULT_PORT

__all__ = ["AsyncClient", "Client", "DEFAULT_PORT", "GroupInfo", "IFPError", "Notice", "ProtocolViolation",
           "Response"]
