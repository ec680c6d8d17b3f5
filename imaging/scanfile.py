"""Reading an image file: pixels, orientation and the resolution in its header (spec §1, §8.1).

One rule for every reader of this package:

- **Orientation.** The EXIF orientation tag is applied (the image is rotated
  or flipped as the camera meant it to be viewed; OpenCV's ``imread`` does
  this, PIL's ``Image.open`` does not). Pixel coordinates in every output
  refer to the image so oriented. Scanners write no such tag.
- **Scale.** A resolution tag is taken as the scan's dpi only when the file
  does not come from a camera: a file whose EXIF names a camera (Make or
  Model tag) carries a nominal 72 or 300 dpi that describes no physical
  length, so :func:`file_dpi` returns None for it (:func:`camera_tag_dpi`
  reports the ignored value). Pass ``--dpi`` to give such a photo a scale.
"""

from __future__ import annotations

import contextlib
import os
import sys
import tempfile
import warnings

import cv2
import numpy as np
from PIL import Image, UnidentifiedImageError

from imaging import config

__all__ = ["as_grey", "camera_tag_dpi", "file_dpi", "read_scan"]

#: TIFF tag of the horizontal resolution (TIFF 6.0, tag 282).
TIFF_X_RESOLUTION = 282
#: EXIF tags that name the camera (TIFF 6.0 / EXIF 2.3: Make, Model).
_EXIF_CAMERA_TAGS = (271, 272)
#: Formats whose EXIF sits in the header (cheap to read without decoding the pixels).
_EXIF_IN_HEADER = ("JPEG", "MPO", "TIFF", "WEBP")


def read_scan(path: str | os.PathLike) -> np.ndarray:
    """Read a scan (TIFF, PNG, JPEG, ...; 8 or 16 bit; grey or colour) as a 2-D grey array.

    Parameters
    ----------
    path : str or path-like
        Image file.

    Returns
    -------
    ndarray, shape (rows, columns)
        uint8 for 8-bit files, uint16 for 16-bit files; colour is converted
        to grey with the ITU-R BT.601 weights (OpenCV's ``cvtColor``); the
        EXIF orientation is applied (module docstring).

    Raises
    ------
    ValueError
        If the file does not exist, cannot be decoded as an image, or is empty.
    """
    path = os.fspath(path)
    if os.path.isdir(path):
        raise ValueError(f"{path}: is a directory, not an image file.")
    if not os.path.isfile(path):
        raise ValueError(f"{path}: no such file.")
    if os.path.getsize(path) == 0:
        raise ValueError(f"{path}: the file is empty (0 bytes).")
    _check_header(path)
    with _c_stderr_captured() as said:
        try:
            img = cv2.imread(path, cv2.IMREAD_ANYDEPTH | cv2.IMREAD_ANYCOLOR)
        except cv2.error as exc:
            img, failure = None, " ".join(str(exc).split())
        else:
            failure = None
    codec = " ".join(said.text.split())  # e.g. "libpng error: Not enough image data"
    if img is None:
        why = f" ({codec or failure})" if (codec or failure) else ""
        raise ValueError(f"{path}: not a readable image (expected TIFF, PNG or JPEG){why}.")
    return as_grey(img, name=path)


class _Captured:
    text = ""


@contextlib.contextmanager
def _c_stderr_captured():
    """Collect what C libraries (libpng, libtiff) print on file descriptor 2 meanwhile.

    The image codecs inside OpenCV report a damaged file on the process's
    stderr, behind Python's back; the reader turns that into its own sentence
    instead of a stray line.
    """
    out = _Captured()
    sys.stderr.flush()
    saved = os.dup(2)
    with tempfile.TemporaryFile() as tmp:
        os.dup2(tmp.fileno(), 2)
        try:
            yield out
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            tmp.seek(0)
            out.text = tmp.read().decode("utf-8", "replace")


