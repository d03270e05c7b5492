"""IFP/1.0, the InterFace Protocol (thesis Appendix II; SPEC §3): a TCP server
that lets other programs drive the actors of a show, and clients for it.

>>> from aria.ifp import Client
>>> with Client("127.0.0.1", 2571) as ifp:              # doctest: +SKIP
...     action_id = ifp.execute("Giggio", "Emocoes", "feliz", intensity=0.5)
...     ifp.wait_ended(action_id)
"""

from aria.ifp.auth import Throttle, Users, delete_user, read_users, set_password
from aria.ifp.client import (AsyncClient, Client, GroupInfo, IFPError, Notice, ProtocolViolation,
                                          Response)
from aria.ifp.protocol import DEFAULT_PORT, STATUS_TEXT, VERSION
from aria.ifp.commands import Commands, Result
from aria.ifp.record import SessionRecorder, read_session, replay_session
from aria.ifp.server import IFPServer, Limits, ServerThread, check_bind, is_loopback

__all__ = [
    "AsyncClient", "Client", "Commands", "DEFAULT_PORT", "Result", "check_bind", "GroupInfo", "IFPError", "IFPServer", "Limits", "Notice",
    "ProtocolViolation", "Response", "STATUS_TEXT", "ServerThread", "SessionRecorder", "Throttle", "Users",
    "VERSION", "delete_user", "is_loopback", "read_session", "read_users", "replay_session", "set_password",
]
