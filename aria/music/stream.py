"""The built-in synthesizer, live: blocks rendered just in time on the
performance's clock and written to an audio player, so there is sound even
without FluidSynth or a soundfont.

:class:`StreamingSynth` is the pure part: messages placed at absolute sample
frames, rendered a block at a time with the same voice as the offline
renderer (:func:`aria.music.synth.note_samples`), each note starting on its
own frame whatever the block size. :class:`LiveSynthPort` is a mido output
around it: a message is placed ``latency`` seconds after the time it was due
(the scheduler tells it through :meth:`LiveSynthPort.send_at`), so a thread
that wakes a few milliseconds late still sounds exactly on time, and a
thread renders the blocks as the clock reaches them. The samples go to a
:class:`PlayerSink`, a player program reading raw float32 from a pipe
(``pw-cat``, ``pacat`` or ``aplay``): no audio library in the package, and a
player that dies makes the port silent, never the show.

The sound card's clock is not the system's: over hours a card a little slow
would fill the pipe (latency growing), a fast one would drain it (the
player starving). The port watches how much its player has not read yet and
moves its time base to keep ``preroll`` seconds there (:meth:`LiveSynthPort.follow`);
a player that reads everything at once (a file, ``cat``) leaves the pipe
empty and is not followed."""

from __future__ import annotations

import collections
import fcntl
import shutil
import statistics
import struct
import subprocess
import termios
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass

import mido
import numpy as np

from aria.music.drivers import audio_drivers
from aria.music.synth import Voice, note_samples


@dataclass
class _Sounding:
    pitch: int
    velocity: int
    start: int                 # frame of the onset
    off: int | None = None     # frame of the note-off, when it has come


class StreamingSynth:
    """Messages at sample frames in, blocks of mono float32 samples out."""

    def __init__(self, rate: int = 44100, voice: Voice = Voice()):
        self.rate = int(rate)
        self.voice = voice
        self.position = 0                       # first frame not rendered yet
        self._events: list[tuple[int, int, mido.Message]] = []   # (frame, order, message)
        self._order = 0
        self._voices: list[_Sounding] = []
        self._held: dict[tuple[int, int], _Sounding] = {}
        self._lock = threading.Lock()
        self.late = 0                           # messages that came after their frame was rendered

    def schedule(self, frame: int, msg: mido.Message) -> None:
        """Play ``msg`` at ``frame`` (or on the next frame not yet rendered)."""
        with self._lock:
            if frame < self.position:
                self.late += 1
                frame = self.position
            self._events.append((int(frame), self._order, msg))
            self._order += 1

    def render(self, frames: int) -> np.ndarray:
        """The next ``frames`` samples (from one thread: the voices are its own)."""
        with self._lock:
            # only the hand-over under the lock: the scheduler's (real-time) thread
            # never waits for the synthesis
            begin, end = self.position, self.position + frames
            due = sorted(e for e in self._events if e[0] < end)
            self._events = [e for e in self._events if e[0] >= end]
            self.position = end
        for frame, _, msg in due:
            self._apply(frame, msg)
        out = np.zeros(frames)
        frame_index = np.arange(begin, end)
        keep = []
        release = int(np.ceil(self.voice.release * self.rate))
        for v in self._voices:
            if v.off is not None and v.off + release <= begin:
                continue   # finished before this block
            keep.append(v)
            first = max(v.start, begin)
            if first >= end:
                continue
            t = (frame_index[first - begin:] - v.start) / self.rate
            length = np.inf if v.off is None else (v.off - v.start) / self.rate
            out[first - begin:] += note_samples(v.pitch, v.velocity, t, length, self.rate, self.voice)
        self._voices = keep
        return np.tanh(out).astype(np.float32)   # the offline renderer's soft limit

    def _apply(self, frame: int, msg: mido.Message) -> None:
        if msg.type == "note_on" and msg.velocity > 0:
            key = (msg.channel, msg.note)
            if key in self._held:
                self._held.pop(key).off = frame   # a repeated note ends the one before
            v = _Sounding(msg.note, msg.velocity, frame)
            self._voices.append(v)
            self._held[key] = v
        elif msg.type in ("note_off", "note_on"):
            v = self._held.pop((msg.channel, msg.note), None)
            if v is not None:
                v.off = frame
        elif msg.type == "control_change" and msg.control in (120, 123):
            for key in [k for k in self._held if k[0] == msg.channel]:
                self._held.pop(key).off = frame