def _check_header(path: str) -> None:
    """Refuse, before any decoding, an image too large for OpenCV or a corrupt PNG.

    OpenCV stops at ``MAX_IMAGE_PIXELS`` with a raw ``cv2.error``, and libpng
    prints its own error line for a damaged PNG; both become one sentence
    here. Pillow reads only the header for the size, and checks a PNG's chunk
    checksums without decoding the pixels.
    """
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", Image.DecompressionBombWarning)
        guard, Image.MAX_IMAGE_PIXELS = Image.MAX_IMAGE_PIXELS, None  # header only: no bomb
        try:
            with Image.open(path) as im:
                width, height = im.size
                if width * height > config.MAX_IMAGE_PIXELS:
                    raise ValueError(
                        f"{path}: the image is {width} x {height} px "
                        f"({width * height / 1e9:.2f} gigapixels), above the "
                        f"{config.MAX_IMAGE_PIXELS / 1e9:.2f}-gigapixel limit of the image "
                        "reader; crop it or scan at a lower dpi.")
                if im.format == "PNG":
                    im.verify()
        except (OSError, UnidentifiedImageError, SyntaxError):
            if path.lower().endswith(".png"):
                raise ValueError(f"{path}: not a readable image (a damaged or truncated PNG)."
                                 ) from None
            # not an image Pillow knows; OpenCV may still read it
        finally:
            Image.MAX_IMAGE_PIXELS = guard


def file_dpi(path: str | os.PathLike) -> float | None:
    """Resolution recorded in an image file's header (PNG pHYs, TIFF, JPEG JFIF), or None.

    Scanners write it; a file without one, or a camera photo (its EXIF names
    a camera: the tag is no physical scale), gives None, and so does a value
    below the lowest scanner resolution (``config.DPI_RANGE``: a TIFF without
    resolution tags reads as 1 dpi). PNG stores pixels per metre as an
    integer, so values within 0.01 of a whole dpi are rounded.

    Raises
    ------
    ValueError
        If the file records different x and y resolutions (non-square pixels:
        pass the dpi explicitly after resampling).
    """
    dpi, camera = _header_dpi(path)
    if dpi is None or camera:
        return None
    return dpi


def camera_tag_dpi(path: str | os.PathLike) -> float | None:
    """The resolution tag of a camera photo, which :func:`file_dpi` ignores; None otherwise."""
    try:
        dpi, camera = _header_dpi(path)
    except ValueError:
        return None
    return dpi if camera else None


def _header_dpi(path) -> tuple[float | None, bool]:
    """(dpi in the header or None, whether the EXIF names a camera)."""
    try:
        with Image.open(path) as im:
            dpi = im.info.get("dpi")
            if im.format == "TIFF" and TIFF_X_RESOLUTION not in getattr(im, "tag_v2", {}):
                dpi = None  # Pillow reports (1, 1) for a TIFF without resolution tags
            if im.format in _EXIF_IN_HEADER:
                exif = im.getexif()
            else:  # e.g. PNG: getexif() would decode the whole image to look past it
                exif = Image.Exif()
                if im.info.get("exif"):
                    exif.load(im.info["exif"])
            camera = any(str(exif.get(t, "")).strip(" \x00") for t in _EXIF_CAMERA_TAGS)
    except (OSError, UnidentifiedImageError, Image.DecompressionBombError):
        return None, False
    if not dpi:
        return None, camera
    vals = [float(v) for v in (dpi if isinstance(dpi, (tuple, list)) else (dpi, dpi))][:2]
    vals = [round(v) if abs(v - round(v)) < 0.01 else v for v in vals]
    if not all(np.isfinite(v) and v >= config.DPI_RANGE[0] for v in vals):
        return None, camera  # a resolution no scanner has (0, 1 dpi) records no scale
    if abs(vals[0] - vals[-1]) > 1e-3 * vals[0]:
        raise ValueError(
            f"{os.fspath(path)}: the file records x and y resolutions {vals[0]:g} and "
            f"{vals[-1]:g} dpi; non-square pixels are not supported."
        )
    return float(vals[0]), camera


