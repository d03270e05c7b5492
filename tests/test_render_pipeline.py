"""``aria render``'s frame path: pixels read back as GL holds them (RGBA,
bottom row first) into the video writer's pooled buffers, and piped to
ffmpeg as ``rgb0``: the same pictures as RGB images handed over one by one."""

from __future__ import annotations

import os

import numpy as np
import pytest

from aria.performing.encode import EncodeError, MuxedVideoWriter, read_frames
from aria.show import Show
from aria.stage.offscreen import OffscreenStage


def test_rgba_reads_into_pooled_buffers_encode_the_same_video(ctx, giggio, tmp_path):
    show_a, show_b = Show([giggio], seed=3), Show([giggio], seed=3)
    size = (160, 120)
    with OffscreenStage([giggio], size=size, samples=0, ctx=ctx) as stage:
        with MuxedVideoWriter(tmp_path / "rgb.mp4", size, fps=30) as video:
            rgb = [stage.render(show_a.step(i / 30)) for i in range(8)]
            for image in rgb:
                video.write(image)
        buffers = set()
        with MuxedVideoWriter(tmp_path / "rgb0.mp4", size, fps=30, bottom_up=True, pixels="rgb0") as video:
            for i in range(8):
                stage.submit(show_b.step(i / 30))
                out = video.frame_buffer()
                buffers.add(id(out))
                image = stage.collect_into(out)
                assert image is out and image.shape == (120, 160, 4)
                np.testing.assert_array_equal(image[::-1, :, :3], rgb[i])     # bottom row first, RGB then a byte
                video.write(image, pooled=True)
    assert len(buffers) <= 5, "the pool holds the queue's frames, one in the pipe and one being filled"
    np.testing.assert_array_equal(read_frames(tmp_path / "rgb.mp4", size), read_frames(tmp_path / "rgb0.mp4", size))
    assert not np.array_equal(rgb[0], rgb[7]), "the face moved"


def test_frames_must_have_the_writers_channels(tmp_path):
    with MuxedVideoWriter(tmp_path / "a.mp4", (16, 8), fps=30, pixels="rgb0") as video:
        assert video.frame_buffer().shape == (8, 16, 4)
        with pytest.raises(ValueError, match="16x8x3"):
            video.write(np.zeros((8, 16, 3), np.uint8))
        video.write(np.zeros((8, 16, 4), np.uint8))
    with pytest.raises(ValueError, match="rgb24, rgb0"):
        MuxedVideoWriter(tmp_path / "b.mp4", (16, 8), fps=30, pixels="yuv420p")


def test_a_writer_whose_ffmpeg_died_says_so_instead_of_waiting_for_buffers(tmp_path):
    video = MuxedVideoWriter(tmp_path / "c.mp4", (16, 8), fps=30, pixels="rgb0")
    video._proc.kill()
    video._proc.wait()
    with pytest.raises(EncodeError):
        for _ in range(20):       # more than the pool holds: the dead pipe must surface, not block
            video.write(video.frame_buffer(), pooled=True)
    video.abort()


def test_the_render_asks_llvmpipe_for_one_thread_unless_told(monkeypatch):
    from aria.performing.render import claim_rasteriser_threads
    monkeypatch.delenv("LP_NUM_THREADS", raising=False)
    claim_rasteriser_threads(None)
    assert "LP_NUM_THREADS" not in os.environ
    claim_rasteriser_threads(1)
    assert os.environ["LP_NUM_THREADS"] == "1"
    monkeypatch.setenv("LP_NUM_THREADS", "4")
    claim_rasteriser_threads(1)
    assert os.environ["LP_NUM_THREADS"] == "4", "the user's setting stands"


def test_a_render_leaves_the_environment_as_it_found_it(monkeypatch, tmp_path):
    """The one-thread claim is the render's own: after it (done, or failed
    on a missing log) the process's environment, and every program it
    starts later (a test's ``aria perform``, another render told
    ``rasteriser_threads=None``), is as before; it kept LP_NUM_THREADS=1."""
    from aria.errors import FileError
    from aria.performing.render import RenderOptions, render
    monkeypatch.delenv("LP_NUM_THREADS", raising=False)
    with pytest.raises(FileError):
        render(None, tmp_path / "a.mp4", RenderOptions(baton=f"log:{tmp_path / 'missing.jsonl'}"))
    assert "LP_NUM_THREADS" not in os.environ
    seen = []
    result = render(None, tmp_path / "b.mp4", RenderOptions(size=(64, 36), seconds=0.2, audio=False),
                    progress=lambda i, n: seen.append(os.environ.get("LP_NUM_THREADS")))
    assert result.frames == 6 and seen[0] == "1", "the claim stands while the render draws"
    assert "LP_NUM_THREADS" not in os.environ
    monkeypatch.setenv("LP_NUM_THREADS", "3")
    with pytest.raises(FileError):
        render(None, tmp_path / "c.mp4", RenderOptions(baton=f"log:{tmp_path / 'missing.jsonl'}"))
    assert os.environ["LP_NUM_THREADS"] == "3"


