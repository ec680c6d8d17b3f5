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

import os

import cv2
import numpy as np
from PIL import Image, UnidentifiedImageError

__all__ = ["as_grey", "camera_tag_dpi", "file_dpi", "read_scan"]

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
    if not os.path.isfile(path):
        raise ValueError(f"{path}: no such file.")
    if os.path.getsize(path) == 0:
        raise ValueError(f"{path}: the file is empty (0 bytes).")
    img = cv2.imread(path, cv2.IMREAD_ANYDEPTH | cv2.IMREAD_ANYCOLOR)
    if img is None:
        raise ValueError(f"{path}: not a readable image (expected TIFF, PNG or JPEG).")
    return as_grey(img, name=path)


def file_dpi(path: str | os.PathLike) -> float | None:
    """Resolution recorded in an image file's header (PNG pHYs, TIFF, JPEG JFIF), or None.

    Scanners write it; a file without one, or a camera photo (its EXIF names
    a camera: the tag is no physical scale), gives None. PNG stores pixels per
    metre as an integer, so values within 0.01 of a whole dpi are rounded.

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
            if im.format in _EXIF_IN_HEADER:
                exif = im.getexif()
            else:  # e.g. PNG: getexif() would decode the whole image to look past it
                exif = Image.Exif()
                if im.info.get("exif"):
                    exif.load(im.info["exif"])
            camera = any(str(exif.get(t, "")).strip(" \x00") for t in _EXIF_CAMERA_TAGS)
    except (OSError, UnidentifiedImageError):
        return None, False
    if not dpi:
        return None, camera
    vals = [float(v) for v in (dpi if isinstance(dpi, (tuple, list)) else (dpi, dpi))][:2]
    vals = [round(v) if abs(v - round(v)) < 0.01 else v for v in vals]
    if not all(np.isfinite(v) and v > 0 for v in vals):
        return None, camera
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
