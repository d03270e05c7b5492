"""What a live show is asked to do: the options of ``aria perform`` (and of
the tests and soaks that build a live show themselves)."""

from __future__ import annotations

import argparse
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from aria.performing.kiosk_profile import KioskProfile


@dataclass
class LiveOptions:
    size: tuple[int, int] = (1280, 720)
    fullscreen: bool = False
    frames: int | None = None
    seconds: float | None = None
    seed: int | None = None
    start_bar: int | None = None
    camera: str | None = None          # one camera throughout (else the cues')
    record: Path | None = None
    ifp: bool = False
    ifp_port: int = 2571
    ifp_bind: str = "127.0.0.1"
    users: Path | None = None
    vmc_out: tuple[str, int] | None = None
    vmc_profile: str = "bundled"       # VMC packing: OSC bundles or one datagram per message
    midi_out: str | None = None
    audio: bool = True                 # FluidSynth live audio when there is no --midi-out
    voices: bool = True                # the singers' voices through their own audio player
    soundfont: str | None = None
    console: bool = True
    hud: bool = True
    vsync: bool = True
    kiosk: bool = False
    idle: float = 30.0                 # kiosk: seconds without conducting before the attract loop
    attract: Path | None = None        # kiosk: the log the attract loop replays
    unlock: str = "aria"               # kiosk: typed, shows or hides the console
    kiosk_profile: "KioskProfile | None" = None    # kiosk: captions, language, state folder

    @classmethod
    def from_args(cls, args: argparse.Namespace, kiosk_profile: "KioskProfile | None" = None) -> "LiveOptions":
        """The options ``aria perform``'s arguments ask for (``kiosk_profile``:
        the profile the command read and checked)."""
        return cls(size=args.size, fullscreen=args.fullscreen or (args.kiosk and not args.windowed),
                   frames=args.frames, seconds=args.seconds, seed=args.seed, start_bar=args.start_bar,
                   camera=args.camera, record=args.record, ifp=args.ifp, ifp_port=args.port,
                   ifp_bind=args.bind, users=args.users, vmc_out=args.vmc_out,
                   vmc_profile=args.vmc_profile, midi_out=args.midi_out,
                   audio=not args.no_audio, soundfont=args.soundfont, console=not args.no_console,
                   hud=not args.no_hud, vsync=not args.no_vsync, kiosk=args.kiosk, idle=args.idle,
                   attract=args.attract, unlock=args.unlock, kiosk_profile=kiosk_profile)
