"""VMC out: every frame, an actor's basic-library channels as VMC blendshapes
(``/VMC/Ext/Blend/Val`` name value … ``/VMC/Ext/Blend/Apply``) with ARKit,
VRM 1.0 and VRM 0.x names, the root (``/VMC/Ext/Root/Pos``) and every
humanoid bone the actor has (``/VMC/Ext/Bone/Pos`` with Unity's
HumanBodyBones names: the body clips and the head) — a couple of kB a frame,
the thesis' low-bandwidth idea (1.3.3) with today's protocol.

Bones are sent as a normalised T-pose avatar moves them (what receivers such
as VSeeFace apply to their own avatar): each bone's change of world rotation
from the T-pose, relative to its humanoid parent's; a shipped actor, which
rests with hanging arms, is first turned from the T-pose to its rest.

VMC speaks Unity's left-handed space (x right, y up, z forward); ours is
right-handed with the actor facing +Z, so x is mirrored: a quaternion
(x, y, z, w) becomes (x, −y, −z, w). Values are clamped to [0, 1] as ARKit
and VRM expect. A receiver profile picks the packing: ``bundled`` (OSC
bundles of at most 1200 bytes, the Apply message closing the last one) or
``messages`` (one datagram per message, for receivers that read no
bundles). Sending never raises: errors are counted."""

from __future__ import annotations

import socket
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from pythonosc.osc_message_builder import OscMessageBuilder

from aria.broadcast.bones import humanoid_of, vmc_quaternion
from aria.expressions.library import ChannelSet

MAX_DATAGRAM = 1200

Channels = Mapping[str, float]


def _pos(x: float) -> float:
    return max(0.0, x)


def _neg(x: float) -> float:
    return max(0.0, -x)


# Each blendshape is a function of the channel values (before clamping).
ARKIT: dict[str, Callable[[Channels], float]] = {
    "jawOpen": lambda c: _pos(c["ahh"]),
    "mouthClose": lambda c: _neg(c["ahh"]),
    "mouthFunnel": lambda c: _pos(c["ohh"]),
    "mouthPucker": lambda c: _pos(c["ohh"]) * 0.8,
    "mouthSmileLeft": lambda c: _pos(c["smile_left"]),
    "mouthSmileRight": lambda c: _pos(c["smile_right"]),
    "mouthFrownLeft": lambda c: _neg(c["smile_left"]),
    "mouthFrownRight": lambda c: _neg(c["smile_right"]),
    "mouthLeft": lambda c: _pos(c["doubt_left"]),
    "mouthRight": lambda c: _pos(c["doubt_right"]),
    "eyeBlinkLeft": lambda c: _pos(c["blink_left"]),
    "eyeBlinkRight": lambda c: _pos(c["blink_right"]),
    "eyeWideLeft": lambda c: _neg(c["blink_left"]) + _neg(c["lid_left"]),
    "eyeWideRight": lambda c: _neg(c["blink_right"]) + _neg(c["lid_right"]),
    "eyeSquintLeft": lambda c: _pos(c["lid_left"]),
    "eyeSquintRight": lambda c: _pos(c["lid_right"]),
    "browOuterUpLeft": lambda c: _pos(c["brow_left"]),
    "browOuterUpRight": lambda c: _pos(c["brow_right"]),
    "browInnerUp": lambda c: (_pos(c["brow_left"]) + _pos(c["brow_right"])) / 2,
    "browDownLeft": lambda c: _neg(c["brow_left"]),
    "browDownRight": lambda c: _neg(c["brow_right"]),
    "eyeLookUpLeft": lambda c: _pos(c["eyes_vertical"]),
    "eyeLookUpRight": lambda c: _pos(c["eyes_vertical"]),
    "eyeLookDownLeft": lambda c: _neg(c["eyes_vertical"]),
    "eyeLookDownRight": lambda c: _neg(c["eyes_vertical"]),
    # eyes_horizontal > 0 looks to the actor's left: the left eye looks out, the right one in.
    "eyeLookOutLeft": lambda c: _pos(c["eyes_horizontal"]),
    "eyeLookInRight": lambda c: _pos(c["eyes_horizontal"]),
    "eyeLookInLeft": lambda c: _neg(c["eyes_horizontal"]),
    "eyeLookOutRight": lambda c: _neg(c["eyes_horizontal"]),
}