class PlayerSink:
    """Raw mono float32 samples to a player program's standard input."""

    def __init__(self, command: list[str]):
        self.process = subprocess.Popen(list(command), stdin=subprocess.PIPE, stdout=subprocess.DEVNULL,
                                        stderr=subprocess.DEVNULL)
        self.alive = True

    def write(self, samples: np.ndarray) -> bool:
        """False once the player has gone (the caller goes on silent)."""
        if not self.alive:
            return False
        try:
            self.process.stdin.write(samples.astype("<f4").tobytes())
            self.process.stdin.flush()
            return True
        except (BrokenPipeError, OSError, ValueError):
            self.alive = False
            return False

    def queued(self) -> int | None:
        """Samples written that the player has not read yet (None when the
        pipe cannot say: the player has gone)."""
        try:
            answer = fcntl.ioctl(self.process.stdin.fileno(), termios.FIONREAD, b"\0\0\0\0")
        except (OSError, ValueError):
            return None
        return struct.unpack("i", answer)[0] // 4

    def kill(self) -> None:
        """Stop the player at once (a write blocked on a player that hangs fails)."""
        self.process.kill()
        self.alive = False

    def close(self) -> None:
        try:
            self.process.stdin.close()
        except (OSError, ValueError):
            pass
        try:
            self.process.wait(timeout=2)
        except subprocess.TimeoutExpired:
            self.process.kill()
            self.process.wait()
        self.alive = False


def player_command(rate: int = 44100, drivers: list[str] | None = None,
                   which: Callable[[str], str | None] = shutil.which) -> list[str] | None:
    """A command that plays raw mono float32 at ``rate`` from its standard
    input on this machine's sound server or device, or None. ``drivers`` are
    the sound systems present (``pipewire``, ``pulseaudio``, ``alsa``)."""
    if drivers is None:
        drivers = audio_drivers()
    r = str(int(rate))
    options = {
        "pipewire": ("pw-cat", ["--playback", "--format", "f32", "--channels", "1", "--rate", r,
                                "--latency", "20ms", "-"]),
        "pulseaudio": ("pacat", ["--playback", "--raw", "--format=float32le", "--channels=1", f"--rate={r}",
                                 "--latency-msec=20"]),
        "alsa": ("aplay", ["-q", "-t", "raw", "-f", "FLOAT_LE", "-c", "1", "-r", r, "--buffer-time=40000", "-"]),
    }
    for driver in drivers:
        if driver in options:
            program, args = options[driver]
            path = which(program)
            if path:
                return [path, *args]
    return None


FOLLOW_WINDOW = 0.5        # s: how often the pipe's fill is looked at
FOLLOW_WINDOWS = 3         # the median of this many windows' lowest fills is followed
FOLLOW_DEADBAND = 0.003    # s: smaller errors are left alone (the card's read bursts)


def fill_correction(lowest: int | None, target: int, rate: int, deadband: float = FOLLOW_DEADBAND) -> float:
    """Seconds to move a live port's time base, from the lowest number of
    samples its player left unread over a window: positive (write later)
    when samples pile up, negative when the player eats into its cushion.
    None or 0 says nothing (a pipe that cannot tell, a reader that takes
    everything at once) and moves nothing."""
    if not lowest:
        return 0.0
    error = (lowest - target) / rate
    return error if abs(error) >= deadband else 0.0


