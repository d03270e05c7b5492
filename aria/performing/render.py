"""``aria render``: a performance offscreen to an MP4 with its accompaniment.

Frame i is the show at time i / fps, a virtual clock: the recorded
conductor's events due by that time go to the conductor, the show steps
(score player, compositing, rigs, clips) and the stage draws it through EGL.
The accompaniment is rendered offline on the clock the same events conduct
(FluidSynth when available, else the built-in synthesizer), the cast's
voices are sung on it (aria.voice) and the mix is muxed in as AAC. With the same score, log, size, fps and seed the frames are identical."""

from __future__ import annotations

import io
import math
import os
import sys
import tempfile
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from aria.intelligence.devices.sources import FileSource, SourceError, open_source
from aria.performing.baton import recording_rule
from aria.performing.encode import MuxedVideoWriter, encode_audio, mux_audio
from aria.intelligence.devices.log import EventFeeder, shifted_to_zero
from aria.performing.production import DEFAULT_LOG, Production, conducted_clock

RATE = 44100
TAIL = 2.0          # seconds rendered after the last note (the piano rings out)


@dataclass
class RenderOptions:
    size: tuple[int, int] = (1280, 720)
    fps: float = 30.0
    seconds: float | None = None          # None: the whole performance (or until the log's conductor stops)
    seed: int = 0
    baton: str = f"log:{DEFAULT_LOG}"
    start_bar: int | None = None
    camera: str | None = None             # None: the performance's camera cues
    samples: int = 0                      # multisampling (0: what a CPU renderer affords)
    melody: bool = False                  # the singers' lines on the synth too
    soundfont: str | None = None
    audio: bool = True
    preset: str = "superfast"
    crf: int = 23
    voices: bool = True                   # the cast's singing voices in the mix
    stems: str | None = None              # a folder for each singer's voice and the accompaniment as WAVs
    vmc_out: tuple[str, int] | None = None  # stream every frame as VMC too (aria.broadcast.vmc)
    vmc_profile: str = "bundled"
    recast: tuple[tuple[str, str], ...] = ()   # (role, actor): another actor in a cast member's role
    rasteriser_threads: int | None = 1    # llvmpipe's (LP_NUM_THREADS) unless set; None: llvmpipe's default


@dataclass
class RenderResult:
    path: Path
    frames: int
    seconds: float
    wall: float
    synth: str                     # fluidsynth, builtin or none
    notes: int
    cameras: list[tuple[float, str]] = field(default_factory=list)
    voices: object = None                 # aria.voice.sing.RenderVoices: stems, loudness, warnings
    mouths: list = field(default_factory=list)   # the score player's log: every mouth shape as the video got it

    @property
    def speed(self) -> float:
        return self.seconds / self.wall if self.wall > 0 else math.inf


class Progress:
    """A progress bar with the time left on a stream (stderr): redrawn in
    place on a terminal, a line every tenth otherwise (logs, CI)."""

    def __init__(self, total: int, fps: float, stream=None, width: int = 28):
        self.total = max(1, total)
        self.fps = fps
        self.stream = stream if stream is not None else sys.stderr
        self.width = width
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.began = time.perf_counter()
        self._last = -1.0
        self._tenth = -1

    def line(self, done: int) -> str:
        frac = done / self.total
        elapsed = time.perf_counter() - self.began
        left = elapsed / done * (self.total - done) if done else math.nan
        bar = "#" * int(frac * self.width) + "." * (self.width - int(frac * self.width))
        speed = done / self.fps / elapsed if elapsed > 0 else 0.0
        left_text = "--:--" if math.isnan(left) else f"{int(left) // 60}:{int(left) % 60:02d}"
        return (f"render [{bar}] {frac * 100:5.1f}%  {done / self.fps:6.1f}/{self.total / self.fps:.1f} s  "
                f"{speed:4.2f}x  {left_text} left")

    def update(self, done: int) -> None:
        now = time.perf_counter()
        if self.tty:
            if now - self._last >= 0.25 or done == self.total:
                self._last = now
                self.stream.write("\r" + self.line(done))
                self.stream.flush()
        else:
            tenth = done * 10 // self.total
            if tenth != self._tenth:
                self._tenth = tenth
                self.stream.write(self.line(done) + "\n")
                self.stream.flush()

    def finish(self) -> None:
        if self.tty:
            self.stream.write("\n")
            self.stream.flush()