VRM: dict[str, Callable[[Channels], float]] = {
    "relaxed": lambda c: (_pos(c["lid_left"]) + _pos(c["lid_right"])) / 2,
    "aa": lambda c: _pos(c["ahh"]) * (1.0 - min(1.0, _pos(c["ohh"]))),
    "oh": lambda c: min(_pos(c["ahh"]), _pos(c["ohh"])),
    "ou": lambda c: _pos(c["ohh"]) * (1.0 - min(1.0, _pos(c["ahh"]))),
    "ee": lambda c: min(_pos(c["smile_left"]), _pos(c["smile_right"])) * min(1.0, _pos(c["ahh"]) * 2),
    "ih": lambda c: _pos(c["ahh"]) * 0.5 * min(1.0, (_pos(c["smile_left"]) + _pos(c["smile_right"]))),
    "blink": lambda c: min(_pos(c["blink_left"]), _pos(c["blink_right"])),
    "blinkLeft": lambda c: _pos(c["blink_left"]),
    "blinkRight": lambda c: _pos(c["blink_right"]),
    "lookUp": lambda c: _pos(c["eyes_vertical"]),
    "lookDown": lambda c: _neg(c["eyes_vertical"]),
    "lookLeft": lambda c: _pos(c["eyes_horizontal"]),
    "lookRight": lambda c: _neg(c["eyes_horizontal"]),
    "happy": lambda c: (_pos(c["smile_left"]) + _pos(c["smile_right"])) / 2,
    "sad": lambda c: (_neg(c["smile_left"]) + _neg(c["smile_right"])) / 2,
    "angry": lambda c: (_neg(c["brow_left"]) + _neg(c["brow_right"])) / 2,
    "surprised": lambda c: min(1.0, (_pos(c["brow_left"]) + _pos(c["brow_right"])) / 2) * min(1.0, 0.5 + _pos(c["ahh"])),
}


# VRM 0.x blend shape names (many receivers still read only these), as their VRM 1.0 twins
VRM0: dict[str, Callable[[Channels], float]] = {
    old: VRM[new] for old, new in (("A", "aa"), ("I", "ih"), ("U", "ou"), ("E", "ee"), ("O", "oh"),
                                   ("Blink", "blink"), ("Blink_L", "blinkLeft"), ("Blink_R", "blinkRight"),
                                   ("Joy", "happy"), ("Angry", "angry"), ("Sorrow", "sad"), ("Fun", "relaxed"),
                                   ("LookUp", "lookUp"), ("LookDown", "lookDown"), ("LookLeft", "lookLeft"),
                                   ("LookRight", "lookRight"))}
NAME_TABLES = {"arkit": (ARKIT,), "vrm": (VRM,), "vrm0": (VRM0,), "both": (ARKIT, VRM, VRM0)}
PROFILES = ("bundled", "messages")


def blendshapes(channels: ChannelSet, vector: np.ndarray, names: str = "both") -> dict[str, float]:
    """ARKit, VRM 1.0 and/or VRM 0.x blendshape values in [0, 1] for one channel vector."""
    values = {name: float(vector[i]) for i, name in enumerate(channels)}
    tables = NAME_TABLES[names]
    return {shape: min(1.0, max(0.0, fn(values))) for table in tables for shape, fn in table.items()}


def _message(address: str, *args: object) -> bytes:
    builder = OscMessageBuilder(address=address)
    for arg in args:
        builder.add_arg(arg)
    return builder.build().dgram


def _bundle(messages: list[bytes]) -> bytes:
    # An OSC bundle: "#bundle", the time tag 1 ("immediately"), then size-prefixed messages.
    body = b"".join(len(m).to_bytes(4, "big") + m for m in messages)
    return b"#bundle\0" + (1).to_bytes(8, "big") + body


Bone = tuple[str, tuple[float, float, float], tuple[float, float, float, float]]   # name, position, rotation


