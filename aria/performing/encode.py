"""Video with sound through the ffmpeg binary that imageio-ffmpeg ships:
raw RGB frames on a pipe, a WAV beside it, one MP4 out (H.264 + AAC) in a
single pass. A writer thread keeps the pipe busy while the next frame is
drawn, so encoding overlaps rendering; a pool of frame buffers lets the
renderer read pixels straight into memory the pipe is fed from."""

from __future__ import annotations

import fcntl
import queue
import re
import subprocess
import threading
from pathlib import Path

import imageio_ffmpeg
import numpy as np


class EncodeError(RuntimeError):
    pass


# Bytes per pixel of the raw formats the writer takes. rgb0 is what a GL
# renderer reads back without converting (RGBA, the fourth byte ignored): on
# llvmpipe an RGB read costs ~1.4 ms a 1280x720 frame, an RGBA read ~0.1 ms,
# and ffmpeg's conversion to yuv420p gives the same picture from either.
PIXEL_BYTES = {"rgb24": 3, "rgb0": 4}
PIPE_BYTES = 1 << 20        # the pipe to ffmpeg (Linux's unprivileged maximum; 64 KiB by default)
STDERR_KEPT = 8192          # bytes of ffmpeg's last messages kept for an error (its reason comes last)


class StderrTail:
    """A child's stderr read to its end in a thread of its own, its last
    ``keep`` bytes kept: a program that writes more than a pipe holds (64
    KiB: ffmpeg warning on every frame) would otherwise block on it, and
    stop reading the frames written to it, for ever."""

    def __init__(self, stream, keep: int = STDERR_KEPT):
        self._stream = stream
        self._keep = keep
        self._tail = bytearray()
        self._cut = False           # the first messages were dropped
        self._lock = threading.Lock()
        self._thread = threading.Thread(target=self._drain, name="ffmpeg-stderr", daemon=True)
        self._thread.start()

    def _drain(self) -> None:
        try:
            while chunk := self._stream.read1(65536):
                with self._lock:
                    self._tail += chunk
                    if len(self._tail) > self._keep:
                        del self._tail[:-self._keep]
                        self._cut = True
        except (OSError, ValueError):        # closed under us: what was read stays
            pass

    def text(self, wait: float = 5.0) -> str:
        """The last messages, once the stream has ended (the program exited)
        or after ``wait`` seconds (it is still running: what it said so far)."""
        self._thread.join(timeout=wait)
        with self._lock:
            tail, cut = bytes(self._tail), self._cut
        if cut:             # from the first whole line kept
            tail = tail.partition(b"\n")[2] or tail
        return tail.decode("utf-8", "replace").strip()


def ffmpeg_exe() -> str:
    return imageio_ffmpeg.get_ffmpeg_exe()