def open_recording(spec: str):
    """A recorded conductor (``log:FILE`` or ``csv:FILE``): (events, header)."""
    source = open_source(spec)
    if not isinstance(source, FileSource):
        raise SourceError(f"{spec!r} is a live source; aria render needs a recording (log:FILE or csv:FILE)")
    return shifted_to_zero(source.events), source.header


def render_audio(production: Production, clock, seconds: float,
                 options: RenderOptions) -> tuple[np.ndarray, str, int]:
    """The accompaniment on ``clock`` (the one the recording conducts), as
    mono float32 samples covering exactly ``seconds``."""
    from aria.music.fluid import render_best
    from aria.music.synth import accompaniment_messages
    notes = list(production.player.accompaniment_notes)
    if options.melody:
        notes += production.melody_notes()
    notes = [n for n in notes if n.beat >= production.start_beat - 1e-9]
    timed = [(t, m) for t, m in accompaniment_messages(sorted(notes), clock) if t < seconds]
    length = int(round(seconds * RATE))
    if not timed:
        return np.zeros(length, np.float32), "none", 0
    samples, which = render_best(timed, rate=RATE, start=0.0, soundfont=options.soundfont)
    out = np.zeros(length, np.float32)
    n = min(length, len(samples))
    out[:n] = samples[:n]
    peak = float(np.abs(out).max()) if length else 0.0
    if peak > 0.98:
        out *= 0.98 / peak
    return out, which, sum(1 for _, m in timed if m.type == "note_on")


class AudioThread:
    """``render()`` (samples, synth, notes) on a thread, the samples written to
    the WAV ``wav`` and encoded beside it as AAC (``encoded``, .m4a): while the
    frames are drawn, so that the mux at the end only copies streams."""

    def __init__(self, render: Callable[[], tuple[np.ndarray, str, int]], wav: Path):
        from aria.music.synth import write_wav
        self.wav = wav
        self.encoded = wav.with_suffix(".m4a")
        self._result: tuple[str, int] | None = None
        self._error: BaseException | None = None

        def run() -> None:
            try:
                samples, which, notes = render()
                write_wav(self.wav, samples, RATE)
                encode_audio(self.wav, self.encoded)
                self._result = (which, notes)
            except BaseException as exc:       # re-raised by join, in the caller's thread
                self._error = exc
        self._thread = threading.Thread(target=run, name="render-audio", daemon=True)
        self._thread.start()

    def join(self) -> tuple[str, int]:
        """(synth, notes) once the WAV is written and encoded."""
        self._thread.join()
        if self._error is not None:
            raise self._error
        return self._result


def claim_rasteriser_threads(threads: int | None) -> None:
    """``LP_NUM_THREADS`` for llvmpipe, unless the environment already says.
    llvmpipe reads it once, when the process makes its first GL context, so
    this counts in a process that has none yet (``aria render``'s own). One
    thread: the encoder keeps about a core busy, so on two cores a second
    rasteriser thread has no core of its own; in interleaved renders one
    thread used 0.5-2.4 ms less CPU a frame than two (docs/perform.md)."""
    if threads is not None:
        os.environ.setdefault("LP_NUM_THREADS", str(threads))


def duration(production: Production, clock, events) -> float:
    """The whole performance: to the last note and its tail, or, when the
    recording stops conducting first (the music holds), to the last event
    and a short hold."""
    end = clock.time_of(production.end_beat)
    last = events[-1].t if events else 0.0
    if math.isfinite(end):
        return end + TAIL
    return last + TAIL


def render(score: str | Path | None, output: str | Path, options: RenderOptions = RenderOptions(),
           progress: Callable[[int, int], None] | None = None, stream=None) -> RenderResult:
    """Render ``score`` (the default performance when None) to ``output``.
    The rasteriser's thread count is claimed for the render only: the
    environment is as it was afterwards (programs started later, a test's)."""
    before = os.environ.get("LP_NUM_THREADS")
    claim_rasteriser_threads(options.rasteriser_threads)
    try:
        return _render(score, output, options, progress, stream)
    finally:
        if before is None:
            os.environ.pop("LP_NUM_THREADS", None)
        else:
            os.environ["LP_NUM_THREADS"] = before