def as_grey(image: np.ndarray, name: str = "image") -> np.ndarray:
    """Return a 2-D grey view/copy of ``image`` (uint8, uint16 or float32), validating it."""
    img = np.asarray(image)
    if img.ndim == 3 and img.shape[2] in (3, 4):
        if img.dtype not in (np.uint8, np.uint16, np.float32):
            img = img.astype(np.float32)
        code = cv2.COLOR_BGR2GRAY if img.shape[2] == 3 else cv2.COLOR_BGRA2GRAY
        img = cv2.cvtColor(img, code)
    elif img.ndim == 3 and img.shape[2] == 1:
        img = img[:, :, 0]
    if img.ndim != 2:
        raise ValueError(
            f"{name}: expected a 2-D grey or 3-channel colour image, got shape {img.shape}."
        )
    if img.size == 0:
        raise ValueError(f"{name}: the image is empty (shape {img.shape}).")
    if img.dtype == np.bool_ or not (
        np.issubdtype(img.dtype, np.integer) or np.issubdtype(img.dtype, np.floating)
    ):
        raise ValueError(f"{name}: expected integer or float pixels, got dtype {img.dtype}.")
    if img.dtype not in (np.uint8, np.uint16, np.float32):
        img = img.astype(np.float32)
    if img.dtype == np.float32 and not np.all(np.isfinite(img)):
        raise ValueError(f"{name}: the image contains NaN or infinite pixels.")
    return np.ascontiguousarray(img)


def check_gamma(gamma) -> float:
    """``gamma`` (a tone-curve exponent, see :func:`linearize`) as a float, or ValueError."""
    lo, hi = config.GAMMA_RANGE
    try:
        value = float(gamma)
    except (TypeError, ValueError):
        value = float("nan")
    if isinstance(gamma, bool) or not lo <= value <= hi:
        raise ValueError(f"gamma must be a number in [{lo:g}, {hi:g}] (1: linear data, "
                         f"2.2: a typical 8-bit scan or photo), got {gamma!r}.")
    return value


def tone_full_scale(img: np.ndarray) -> float:
    """The level a tone curve maps to itself at full scale: the type's largest level for
    integer images, the image's largest for float ones (see :func:`linearize`)."""
    if np.issubdtype(img.dtype, np.integer):
        return float(np.iinfo(img.dtype).max)
    return float(np.max(img)) if img.size else 1.0


def linearize(levels: np.ndarray, gamma: float, full: float) -> np.ndarray:
    """Undo a tone curve: stored level ∝ (linear intensity)^(1/gamma) → linear intensity.

    Parameters
    ----------
    levels : ndarray, any shape
        Stored grey levels, 0 = black (an image, or levels measured on one).
    gamma : float
        The encoding's exponent: 1 for linear data (returned unchanged), about
        2.2 for sRGB-like 8-bit output.
    full : float
        The full-scale level (:func:`tone_full_scale` of the image).

    Returns
    -------
    ndarray, the shape of ``levels``
        ``full · (levels / full) ** gamma`` (float32 for images, float64 for
        other arrays; negative levels clip to 0): linear in the light the
        sensor received, on the same 0-``full`` range.
    """
    gamma = check_gamma(gamma)
    if gamma == 1.0 or not full > 0:
        return levels
    arr = np.asarray(levels)
    if arr.dtype in (np.uint8, np.uint16):
        lut = full * (np.arange(int(full) + 1, dtype=np.float64) / full) ** gamma
        return lut.astype(np.float32)[arr]
    dtype = np.float32 if arr.dtype == np.float32 else np.float64
    out = np.clip(arr, 0.0, None).astype(dtype) / dtype(full)
    np.power(out, dtype(gamma), out=out)
    out *= dtype(full)
    return out