def frame_datagrams(shapes: Mapping[str, float], bones: list[Bone], time: float,
                    profile: str = "bundled", root: Bone | None = None) -> list[bytes]:
    """The datagrams for one frame: bundles of at most MAX_DATAGRAM bytes, or
    (profile ``messages``) one datagram per message."""
    messages = [_message("/VMC/Ext/OK", 1), _message("/VMC/Ext/T", float(time))]
    if root is not None:
        messages.append(_message("/VMC/Ext/Root/Pos", root[0], *root[1], *root[2]))
    messages += [_message("/VMC/Ext/Bone/Pos", name, *position, *rotation) for name, position, rotation in bones]
    messages += [_message("/VMC/Ext/Blend/Val", name, float(value)) for name, value in shapes.items()]
    messages.append(_message("/VMC/Ext/Blend/Apply"))
    if profile == "messages":
        return messages
    datagrams, current, size = [], [], 16
    for m in messages:
        if current and size + 4 + len(m) > MAX_DATAGRAM:
            datagrams.append(_bundle(current))
            current, size = [], 16
        current.append(m)
        size += 4 + len(m)
    datagrams.append(_bundle(current))
    return datagrams


@dataclass
class VmcSender:
    """Sends one actor's frames to a VMC receiver (default port 39539).
    ``bones``: VRM humanoid bone → rig node (an actor's ``[humanoid]`` table,
    or the shipped tree's); without it only the head is sent."""

    host: str
    port: int
    channels: ChannelSet
    names: str = "both"
    head_node: str = "head"
    neck_node: str = "neck"
    bones: Mapping[str, str] | None = None
    rig: Any = None                 # the actor's Rig: its rest pose and tree, for the bones
    profile: str = "bundled"
    sent: int = 0
    errors: int = 0

    def __post_init__(self) -> None:
        if self.profile not in PROFILES:
            raise ValueError(f"VMC profile must be one of {', '.join(PROFILES)}, not {self.profile!r}")
        self._socket = socket.socket(socket.AF_INET6 if ":" in self.host else socket.AF_INET, socket.SOCK_DGRAM)
        self._socket.setblocking(False)
        self._skeleton = None

    @classmethod
    def for_actor(cls, actor, host: str, port: int, profile: str = "bundled") -> "VmcSender":
        """A sender with the actor's humanoid bones (aria.actor.ActorDefinition)."""
        return cls(host, port, actor.channels, bones=humanoid_of(actor), rig=actor.rig, profile=profile)

    def head_rotation(self, pose) -> tuple[float, float, float, float] | None:
        """The head's rotation relative to the neck, from a RigPose."""
        try:
            head = pose.world[pose.node_index(self.head_node)]
            neck = pose.world[pose.node_index(self.neck_node)]
        except ValueError:
            return None
        relative = np.linalg.inv(neck[:3, :3]) @ head[:3, :3]
        return vmc_quaternion(relative)

    def frame_bones(self, pose) -> tuple[list[Bone], Bone | None]:
        if self.bones is None or self.rig is None:
            head = self.head_rotation(pose)
            return ([("Head", (0.0, 0.0, 0.0), head)] if head is not None else []), None
        if self._skeleton is None:
            from aria.broadcast.bones import Skeleton
            self._skeleton = Skeleton(self.rig, self.bones)
        return self._skeleton.bones(pose), self._skeleton.root(pose)

    def send(self, vector: np.ndarray, pose=None, time: float = 0.0) -> int:
        """Send one frame; returns the bytes sent. Never raises."""
        bones, root = self.frame_bones(pose) if pose is not None else ([], None)
        total = 0
        for datagram in frame_datagrams(blendshapes(self.channels, vector, self.names), bones, time,
                                        self.profile, root):
            try:
                total += self._socket.sendto(datagram, (self.host, self.port))
            except OSError:
                self.errors += 1
        self.sent += 1
        return total

    def close(self) -> None:
        self._socket.close()


def stream_show(show, target: tuple[str, int], profile: str = "bundled") -> list[VmcSender]:
    """Send every frame of ``show`` (aria.show.Show) to VMC receivers: its
    n-th actor to port + n. Returns the senders (close them at the end)."""
    host, port = target
    senders = [VmcSender.for_actor(actor, host, port + i, profile) for i, actor in enumerate(show.actors)]

    def send(frame) -> None:
        for sender, vector, pose in zip(senders, frame.vectors, frame.poses):
            sender.send(vector, pose, frame.time)

    show.after_frame(send)
    return senders


def parse_target(text: str) -> tuple[str, int]:
    """``HOST:PORT`` (``[::1]:PORT`` for IPv6) as given to ``--vmc-out``."""
    host, sep, port = text.rpartition(":")
    if not sep or not port.isdigit() or not 0 < int(port) < 65536:
        raise ValueError(f"{text!r}: expected HOST:PORT")
    return host.strip("[]") or "127.0.0.1", int(port)
