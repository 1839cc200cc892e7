"""Video files of rendered frames: H.264 MP4 (streamed to ffmpeg and read back when
closed, so a video cut short by a full disk is an error, never a silent stub), animated
GIF, and the GIF as a TensorBoard image summary."""
from __future__ import annotations

import io
import math
import pathlib
from typing import Sequence

import numpy as np

from mjvar.settings import UsageError


class VideoWriteError(OSError):
    """The video on disk is not the video that was rendered (a full disk, a killed ffmpeg)."""


def check_mp4(path, frames: int) -> None:
    """The MP4 at `path` decodes to `frames` frames, or VideoWriteError: ffmpeg can stop
    writing (disk full) without the writer noticing, leaving an unplayable stub."""
    import imageio_ffmpeg
    try:
        n, _ = imageio_ffmpeg.count_frames_and_secs(str(path))
    except (RuntimeError, OSError, ValueError) as e:
        raise VideoWriteError(f"{path} is not a playable video ({' '.join(str(e).split())[:200]}); "
                              "is the disk full?") from None
    if n != frames:
        raise VideoWriteError(f"{path} holds {n} of the {frames} rendered frames; is the disk full?")


class Mp4Writer:
    """H.264 in yuv420p, which every player reads; frames are streamed to ffmpeg, and the
    file is checked to hold them all when it is closed."""

    def __init__(self, path: pathlib.Path, fps: float):
        import imageio.v2 as imageio
        self.path, self.frames, self._closed = pathlib.Path(path), 0, False
        self._w = imageio.get_writer(path, format="FFMPEG", mode="I", fps=fps, codec="libx264",
                                     pixelformat="yuv420p", quality=8, macro_block_size=1,
                                     ffmpeg_log_level="error")

    def append(self, frame: np.ndarray) -> None:
        self._w.append_data(frame)
        self.frames += 1

    def close(self, check: bool = True) -> None:
        if self._closed:
            return
        self._closed = True
        self._w.close()
        if check:
            check_mp4(self.path, self.frames)


class GifEncoder:
    """An endlessly looping animated GIF, built frame by frame.

    Each frame is palettised (median cut, 256 colours) as it arrives, so a long clip holds
    a third of its RGB size. GIF delays are whole centiseconds and players slow down
    delays under 0.02 s, so playback is at most 50 frames/s (a 60.6 frames/s clip plays
    at 0.83x). Pillow merges identical consecutive frames into one longer frame.
    fast: palettise with Pillow's fast octree instead (about 10x quicker, slightly coarser
    colours; the training's clips use it).
    """

    def __init__(self, fast: bool = False):
        from PIL import Image
        self._images = []
        self._method = Image.Quantize.FASTOCTREE if fast else Image.Quantize.MEDIANCUT

    def append(self, frame: np.ndarray) -> None:
        from PIL import Image
        self._images.append(Image.fromarray(frame).quantize(256, method=self._method))

    def to_bytes(self, fps: float) -> bytes:
        if not self._images:
            raise ValueError("a GIF needs at least one frame")
        out = io.BytesIO()
        first, *rest = self._images
        first.save(out, format="GIF", save_all=True, append_images=rest, loop=0,
                   duration=max(20.0, 1000.0 / fps))
        return out.getvalue()


def gif_bytes(frames: Sequence[np.ndarray], fps: float) -> bytes:
    """Frames [T, H, W, 3] uint8 as an animated GIF (see :class:`GifEncoder`)."""
    gif = GifEncoder()
    for frame in frames:
        gif.append(np.ascontiguousarray(frame))
    return gif.to_bytes(fps)


def check_fps(fps) -> float:
    if isinstance(fps, bool) or not isinstance(fps, (int, float, np.floating)) \
            or not math.isfinite(fps) or fps <= 0:
        raise UsageError(f"fps={fps!r} is not allowed: it must be a finite number > 0")
    return float(fps)


def write_video(frames, path, fps: float) -> pathlib.Path:
    """Write frames [T, H, W, 3] uint8 to `path`: H.264 MP4 for .mp4, animated GIF for .gif."""
    path = pathlib.Path(path)
    fps = check_fps(fps)
    frames = np.asarray(frames)
    if frames.ndim != 4 or frames.shape[-1] != 3 or frames.dtype != np.uint8 or len(frames) == 0:
        raise ValueError(f"frames must be a non-empty uint8 array [T, H, W, 3], got "
                         f"{frames.dtype} {frames.shape}")
    path.parent.mkdir(parents=True, exist_ok=True)
    if path.suffix.lower() == ".gif":
        path.write_bytes(gif_bytes(frames, fps))
    elif path.suffix.lower() == ".mp4":
        if frames.shape[1] % 2 or frames.shape[2] % 2:
            raise ValueError(f"MP4 frames need even height and width, got {frames.shape[1:3]}")
        writer = Mp4Writer(path, fps)
        try:
            for frame in frames:
                writer.append(frame)
        except BaseException:
            writer.close(check=False)
            raise
        writer.close()
    else:
        raise ValueError(f"video path {path} must end in .mp4 or .gif")
    return path


def add_gif(writer, tag: str, gif: bytes, width: int, height: int, global_step: int = 0) -> None:
    """Add an animated GIF to the TensorBoard event file `writer` (tensorboard's
    EventFileWriter) as the record SummaryWriter.add_video writes: an image summary
    holding a GIF. add_video itself needs moviepy, and moviepy<2 at that (it imports
    moviepy.editor); building the same record from our own GIF avoids both, and
    tensorboard's own writer needs no torch."""
    import time
    from tensorboard.compat.proto.event_pb2 import Event
    from tensorboard.compat.proto.summary_pb2 import Summary
    image = Summary.Image(height=height, width=width, colorspace=3, encoded_image_string=gif)
    writer.add_event(Event(wall_time=time.time(), step=int(global_step),
                           summary=Summary(value=[Summary.Value(tag=tag, image=image)])))


def add_video_to_tensorboard(tb_dir, tag: str, gif: bytes, width: int, height: int,
                             global_step: int = 0) -> None:
    """:func:`add_gif` into a new event file in `tb_dir`."""
    from tensorboard.summary.writer.event_file_writer import EventFileWriter
    writer = EventFileWriter(str(tb_dir))
    try:
        add_gif(writer, tag, gif, width, height, global_step)
    finally:
        writer.close()