def test_an_aborted_writer_lets_its_thread_and_pipe_go(tmp_path):
    """An interrupted render aborts its writer while frames wait in the
    queue (ffmpeg behind): the writer's thread ends and the pipe is closed.
    The end-of-frames mark was dropped when the queue was full, so the
    thread, once it had drained the queue, waited for ever (1 abort in 3
    here), holding the pipe and the frame buffers."""
    import signal
    for round_ in range(8):
        video = MuxedVideoWriter(tmp_path / f"d{round_}.mp4", (1920, 1080), fps=30, pixels="rgb0")
        os.kill(video._proc.pid, signal.SIGSTOP)          # ffmpeg stops reading: the queue fills
        for _ in range(4):                                  # one in the pipe, three queued
            video.write(video.frame_buffer(), pooled=True)
        video.abort()
        video._thread.join(5.0)
        assert not video._thread.is_alive() and video._proc.stdin.closed, round_


def _chatty_ffmpeg(tmp_path, code: int):
    """A stand-in for ffmpeg that writes 1 MB of warnings to stderr before it
    reads its frames (more than a pipe holds), then its last word, and exits ``code``."""
    import sys
    script = tmp_path / "ffmpeg"
    script.write_text(f"#!{sys.executable}\n"
                      "import sys\n"
                      "for i in range(16384):\n"
                      "    sys.stderr.write(f'[warning] frame {i:6d}: ' + 'x' * 40 + '\\n')\n"
                      "sys.stderr.flush()\n"
                      "frames = sys.stdin.buffer.read()\n"
                      f"sys.stderr.write(f'read {{len(frames)}} bytes; exit {code}\\n')\n"
                      f"sys.exit({code})\n")
    script.chmod(0o755)
    return str(script)


def _write_in_a_thread(tmp_path, frames: int):
    """The writer fed ``frames`` frames and closed, in a thread; (thread, outcome)."""
    import threading
    outcome: dict = {}
    video = MuxedVideoWriter(tmp_path / "d.mp4", (16, 8), fps=30, pixels="rgb0")

    def feed() -> None:
        try:
            for _ in range(frames):
                video.write(video.frame_buffer(), pooled=True)
            video.close()
            outcome["done"] = True
        except EncodeError as exc:
            outcome["error"] = str(exc)
    thread = threading.Thread(target=feed, daemon=True)
    thread.start()
    thread.join(timeout=60.0)       # not a timing: a writer that never drains ffmpeg's stderr hangs for ever
    if thread.is_alive():
        video._proc.kill()
    return thread, outcome


def test_an_ffmpeg_that_writes_megabytes_to_stderr_does_not_hang_the_render(tmp_path, monkeypatch):
    monkeypatch.setattr("aria.performing.encode.ffmpeg_exe", lambda: _chatty_ffmpeg(tmp_path, 0))
    thread, outcome = _write_in_a_thread(tmp_path, 30)
    assert not thread.is_alive(), "the writer hung on ffmpeg's full stderr pipe"
    assert outcome == {"done": True}


def test_a_failing_ffmpeg_reports_its_last_messages(tmp_path, monkeypatch):
    monkeypatch.setattr("aria.performing.encode.ffmpeg_exe", lambda: _chatty_ffmpeg(tmp_path, 3))
    thread, outcome = _write_in_a_thread(tmp_path, 30)
    assert not thread.is_alive()
    message = outcome["error"]
    assert message.startswith("ffmpeg failed (3): ") and message.endswith(f"read {30 * 16 * 8 * 4} bytes; exit 3")
    assert len(message) <= 8192 + 100, "the last few KB, not the megabyte"
    assert "[warning] frame  16383" in message and "[warning] frame      0" not in message
    assert message.partition(": ")[2].startswith("[warning] frame"), "from a whole line"
