"""Live interaction (paper 003 online): a WebSocket responder server, a stream client and the wire protocol.

Needs the extra ``live`` (``websockets``); session recording needs ``ros`` (``rosbags``)."""

from lfdkit.live.protocol import PROTOCOL, ProtocolError, encode_pose_binary, parse_message
from lfdkit.live.session import Session, SessionStats

__all__ = ["PROTOCOL", "ProtocolError", "encode_pose_binary", "parse_message", "Session", "SessionStats",
           "ResponderServer", "ServerConfig", "stream", "stream_markers", "StreamReport"]  # fmt: skip


def __getattr__(name: str):  # the server and client import websockets only when used
    if name in ("ResponderServer", "ServerConfig"):
        from lfdkit.live import server

        return getattr(server, name)
    if name in ("stream", "stream_markers", "StreamReport"):
        from lfdkit.live import client

        return getattr(client, name)
    raise AttributeError(name)
