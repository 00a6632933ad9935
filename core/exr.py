"""Reading and writing float EXR images for Firmament's tables (LUTs, star maps, probe caches).

The one non-numpy import of core/, loaded lazily: the PyPI OpenEXR bindings, which the extension
bundles as wheels for every platform. Arrays are (height, width, channels) float32 with row 0 at
the BOTTOM, Blender's image convention (EXR files store the top row first, so rows are flipped
on the way in and out). Writes are atomic (temporary file + os.replace).
"""
import os
import tempfile

import numpy as np


def write_rgb(path, image, half=False, atomic=True):
    """Write an (H, W, 3) array as an RGB EXR (float32, or half with half=True), ZIP-compressed.

    atomic=False writes ``path`` itself (for a caller that already writes to a temporary file of
    its own, like core.probe_cache: no second temporary is left behind by a crash)."""
    import OpenEXR
    image = np.ascontiguousarray(np.asarray(image)[::-1], dtype=np.float16 if half else np.float32)
    if image.ndim != 3 or image.shape[2] != 3:
        raise ValueError(f"expected an (H, W, 3) image, got {image.shape}")
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    if not atomic:
        with OpenEXR.File(header, {"RGB": image}) as f:
            f.write(str(path))
        return
    folder = os.path.dirname(os.path.abspath(path))
    fd, tmp = tempfile.mkstemp(suffix=".exr", dir=folder)
    os.close(fd)
    try:
        with OpenEXR.File(header, {"RGB": image}) as f:
            f.write(tmp)
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)


def read_rgb(path):
    """Read an EXR's R, G, B channels as an (H, W, 3) float32 array, row 0 at the bottom.

    Raises ValueError with the path for a missing, unreadable or non-RGB file."""
    import OpenEXR
    try:
        with OpenEXR.File(str(path)) as f:
            channels = f.channels()
            if "RGB" in channels:
                pixels = np.asarray(channels["RGB"].pixels, dtype=np.float32)
            elif "RGBA" in channels:
                pixels = np.asarray(channels["RGBA"].pixels, dtype=np.float32)[..., :3]
            elif all(c in channels for c in "RGB"):
                pixels = np.stack([np.asarray(channels[c].pixels, np.float32) for c in "RGB"], -1)
            else:
                raise ValueError(f"{path}: no R, G, B channels (found {sorted(channels)})")
    except ValueError:
        raise
    except Exception as exc:  # the bindings raise RuntimeError/OSError for missing or corrupt files
        raise ValueError(f"{path}: cannot read the EXR file ({exc})") from None
    return np.ascontiguousarray(pixels[::-1])
