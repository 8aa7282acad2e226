"""Netpbm images (.pbm/.pgm), the format of SubPipe's side-scan images, read with Pillow.

SubPipe names its side-scan files ``.pbm`` whatever their magic number; Pillow goes by the
header, not the extension. Bitmaps (P1/P4, 1 = black) come back as 0/255 uint8; grey images
with another maxval (P2/P5, 16-bit included) are scaled to 0…255 (Pillow scales them to the
full range of their mode first).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from numpy.typing import NDArray
from PIL import Image, UnidentifiedImageError

NETPBM_GREY = {"P1", "P2", "P4", "P5"}


class NetpbmError(ValueError):
    pass


def read_netpbm(path: str | Path) -> NDArray[np.uint8]:
    """A grey image as uint8 H×W; any other file (colour PPM, not netpbm, truncated) → :class:`NetpbmError`."""
    path = Path(path)
    try:
        with path.open("rb") as f:
            magic = f.read(2).decode("latin-1")
        if magic not in NETPBM_GREY:
            raise NetpbmError(f"{path}: not a netpbm grey/bit image (magic {magic!r}; expected P1, P2, P4 or P5)")
        with Image.open(path) as im:
            im.load()
            if im.mode in ("1", "L"):
                return np.asarray(im.convert("L"), dtype=np.uint8)
            if im.mode.startswith("I"):  # 16-bit grey, already scaled by Pillow to 0…65535
                a = np.asarray(im, dtype=np.float64)
                return np.clip(np.rint(a * (255.0 / 65535.0)), 0, 255).astype(np.uint8)
            raise NetpbmError(f"{path}: netpbm image of mode {im.mode!r}, expected a grey or bit image")
    except Image.DecompressionBombError as err:
        raise NetpbmError(f"{path}: {too_large(err)}") from None
    except (UnidentifiedImageError, OSError, ValueError, SyntaxError) as err:
        if isinstance(err, NetpbmError):
            raise
        raise NetpbmError(f"{path}: not a readable netpbm image: {err}") from None


def too_large(err: Exception) -> str:
    """Pillow's refusal of a header that claims more pixels than any image it will decode."""
    return f"the header claims too many pixels to decode ({err}); expected at most {Image.MAX_IMAGE_PIXELS} pixels"


def write_pgm(path: str | Path, img: NDArray[np.uint8]) -> None:
    """Write a binary 8-bit PGM (P5)."""
    a = np.ascontiguousarray(img, dtype=np.uint8)
    if a.ndim != 2:
        raise ValueError(f"write_pgm expects H×W, got {a.shape}")
    Image.fromarray(a).save(Path(path), format="PPM")
