"""Animations from frame sequences: MP4 (H.264, yuv420p) and GIF, through the ffmpeg
binary that imageio-ffmpeg bundles (no system ffmpeg needed).

yuv420p stores colour at half resolution in both directions, so H.264 in that pixel
format (the only one every browser and player decodes) needs even width and height:
an odd frame is padded by one row/column repeating its edge, never resampled. GIFs
get a palette computed from all frames (``palettegen``/``paletteuse``) rather than
a fixed web palette, which keeps smooth colormaps free of banding as far as 256
colours allow. Output is written to a temporary name and renamed when complete.
"""
from __future__ import annotations

import os
import re
import subprocess
from pathlib import Path
from typing import Literal, Sequence

import numpy as np

from ._frames import append_below, draw_label, read_frame

__all__ = ["write_animation", "pad_even", "probe"]

Format = Literal["mp4", "gif"]


def pad_even(rgb: np.ndarray) -> np.ndarray:
    """Pad a frame to even height and width by repeating the last row/column.

    H.264 with yuv420p needs even sizes.

    Parameters
    ----------
    rgb : numpy.ndarray, shape (h, w, 3)
        The frame, any dtype.

    Returns
    -------
    numpy.ndarray, shape (h + h % 2, w + w % 2, 3)
        ``rgb`` itself when both are already even.
    """
    h, w = rgb.shape[:2]
    if h % 2 == 0 and w % 2 == 0:
        return rgb
    return np.pad(rgb, ((0, h % 2), (0, w % 2), (0, 0)), mode="edge")


def _frames(paths, labels, background, legend=None):
    from tqdm import tqdm
    first = None
    for i, path in enumerate(tqdm(paths, desc="frames", unit="frame", mininterval=1.0)):
        rgb = read_frame(path, background=background)
        if first is None:
            first = rgb.shape
        elif rgb.shape != first:
            raise ValueError(f"frame {str(path)!r} has size {rgb.shape[1]}x{rgb.shape[0]}; "
                             f"expected {first[1]}x{first[0]} like the first frame {str(paths[0])!r}")
        if labels is not None and labels[i]:
            rgb = draw_label(rgb, labels[i])
        if legend is not None:
            rgb = append_below(rgb, legend)
        yield rgb


def write_animation(frames: Sequence[str | os.PathLike], path: str | os.PathLike, *,
                    fps: float = 4.0, labels: Sequence[str] | None = None,
                    format: Format | None = None, crf: int = 18,
                    background=(0, 0, 0), metadata: dict | None = None,
                    legend: str | os.PathLike | None = None) -> Path:
    """Encode a sequence of image files as an MP4 or GIF.

    Parameters
    ----------
    frames : sequence of path
        Image files (PNG), all of one size, in display order.
    path : path
        The output; ``format`` defaults to its suffix (``.mp4`` or ``.gif``).
    fps : float
        Frames per second (> 0).
    labels : sequence of str, optional
        Text burnt into the top-left of each frame (one per frame; ``''`` for none).
    format : {'mp4', 'gif'}, optional
    crf : int
        H.264 constant rate factor, 0 (lossless) to 51.
    background : (r, g, b)
        sRGB 8-bit colour under transparent pixels.
    metadata : dict, optional
        Written into the MP4 ``comment`` tag (as ``key=value; ...``).
    legend : path, optional
        An image (the scene's legends, ``volpipe workflow legend``) appended below every
        frame, resized to the frame width.

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    import imageio_ffmpeg
    from .io._common import atomic_path

    path = Path(path)
    fmt = format or path.suffix.lstrip(".").lower()
    if fmt not in ("mp4", "gif"):
        raise ValueError(f"animation {str(path)!r}: format {fmt!r} not supported; expected 'mp4' or 'gif'")
    frames = [Path(f) for f in frames]
    if not frames:
        raise ValueError(f"animation {str(path)!r}: no frames given")
    if labels is not None and len(labels) != len(frames):
        raise ValueError(f"animation {str(path)!r}: {len(labels)} labels for {len(frames)} frames; "
                         "expected one label per frame")
    if not (np.isfinite(fps) and fps > 0):
        raise ValueError(f"animation {str(path)!r}: fps {fps!r}; expected a number > 0")
    if not 0 <= int(crf) <= 51:
        raise ValueError(f"animation {str(path)!r}: crf {crf!r}; expected 0..51")

    ffmpeg = imageio_ffmpeg.get_ffmpeg_exe()
    strip = read_frame(legend) if legend is not None else None
    gen = _frames(frames, labels, background, strip)
    first = pad_even(next(gen))
    h, w = first.shape[:2]
    comment = "; ".join(f"{k}={v}" for k, v in (metadata or {}).items())
    head = [ffmpeg, "-hide_banner", "-loglevel", "error", "-y", "-f", "rawvideo",
            "-pix_fmt", "rgb24", "-s", f"{w}x{h}", "-r", f"{fps}", "-i", "-"]
    with atomic_path(path) as tmp:
        if fmt == "mp4":
            cmd = head + ["-c:v", "libx264", "-pix_fmt", "yuv420p", "-crf", str(int(crf)),
                          "-preset", "medium", "-movflags", "+faststart",
                          "-metadata", f"comment={comment}", "-f", "mp4", str(tmp)]
        else:
            cmd = head + ["-filter_complex",
                          "[0:v]split[a][b];[a]palettegen=stats_mode=full[p];"
                          "[b][p]paletteuse=dither=sierra2_4a",
                          "-loop", "0", "-f", "gif", str(tmp)]
        proc = subprocess.Popen(cmd, stdin=subprocess.PIPE, stderr=subprocess.PIPE)
        try:
            proc.stdin.write(first.tobytes())
            for rgb in gen:
                proc.stdin.write(pad_even(rgb).tobytes())
            proc.stdin.close()
        except BrokenPipeError:
            pass
        except BaseException:
            proc.kill()
            proc.wait()
            raise
        err = proc.stderr.read().decode(errors="replace")
        if proc.wait() != 0:
            raise RuntimeError(f"ffmpeg failed writing {str(path)!r} (exit {proc.returncode}): {err.strip()}")
        os.chmod(tmp, 0o644)  # mkstemp makes 0600 files; outputs are ordinary files
    return path


def probe(path: str | os.PathLike) -> dict:
    """Size, frame count, fps and codec of a video, decoded with the bundled ffmpeg.

    Parameters
    ----------
    path : path-like
        An MP4 or GIF (a GIF's frames and rate are read with Pillow).

    Returns
    -------
    dict
        ``{'width', 'height', 'frames', 'fps', 'codec', 'pix_fmt'}``: size in pixels, frames
        per second.
    """
    import imageio_ffmpeg
    reader = imageio_ffmpeg.read_frames(str(path))
    meta = next(reader)
    n = sum(1 for _ in reader)
    reader.close()
    w, h = meta["size"]
    codec = meta.get("codec", "")
    if str(path).lower().endswith(".gif"):
        # ffmpeg decodes a GIF at a constant output rate (frames repeated); count the
        # GIF's own frames instead.
        from PIL import Image
        with Image.open(path) as im:
            n = im.n_frames
            fps = 1000.0 / im.info["duration"] if im.info.get("duration") else float(meta.get("fps", 0.0))
        return {"width": int(w), "height": int(h), "frames": n, "fps": fps, "codec": "gif",
                "pix_fmt": "pal8"}
    return {"width": int(w), "height": int(h), "frames": n, "fps": float(meta.get("fps", 0.0)),
            "codec": re.split(r"[ ,]", codec)[0] if codec else "", "pix_fmt": meta.get("pix_fmt", "")}