def _render(score: str | Path | None, output: str | Path, options: RenderOptions,
            progress: Callable[[int, int], None] | None, stream) -> RenderResult:
    from aria.stage.offscreen import OffscreenStage

    began = time.perf_counter()
    events, header = open_recording(options.baton)
    anticipation = header.get("anticipation") if isinstance(header.get("anticipation"), (int, float)) else None
    beat_rule, _ = recording_rule(options.baton, header)     # what the recorded conductor beat
    cameras: list[tuple[float, str]] = []
    production = Production(score, seed=options.seed, fps=options.fps, conducted=True,
                            start_bar=options.start_bar, anticipation=anticipation, beat_rule=beat_rule,
                            on_camera=lambda name, t: cameras.append((t, name)), recast=dict(options.recast))
    # the whole recording conducted at once: the same clock history the frames build
    clock = conducted_clock(events, production.settings, production.start_beat)
    seconds = options.seconds if options.seconds is not None else duration(production, clock, events)
    frames = max(1, int(round(seconds * options.fps)))
    seconds = frames / options.fps
    feeder = EventFeeder(events, production.conductor.handle)
    production.add_feeder(feeder)
    layout = production.layout()
    if options.vmc_out is not None:
        from aria.broadcast.vmc import stream_show
        stream_show(production.show, options.vmc_out, options.vmc_profile)
    names = [c.name for c in layout.cameras]
    if options.camera is not None and options.camera not in names:
        raise KeyError(f"no camera {options.camera!r} (cameras: {', '.join(names)})")
    with tempfile.TemporaryDirectory(prefix="aria-render-") as tmp:
        # The sound (accompaniment and voices) is rendered on a thread while the frames
        # are drawn, and muxed in at the end; its warnings wait until then, after the bar.
        voices: list = []
        warned = io.StringIO()

        def sound_samples() -> tuple[np.ndarray, str, int]:
            from aria.voice.sing import mix_render
            samples, which, notes = render_audio(production, clock, seconds, options)
            samples, sung = mix_render(production, events, samples, seconds, options.fps, options.seed,
                                       options.stems, options.voices, warned)
            voices.append(sung)
            return samples, which, notes

        sound = AudioThread(sound_samples, Path(tmp) / "sound.wav") if options.audio else None
        silent = Path(tmp) / "video.mp4" if sound is not None else Path(output)
        bar = Progress(frames, options.fps, stream) if progress is None else None
        with OffscreenStage(production.actors, size=options.size, layout=layout, samples=options.samples) as stage, \
                MuxedVideoWriter(silent, options.size, options.fps, preset=options.preset,
                                 crf=options.crf, bottom_up=True, pixels="rgb0") as video:
            def step(i: int) -> tuple:
                frame = production.show.step(i / options.fps)
                return frame, options.camera or production.camera

            # A pipeline: while the stage draws and reads back frame i, the show steps
            # frame i + 1; ffmpeg encodes (and flips GL's bottom-up rows) on its own.
            # The pixels are read as GL holds them (RGBA) into the writer's pooled
            # buffers, which go to ffmpeg's pipe as they are.
            stage.submit(*step(0))
            for i in range(frames):
                upcoming = step(i + 1) if i + 1 < frames else None
                video.write(stage.collect_into(video.frame_buffer()), pooled=True)
                if upcoming is not None:
                    stage.submit(*upcoming)
                if bar is not None:
                    bar.update(i + 1)
                else:
                    progress(i + 1, frames)
        if bar is not None:
            bar.finish()
        which, notes = "none", 0
        if sound is not None:
            which, notes = sound.join()
            mux_audio(silent, sound.encoded, output)
            (stream if stream is not None else sys.stderr).write(warned.getvalue())
    return RenderResult(Path(output), frames, seconds, time.perf_counter() - began, which, notes, cameras,
                        voices[0] if voices else None,
                        [e for e in production.player.log if e.kind in ("vowel", "consonant", "rest")])