class MuxedVideoWriter:
    """``with MuxedVideoWriter(path, (w, h), fps, audio=wav) as out: out.write(image)``.

    ``preset``, ``crf`` and ``threads`` are libx264's: ``superfast``, 23 and
    one thread by default — a good picture at a fraction of the default
    preset's time, and one encoder thread leaves the other core to the
    rasteriser (on two cores more x264 threads made the whole render slower).
    Images are (h, w, 3) uint8, top row first; sizes must be even (4:2:0)."""

    def __init__(self, path: str | Path, size: tuple[int, int], fps: float, audio: str | Path | None = None,
                 preset: str = "superfast", crf: int = 23, audio_bitrate: str = "128k", threads: int = 1,
                 bottom_up: bool = False, tune: str | None = None, pixels: str = "rgb24"):
        """``bottom_up``: frames come as OpenGL reads them, bottom row first
        (ffmpeg flips them, sparing a copy of every frame here). ``pixels``:
        ``rgb24`` takes (h, w, 3) images, ``rgb0`` (h, w, 4) ones whose
        fourth byte is ignored (what GL reads back as RGBA without a conversion)."""
        w, h = size
        if w % 2 or h % 2:
            raise ValueError(f"video size must be even, not {w}x{h}")
        if pixels not in PIXEL_BYTES:
            raise ValueError(f"pixels must be one of {', '.join(PIXEL_BYTES)}, not {pixels!r}")
        self.path = Path(path)
        self.size = (w, h)
        self.pixels = pixels
        self.channels = PIXEL_BYTES[pixels]
        self.frames = 0
        cmd = [ffmpeg_exe(), "-y", "-hide_banner", "-loglevel", "error",
               "-f", "rawvideo", "-pix_fmt", pixels, "-s", f"{w}x{h}", "-r", f"{fps:g}", "-i", "-"]
        if audio is not None:
            cmd += ["-i", str(audio), "-map", "0:v:0", "-map", "1:a:0", "-c:a", "aac", "-b:a", audio_bitrate]
        else:
            cmd += ["-an"]
        if bottom_up:
            cmd += ["-vf", "vflip"]
        self.bottom_up = bottom_up
        cmd += ["-c:v", "libx264", "-preset", preset, "-crf", str(crf), "-pix_fmt", "yuv420p"]
        if tune:
            cmd += ["-tune", tune]
        cmd += [
                "-threads", str(threads), "-movflags", "+faststart", str(self.path)]
        self._proc = subprocess.Popen(cmd, stdin=subprocess.PIPE, stderr=subprocess.PIPE)
        self._messages = StderrTail(self._proc.stderr)
        widen_pipe(self._proc.stdin)
        self._queue: queue.Queue[tuple[np.ndarray, bool] | None] = queue.Queue(maxsize=3)
        # Buffers of the pool (frame_buffer) come back here once their frame is in the pipe.
        self._free: queue.Queue[np.ndarray] = queue.Queue()
        self._pooled = 0
        self._error: BaseException | None = None
        self._thread = threading.Thread(target=self._pump, name="video-encoder", daemon=True)
        self._thread.start()

    def _pump(self) -> None:
        assert self._proc.stdin is not None
        while True:
            item = self._queue.get()
            if item is None:
                break
            data, pooled = item
            try:
                if self._error is None:     # after an error the queue is drained, so write never blocks
                    self._proc.stdin.write(memoryview(data).cast("B"))
            except (BrokenPipeError, OSError) as exc:
                self._error = exc
            finally:
                if pooled:
                    self._free.put(data)
        try:
            self._proc.stdin.close()
        except OSError:
            pass

    def frame_buffer(self) -> np.ndarray:
        """An (h, w, channels) uint8 buffer to fill and hand to :meth:`write`,
        from a pool: it comes back to the pool once its frame is in the pipe,
        so the pixels go from the renderer to ffmpeg with no copy here. Waits
        while every buffer is in flight (the queue's three, one being written
        to the pipe, one being filled)."""
        try:
            return self._free.get_nowait()
        except queue.Empty:
            if self._pooled < self._queue.maxsize + 2:
                self._pooled += 1
                w, h = self.size
                return np.empty((h, w, self.channels), np.uint8)
        while True:
            try:
                return self._free.get(timeout=0.5)
            except queue.Empty:
                if self._error is not None or not self._thread.is_alive():
                    raise EncodeError(f"ffmpeg stopped: {self._stderr()}") from None

    def write(self, image: np.ndarray, pooled: bool = False) -> None:
        """One frame, (h, w, channels) uint8, top row first (bottom row first
        with ``bottom_up``). The array must not change afterwards (it is sent
        as is, from the writer thread): the stage returns a fresh one every
        frame. ``pooled``: ``image`` came from :meth:`frame_buffer` and goes back to its pool."""
        h, w = image.shape[:2]
        if (w, h) != self.size or image.ndim != 3 or image.shape[2] != self.channels:
            raise ValueError(f"frame is {w}x{h}x{image.shape[2] if image.ndim == 3 else 1}, "
                             f"the video is {self.size[0]}x{self.size[1]}x{self.channels}")
        if self._error is not None:
            raise EncodeError(f"ffmpeg stopped: {self._stderr()}")
        data = np.ascontiguousarray(image, dtype=np.uint8)      # no copy when it already is
        self._queue.put((data, pooled and data is image))
        self.frames += 1

    def _stderr(self) -> str:
        return self._messages.text()

    def close(self) -> None:
        if self._thread.is_alive():
            self._queue.put(None)
            self._thread.join()
        code = self._proc.wait()
        if code != 0 or self._error is not None:
            raise EncodeError(f"ffmpeg failed ({code}): {self._stderr() or self._error}")

    def abort(self) -> None:
        """Stop without finishing the file (an interrupted render)."""
        self._proc.kill()
        self._proc.wait()
        # The end mark waits for room: with ffmpeg gone every write fails at once and the
        # thread drains the queue without writing (dropped when full, the thread waited for ever).
        try:
            self._queue.put(None, timeout=10.0)
        except queue.Full:
            pass
        self._thread.join(timeout=10.0)

    def __enter__(self) -> "MuxedVideoWriter":
        return self

    def __exit__(self, exc_type, *exc) -> None:
        if exc_type is None:
            self.close()
        else:
            self.abort()