class LiveSynthPort(mido.ports.BaseOutput):
    """A mido output that is the built-in synthesizer playing live.

    ``latency`` is the fixed delay from a message's due time to its place in
    the samples: room for the scheduler's wake-up. Frame ``F`` is rendered
    and written when the clock reaches ``origin + F / rate``, after
    ``preroll`` seconds of silence that fill the player's buffer; the
    player's own buffer adds its latency after that."""

    def __init__(self, sink, rate: int = 44100, latency: float = 0.03, block: int = 256,
                 clock: Callable[[], float] = time.perf_counter, voice: Voice = Voice(),
                 preroll: float = 0.04, synth=None, **kw):
        # ``synth``: another block renderer (``position``, ``render(frames)``) to play: the singing voices
        self.synth = synth if synth is not None else StreamingSynth(rate, voice)
        self.sink = sink
        self.rate = int(rate)
        self.latency = float(latency)
        self.block = int(block)
        self._base = (clock, clock())   # (time base, its time at frame 0): replaced as one
        self._base_lock = threading.Lock()
        self.followed = 0.0             # s the time base has moved to follow the player's clock
        self._fills: collections.deque[float] = collections.deque(maxlen=FOLLOW_WINDOWS)
        self.silent_since: float | None = None
        self.preroll = float(preroll)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="live-synth", daemon=True)
        super().__init__(name="built-in synthesizer", **kw)
        self._thread.start()

    @property
    def clock(self) -> Callable[[], float]:
        return self._base[0]

    def frame_of(self, t: float) -> int:
        _, origin = self._base
        return int(round((t - origin + self.latency) * self.rate))

    def time_of_frame(self, frame: int) -> float:
        """The due time (on this port's clock) of what sounds at ``frame``."""
        _, origin = self._base
        return frame / self.rate + origin - self.latency

    def use_clock(self, clock: Callable[[], float]) -> None:
        """Take ``clock`` (the scheduler's: a show's time, ``time.monotonic``)
        as the time base of :meth:`send_at`, the frames going on without a
        break."""
        with self._base_lock:
            old_clock, old_origin = self._base
            self._base = (clock, clock() - (old_clock() - old_origin))

    def follow(self, lowest: int | None) -> float:
        """Keep ``preroll`` seconds unread in the player's pipe, given the
        lowest count seen over a window: the time base moves by the
        difference, so the frames are written as the card takes them and
        each note still sounds ``latency`` after its due time, on the card.
        The median of the last windows is followed, so one window that a
        paused thread spoilt moves nothing."""
        if not lowest:
            self._fills.clear()            # a reader that takes everything, or a pipe that cannot say
            return 0.0
        self._fills.append(float(lowest))
        if len(self._fills) < FOLLOW_WINDOWS:
            return 0.0
        shift = fill_correction(int(round(statistics.median(self._fills))), int(round(self.preroll * self.rate)),
                                self.rate)
        if shift:
            with self._base_lock:
                clock, origin = self._base
                self._base = (clock, origin + shift)
            self.followed += shift
            # writing ``shift`` later leaves that much less unread from now on
            self._fills = collections.deque((f - shift * self.rate for f in self._fills), maxlen=FOLLOW_WINDOWS)
        return shift

    def send_at(self, msg: mido.Message, when: float) -> None:
        """Sound ``msg`` exactly ``latency`` after ``when`` (its due time on
        this port's clock)."""
        self.synth.schedule(self.frame_of(when), msg.copy())

    def _send(self, msg: mido.Message) -> None:
        self.send_at(msg, self.clock())

    def _run(self) -> None:
        self._write(np.zeros(int(self.preroll * self.rate), dtype=np.float32))
        queued = getattr(self.sink, "queued", lambda: None)
        lowest: int | None = None
        window_end = time.monotonic() + FOLLOW_WINDOW
        while not self._stop.is_set():
            clock, origin = self._base
            ahead = int((clock() - origin) * self.rate) + self.block
            while self.synth.position < ahead and not self._stop.is_set():
                self._write(self.synth.render(self.block))
            unread = queued()
            if unread is not None:
                lowest = unread if lowest is None else min(lowest, unread)
            if time.monotonic() >= window_end:
                self.follow(lowest)
                lowest, window_end = None, time.monotonic() + FOLLOW_WINDOW
            self._stop.wait(self.block / self.rate / 2)

    def _write(self, samples: np.ndarray) -> None:
        if not self.sink.write(samples) and self.silent_since is None:
            self.silent_since = self.clock()   # the player went away: go on without sound

    def _close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2)
        if self._thread.is_alive() and hasattr(self.sink, "kill"):
            self.sink.kill()   # stuck writing to a player that stopped reading
            self._thread.join(timeout=2)
        self.sink.close()
