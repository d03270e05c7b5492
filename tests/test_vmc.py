import socket

import numpy as np
import pytest
from pythonosc.osc_packet import OscPacket

from aria.actor import load_actor
from aria.broadcast.vmc import MAX_DATAGRAM, VmcSender, blendshapes, parse_target
from aria.expressions import BASIC_CHANNELS, ChannelSet


def vector(**values):
    v = np.zeros(len(BASIC_CHANNELS))
    for name, value in values.items():
        v[BASIC_CHANNELS.index(name)] = value
    return v


def receive(sock, timeout=2.0):
    sock.settimeout(timeout)
    packets = []
    while True:
        data = sock.recv(65536)
        packets.append(data)
        messages = [m.message for m in OscPacket(data).messages]
        if any(m.address == "/VMC/Ext/Blend/Apply" for m in messages):
            return packets


def test_mapping_clamps_and_splits_signs():
    shapes = blendshapes(ChannelSet(), vector(ahh=1.4, smile_left=-0.5, smile_right=0.7, brow_left=-1,
                                               eyes_horizontal=0.6, blink_left=1))
    assert shapes["jawOpen"] == 1.0                  # clamped to [0, 1]
    assert shapes["mouthFrownLeft"] == 0.5 and shapes["mouthSmileLeft"] == 0.0
    assert shapes["mouthSmileRight"] == pytest.approx(0.7)
    assert shapes["browDownLeft"] == 1.0 and shapes["angry"] == pytest.approx(0.5)
    assert shapes["eyeLookOutLeft"] == pytest.approx(0.6) and shapes["eyeLookInRight"] == pytest.approx(0.6)
    assert shapes["lookLeft"] == pytest.approx(0.6) and shapes["blinkLeft"] == 1.0 and shapes["blink"] == 0.0
    assert all(0.0 <= v <= 1.0 for v in shapes.values())


def test_frames_over_real_udp_with_the_head_as_a_bone():
    giggio = load_actor("giggio")
    receiver = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    receiver.bind(("127.0.0.1", 0))
    host, port = receiver.getsockname()
    sender = VmcSender(host, port, giggio.channels)
    v = vector(ahh=0.8, head_y=0.5, smile_left=0.3)
    sent = sender.send(v, giggio.rig.pose(v), time=1.25)
    packets = receive(receiver)
    assert sent == sum(len(p) for p in packets) and sent < 3000     # a few hundred bytes to a couple of kB
    assert all(len(p) <= MAX_DATAGRAM for p in packets) and len(packets) >= 2
    messages = [m.message for p in packets for m in OscPacket(p).messages]
    assert messages[-1].address == "/VMC/Ext/Blend/Apply"
    values = {m.params[0]: m.params[1] for m in messages if m.address == "/VMC/Ext/Blend/Val"}
    assert values["jawOpen"] == pytest.approx(0.8, abs=1e-6) and values["mouthSmileLeft"] == pytest.approx(0.3)
    assert values["aa"] > 0
    bone = next(m for m in messages if m.address == "/VMC/Ext/Bone/Pos")
    name, px, py, pz, qx, qy, qz, qw = bone.params
    # head_y 0.5 × 0.7853 rad about the vertical; mirrored into Unity's left-handed space.
    angle = 0.5 * 0.7853
    assert name == "Head"
    assert (qx, qy, qz, qw) == pytest.approx((0.0, -np.sin(angle / 2), 0.0, np.cos(angle / 2)), abs=1e-6)
    assert next(m for m in messages if m.address == "/VMC/Ext/T").params[0] == pytest.approx(1.25)
    sender.close()
    receiver.close()


def test_sending_never_raises():
    sender = VmcSender("127.0.0.1", 9, ChannelSet())        # nobody listens; ICMP errors are swallowed
    for _ in range(3):
        sender.send(vector(ahh=1.0))
    assert sender.sent == 3


def test_parse_target():
    assert parse_target("127.0.0.1:39539") == ("127.0.0.1", 39539)
    assert parse_target("[::1]:39540") == ("::1", 39540)
    with pytest.raises(ValueError, match="HOST:PORT"):
        parse_target("localhost")
