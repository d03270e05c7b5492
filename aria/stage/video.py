"""Streams rendered frames to an MP4 file (H.264 through imageio-ffmpeg's
bundled ffmpeg), one frame at a time, so a long performance never sits in
memory."""

from __future__ import annotations

from pathlib import Path

import imageio_ffmpeg
import numpy as np


class FrameWriter:
    """``with FrameWriter("out.mp4", (w, h), fps=30) as video: video.write(image)``.

    Images are (h, w, 3) uint8, top row first (what :class:`OffscreenStage`
    returns). Even sizes are required by H.264's 4:2:0 colour."""

    def __init__(self, path: str | Path, size: tuple[int, int], fps: float = 30.0, quality: int = 7,
                 audio_path: str | Path | None = None):
        w, h = size
        if w % 2 or h % 2:
            raise ValueError(f"video size must be even, not {w}×{h}")
        self.path = Path(path)
        self.size = (w, h)
        self.frames = 0
        self._writer = imageio_ffmpeg.write_frames(
            str(self.path), (w, h), fps=fps, codec="libx264", quality=quality, pix_fmt_out="yuv420p",
            macro_block_size=2, audio_path=str(audio_path) if audio_path else None,
            ffmpeg_log_level="error")
        self._writer.send(None)   # start ffmpeg

    def write(self, image: np.ndarray) -> None:
        h, w = image.shape[:2]
        if (w, h) != self.size or image.ndim != 3 or image.shape[2] != 3:
            raise ValueError(f"frame is {w}×{h}×{image.shape[2] if image.ndim == 3 else 1}, "
                             f"the video is {self.size[0]}×{self.size[1]}×3")
        self._writer.send(np.ascontiguousarray(image, dtype=np.uint8))
        self.frames += 1

    def close(self) -> None:
        if self._writer is not None:
            self._writer.close()
            self._writer = None

    def __enter__(self) -> "FrameWriter":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