def widen_pipe(pipe) -> None:
    """Give the pipe to ffmpeg :data:`PIPE_BYTES` where the system allows it
    (Linux): a frame of several MB then crosses in a few writes, not one per 64 KiB."""
    try:
        fcntl.fcntl(pipe.fileno(), getattr(fcntl, "F_SETPIPE_SZ", 1031), PIPE_BYTES)
    except (OSError, ValueError, AttributeError):
        pass


def encode_audio(audio: str | Path, output: str | Path, audio_bitrate: str = "128k") -> None:
    """``audio`` (a WAV) encoded as AAC into ``output`` (.m4a): done while the
    frames are drawn, it leaves :func:`mux_audio` only streams to copy."""
    done = subprocess.run([ffmpeg_exe(), "-y", "-hide_banner", "-loglevel", "error", "-i", str(audio),
                           "-c:a", "aac", "-b:a", audio_bitrate, str(output)], capture_output=True, text=True)
    if done.returncode != 0:
        raise EncodeError(f"ffmpeg could not encode the sound ({done.returncode}): {done.stderr.strip()}")


def mux_audio(video: str | Path, audio: str | Path, output: str | Path) -> None:
    """``video``'s stream and ``audio`` (AAC already: :func:`encode_audio`),
    both copied as they are, into ``output``."""
    sound = ["-c:a", "copy"]
    done = subprocess.run([ffmpeg_exe(), "-y", "-hide_banner", "-loglevel", "error", "-i", str(video),
                           "-i", str(audio), "-map", "0:v:0", "-map", "1:a:0", "-c:v", "copy", *sound,
                           "-movflags", "+faststart", str(output)],
                          capture_output=True, text=True)
    if done.returncode != 0:
        raise EncodeError(f"ffmpeg could not mux the sound ({done.returncode}): {done.stderr.strip()}")


_STREAM = re.compile(r"Stream #\d+:\d+(?:\[\w+\])?(?:\(\w+\))?: (Video|Audio): (\w+)")


def probe(path: str | Path) -> dict:
    """What the ffmpeg binary says about a media file: its streams (kind,
    codec) and the number of video frames (decoded, exact)."""
    path = str(path)
    info = subprocess.run([ffmpeg_exe(), "-hide_banner", "-i", path], capture_output=True, text=True)
    streams = [{"kind": kind.lower(), "codec": codec} for kind, codec in _STREAM.findall(info.stderr)]
    count = subprocess.run([ffmpeg_exe(), "-hide_banner", "-i", path, "-map", "0:v:0", "-f", "null", "-"],
                           capture_output=True, text=True)
    frames = [int(m) for m in re.findall(r"frame=\s*(\d+)", count.stderr)]
    duration = re.search(r"Duration: (\d+):(\d+):([\d.]+)", info.stderr)
    seconds = (int(duration.group(1)) * 3600 + int(duration.group(2)) * 60 + float(duration.group(3))
               if duration else None)
    return {"streams": streams, "frames": frames[-1] if frames else 0, "duration": seconds}


def read_frames(path: str | Path, size: tuple[int, int]) -> np.ndarray:
    """Every frame of a video, decoded to (n, h, w, 3) uint8 (tests, tools)."""
    w, h = size
    out = subprocess.run([ffmpeg_exe(), "-hide_banner", "-loglevel", "error", "-i", str(path),
                          "-f", "rawvideo", "-pix_fmt", "rgb24", "-"], capture_output=True, check=True)
    return np.frombuffer(out.stdout, np.uint8).reshape(-1, h, w, 3)
