"""VMC out against the VMC protocol's message list: `aria serve` and `aria
render` stream to a python-osc receiver; every address and argument type is
checked, the bones are Unity HumanBodyBones names, the blendshapes carry
ARKit, VRM 1.0 and VRM 0.x names; the receiver profile picks the packing."""

from __future__ import annotations

import socket
import subprocess
import sys
import threading
from pathlib import Path

import numpy as np
import pytest
from pythonosc.dispatcher import Dispatcher
from pythonosc.osc_packet import OscPacket
from pythonosc.osc_server import ThreadingOSCUDPServer

from aria.actor import load_actor
from aria.broadcast.vmc import VmcSender
from aria.stage.clips import ClipPlayer, load_actor_clips

ROOT = Path(__file__).resolve().parents[1]
# VMC protocol (Performer → Marionette): address → argument types (s string, i int, f float)
SPEC = {"/VMC/Ext/OK": ("i",), "/VMC/Ext/T": ("f",), "/VMC/Ext/Root/Pos": ("s",) + ("f",) * 7,
        "/VMC/Ext/Bone/Pos": ("s",) + ("f",) * 7, "/VMC/Ext/Blend/Val": ("s", "f"), "/VMC/Ext/Blend/Apply": ()}
HUMAN_BODY_BONES = {
    "Hips", "LeftUpperLeg", "RightUpperLeg", "LeftLowerLeg", "RightLowerLeg", "LeftFoot", "RightFoot", "Spine",
    "Chest", "UpperChest", "Neck", "Head", "LeftShoulder", "RightShoulder", "LeftUpperArm", "RightUpperArm",
    "LeftLowerArm", "RightLowerArm", "LeftHand", "RightHand", "LeftToes", "RightToes", "LeftEye", "RightEye", "Jaw"}
SHIPPED = {"Hips", "Spine", "Neck", "Head", "LeftEye", "RightEye", "LeftUpperArm", "LeftLowerArm", "LeftHand",
           "RightUpperArm", "RightLowerArm", "RightHand", "LeftUpperLeg", "LeftLowerLeg", "LeftFoot",
           "RightUpperLeg", "RightLowerLeg", "RightFoot"}
VRM0 = {"A", "I", "U", "E", "O", "Blink", "Blink_L", "Blink_R", "Joy", "Angry", "Sorrow", "Fun", "LookUp",
        "LookDown", "LookLeft", "LookRight"}


def kind(value) -> str:
    return {str: "s", int: "i", float: "f"}[type(value)]


def check_against_spec(messages: list[tuple[str, tuple]]) -> None:
    for address, args in messages:
        assert address in SPEC, address
        assert tuple(kind(a) for a in args) == SPEC[address], (address, args)


def aria(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "aria", *args], cwd=ROOT, capture_output=True, text=True,
                          timeout=180)


def test_serve_streams_bones_and_all_names_one_datagram_per_message():
    receiver = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    receiver.bind(("127.0.0.1", 0))
    receiver.settimeout(30)
    port = receiver.getsockname()[1]
    process = subprocess.Popen([sys.executable, "-m", "aria", "serve", "giggio", "--headless", "--port", "0",
                                "--seconds", "2", "--fps", "20", "--vmc-out", f"127.0.0.1:{port}",
                                "--vmc-profile", "messages"], cwd=ROOT, stderr=subprocess.PIPE, text=True)
    try:
        datagrams = []
        while len(datagrams) < 300:
            datagrams.append(receiver.recv(65536))
    finally:
        process.wait(timeout=60)
        receiver.close()
    assert all(d.startswith(b"/VMC/") for d in datagrams)          # no bundles in this profile
    messages = [(m.message.address, tuple(m.message.params)) for d in datagrams for m in OscPacket(d).messages]
    check_against_spec(messages)
    bones = {args[0] for address, args in messages if address == "/VMC/Ext/Bone/Pos"}
    assert bones == SHIPPED and bones <= HUMAN_BODY_BONES
    assert any(address == "/VMC/Ext/Root/Pos" for address, _ in messages)
    names = {args[0] for address, args in messages if address == "/VMC/Ext/Blend/Val"}
    assert VRM0 <= names and {"aa", "blinkLeft", "relaxed", "jawOpen", "eyeBlinkLeft"} <= names


def test_render_streams_to_a_python_osc_server_in_bundles(tmp_path):
    received: list[tuple[str, tuple]] = []
    dispatcher = Dispatcher()
    dispatcher.set_default_handler(lambda address, *args: received.append((address, args)))
    server = ThreadingOSCUDPServer(("127.0.0.1", 0), dispatcher)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    try:
        result = aria("render", "-o", str(tmp_path / "v.mp4"), "--seconds", "0.3", "--fps", "10", "--no-audio",
                      "--size", "160x96", "--vmc-out", f"127.0.0.1:{server.server_address[1]}")
    finally:
        server.shutdown()
        server.server_close()
    assert result.returncode == 0, result.stderr
    check_against_spec(received)
    applies = [m for m in received if m[0] == "/VMC/Ext/Blend/Apply"]
    assert len(applies) == 3                       # 3 frames of the first actor (the second goes to PORT + 1)
    assert {args[0] for address, args in received if address == "/VMC/Ext/Bone/Pos"} == SHIPPED


def test_a_clip_moves_the_sent_arm_and_the_rest_hangs():
    giggio = load_actor("giggio")
    player = ClipPlayer()
    player.add_actor("g", giggio.rig, load_actor_clips(giggio), None)
    sender = VmcSender.for_actor(giggio, "127.0.0.1", 9)
    zero = np.zeros(len(giggio.channels))
    rest = dict((name, rotation) for name, _, rotation in sender.frame_bones(giggio.rig.pose(zero))[0])
    # at rest the arms hang: the T-pose arm turned 90° down (mirrored into Unity's space)
    assert rest["LeftUpperArm"] == pytest.approx((0.0, 0.0, 2 ** -0.5, 2 ** -0.5), abs=1e-6)
    assert rest["RightUpperArm"] == pytest.approx((0.0, 0.0, -(2 ** -0.5), 2 ** -0.5), abs=1e-6)
    player.play("g", "wave", at=0.0)
    player.advance(0.0)
    player.advance(1.2)
    waving = dict((name, rotation) for name, _, rotation in
                  sender.frame_bones(player.pose("g", 1.2, giggio.rig.pose(zero)))[0])
    turned = 2 * np.degrees(np.arccos(min(1.0, abs(np.dot(rest["RightUpperArm"], waving["RightUpperArm"])))))
    assert turned > 90                                   # the right arm is raised to wave
    assert waving["LeftUpperArm"] == pytest.approx(rest["LeftUpperArm"], abs=1e-6)
    sender.close()
