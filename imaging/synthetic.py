"""Synthetic flatbed scans of disk packings, with exact ground truth.

:func:`render_scan` turns a packing (centres and diameters in mm, e.g. from
:func:`imaging.dense_packing.dense_packing` or a simulated packing) into an
8-bit grey image as the experiment's scanner would see it (paper §4: metallic
cylinders between glass plates, scanned from below at 600 dpi, 256 grey
levels), and returns the truth table next to it.

Polarity (ours): the scanner lamp lights the flat metal faces from below and
they reflect it straight back, so disks are **bright on a dark background**
(the gaps show the dim room behind the top plate). ``polarity="dark"``
inverts the grey levels for testing detectors that must not assume it.

What is modelled, in order (every parameter in :mod:`imaging.config`,
``SYNTH_*``):

1. Reflectance. Each face: its own reflectivity and tilt shading, concentric
   machining marks, an off-centre specular patch, and the chamfer: a flat
   ring 0.1-0.2 mm wide at the rim keeping only 15-30 % of the face
   brightness (a 45° facet sends the lamp's light sideways; only scattered
   light returns), a little brighter on the side facing the lamp and still
   brighter than the gaps. Background: dark with a
   low-frequency variation; optional container walls (bright bars) where no
   disk is. Edge pixels carry the exact coverage of the pixel by the disk
   (see :mod:`imaging._render_kernel`), so touching disks' gaps close exactly
   at the contact.
2. Dirt on the glass: dust specks (dark on faces, bright on the background),
   lint fibres, a couple of long scratches.
3. Uneven illumination: vignetting along the lamp (x), drift along the scan (y).
4. Optics blur: a Gaussian PSF (σ = 0.05 mm, ~1.2 px at 600 dpi).
5. Sensor: black and white levels, shot and read noise, CCD column gain
   fixed pattern, per-row lamp flicker, rounding to 8 bits (or 16) with
   clipping (specular patches saturate); optionally a JPEG save and reload.

The family of looks (issue 13 item 4), each a :class:`ScanStyle` field: the
rim profile (``rim_profile``: flat dark ring, ramp, bright bevel, none; and
``rim_width_mm``), the face texture (``texture_kind``: machining rings,
brushed, plain), the per-disk reflectivity spread (``face_sd``), specular
highlights (``specular``), scratches on the glass that cross disks
(``scratches``), dust, lamp falloff (``vignetting``, ``scan_drift``), blur
(``blur_mm``), noise, ``jpeg_quality``, ``bit_depth``, ``polarity`` and the
tone curve of the stored levels (``gamma``).

The truth is the geometric circle of every disk that meets the image (the
OUTER edge of the chamfer ring); the blur, chamfer and lamp asymmetry make
the strongest visible edge (face to ring) differ from it in the way a real
scan does, so a detector's accuracy measured against it is honest.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import asdict, dataclass

import cv2
import numpy as np
import pandas as pd

from imaging import config
from imaging._render_kernel import paint_blobs, paint_disks, paint_polyline
from imaging.scanfile import check_gamma, linearize
from imaging.units import check_dpi
from imaging.units import px_per_mm as px_per_mm_at

__all__ = ["ScanStyle", "render_scan"]

_WALL_SIDES = ("left", "right", "top", "bottom")
_RIM_KINDS = {"flat": 0, "ramp": 1, "bright": 2, "none": 0}


@dataclass(frozen=True)
class ScanStyle:
    """Realism parameters of a synthetic scan (defaults: :mod:`imaging.config`, ``SYNTH_*``).

    Set ``dust_per_cm2 = fibres_per_cm2 = scratches = 0`` and the noise terms
    to 0 for a clean scan. Units as in the names: mm, px, grey levels (of 255),
    reflectance relative to a perfect face.
    """

    background: float = config.SYNTH_BACKGROUND_REFLECTANCE
    background_variation: float = config.SYNTH_BACKGROUND_VARIATION
    face_sd: float = config.SYNTH_FACE_REFLECTANCE_SD
    tilt_sd: float = config.SYNTH_FACE_TILT_SD
    texture: float = config.SYNTH_TEXTURE_AMPLITUDE
    texture_period_mm: float = config.SYNTH_TEXTURE_PERIOD_MM
    specular: tuple[float, float] = config.SYNTH_SPECULAR_AMPLITUDE
    specular_size_r: tuple[float, float] = config.SYNTH_SPECULAR_SIZE_R
    specular_offset_r: float = config.SYNTH_SPECULAR_OFFSET_R
    rim_width_mm: tuple[float, float] = config.SYNTH_RIM_WIDTH_MM
    rim_depth: tuple[float, float] = config.SYNTH_RIM_DEPTH
    lamp_asymmetry: float = config.SYNTH_LAMP_ASYMMETRY
    lamp_angle_deg: float = config.SYNTH_LAMP_ANGLE_DEG
    vignetting: float = config.SYNTH_VIGNETTING
    scan_drift: float = config.SYNTH_SCAN_DRIFT
    blur_mm: float = config.SYNTH_BLUR_MM
    black_level: float = config.SYNTH_BLACK_LEVEL
    white_level: float = config.SYNTH_WHITE_LEVEL
    read_noise: float = config.SYNTH_READ_NOISE
    shot_noise: float = config.SYNTH_SHOT_NOISE
    column_gain_sd: float = config.SYNTH_COLUMN_GAIN_SD
    row_offset_sd: float = config.SYNTH_ROW_OFFSET_SD
    dust_per_cm2: float = config.SYNTH_DUST_PER_CM2
    dust_radius_mm: tuple[float, float] = config.SYNTH_DUST_RADIUS_MM
    fibres_per_cm2: float = config.SYNTH_FIBRES_PER_CM2
    fibre_length_mm: tuple[float, float] = config.SYNTH_FIBRE_LENGTH_MM
    scratches: int = config.SYNTH_SCRATCHES
    dust_level: float = config.SYNTH_DUST_LEVEL
    scratch_level: float = config.SYNTH_SCRATCH_LEVEL
    wall_reflectance: float = config.SYNTH_WALL_REFLECTANCE
    polarity: str = "bright"
    #: rim profile: "flat" (dark chamfer ring), "ramp" (darkens gradually to
    #: the rim), "bright" (a polished bevel brighter than the face), "none"
    rim_profile: str = "flat"
    #: face texture: "rings" (concentric machining marks), "brushed" (straight
    #: marks across the face, a random direction per disk), "plain"
    texture_kind: str = "rings"
    #: JPEG quality 1-100 of a lossy save and reload (None: lossless)
    jpeg_quality: int | None = None
    #: 8 (uint8) or 16 (uint16, grey levels x 257)
    bit_depth: int = 8
    #: tone curve of the stored levels, level ∝ (linear)^(1/gamma) over the
    #: 0-255 range: 1 linear (a raw scan), 2.2 the sRGB-like encoding of most
    #: 8-bit scanner drivers and cameras (applied to the noisy signal, before
    #: rounding, as a scanner's firmware does)
    gamma: float = 1.0


def render_scan(
    packing: pd.DataFrame,
    shape: tuple[int, int],
    *,
    dpi: float = config.DEFAULT_DPI,
    origin_mm: tuple[float, float] = (0.0, 0.0),
    seed: int = 0,
    style: ScanStyle | None = None,
    walls: Mapping[str, float] | None = None,
) -> tuple[np.ndarray, pd.DataFrame]:
    """Render a packing as an 8-bit flatbed scan and return it with its ground truth.

    Parameters
    ----------
    packing : pandas.DataFrame
        Columns ``x_mm``, ``y_mm``, ``d_mm``: disk centres and diameters (mm),
        y pointing down (spec §1). Disks must not overlap.
    shape : (int, int)
        Image size (rows, columns) in px, each ≥ ``config.MIN_IMAGE_SIDE_PX``.
    dpi : float, optional
        Scan resolution (dots per inch); 1 px = 25.4 / dpi mm.
    origin_mm : (float, float), optional
        Packing coordinates (mm) of the centre of pixel (0, 0).
    seed : int, optional
        Seed for every random choice (faces, dirt, noise): same inputs, same
        image, bit for bit.
    style : ScanStyle, optional
        Realism parameters; default ``ScanStyle()``.
    walls : mapping of str to float, optional
        Container walls in the frame: side (``"left"``, ``"right"``,
        ``"top"``, ``"bottom"``) -> packing coordinate (mm) of the wall's inner
        face; the wall fills the image beyond it.

    Returns
    -------
    image : ndarray of uint8, shape (rows, columns)
        The scan.
    truth : pandas.DataFrame
        One row per disk that meets the image: ``x_px``, ``y_px``, ``r_px``
        (px, image coordinates), ``x_mm``, ``y_mm``, ``d_mm`` (mm, image
        coordinates: x_mm = x_px · 25.4 / dpi, as in the detection table of
        spec §8) and ``cut`` (True when the circle is not entirely inside the
        image). ``truth.attrs`` holds ``dpi``, ``origin_mm``, ``seed``,
        ``style`` (dict) and ``dust`` (DataFrame ``x_px, y_px, r_px`` of the
        dust specks).
    """
    style = ScanStyle() if style is None else style
    if not isinstance(style, ScanStyle):
        raise ValueError(
            f"style must be an imaging.synthetic.ScanStyle, got {type(style).__name__}."
        )
    if style.polarity not in ("bright", "dark"):
        raise ValueError(f"style.polarity must be 'bright' or 'dark', got {style.polarity!r}.")
    if style.rim_profile not in _RIM_KINDS:
        raise ValueError(f"style.rim_profile must be one of {tuple(_RIM_KINDS)}, got "
                         f"{style.rim_profile!r}.")
    if style.texture_kind not in ("rings", "brushed", "plain"):
        raise ValueError(f"style.texture_kind must be 'rings', 'brushed' or 'plain', got "
                         f"{style.texture_kind!r}.")
    if style.bit_depth not in (8, 16):
        raise ValueError(f"style.bit_depth must be 8 or 16, got {style.bit_depth!r}.")
    check_gamma(style.gamma)
    if style.jpeg_quality is not None and not (
        isinstance(style.jpeg_quality, int) and 1 <= style.jpeg_quality <= 100
        and style.bit_depth == 8
    ):
        raise ValueError(f"style.jpeg_quality must be an integer 1-100 on 8-bit scans, got "
                         f"{style.jpeg_quality!r}.")
    rows, cols = _validate_shape(shape)
    dpi = check_dpi(dpi)
    missing = {"x_mm", "y_mm", "d_mm"} - set(getattr(packing, "columns", ()))
    if missing:
        raise ValueError(
            f"packing must be a DataFrame with columns x_mm, y_mm, d_mm; missing {sorted(missing)}."
        )
    xyd = packing[["x_mm", "y_mm", "d_mm"]].to_numpy(dtype=float)
    if not np.all(np.isfinite(xyd)) or np.any(xyd[:, 2] <= 0):
        raise ValueError("packing x_mm, y_mm must be finite and d_mm positive.")
    walls = dict(walls or {})
    bad = set(walls) - set(_WALL_SIDES)
    if bad:
        raise ValueError(f"walls keys must be among {_WALL_SIDES}, got {sorted(bad)}.")

    rng = np.random.default_rng(seed)
    px_per_mm = px_per_mm_at(dpi)
    x = (xyd[:, 0] - origin_mm[0]) * px_per_mm
    y = (xyd[:, 1] - origin_mm[1]) * px_per_mm
    r = 0.5 * xyd[:, 2] * px_per_mm
    meets = (x + r > -0.5) & (x - r < cols - 0.5) & (y + r > -0.5) & (y - r < rows - 0.5)
    x, y, r = x[meets], y[meets], r[meets]
    n = len(x)

    # 1. reflectance --------------------------------------------------------
    lamp = np.deg2rad(style.lamp_angle_deg)
    spec_rho = style.specular_offset_r * r * np.sqrt(rng.random(n))
    spec_phi = rng.uniform(0, 2 * np.pi, n)
    f32 = np.float32
    acc = np.zeros((rows, cols), f32)
    cov = np.zeros((rows, cols), f32)
    paint_disks(
        acc,
        cov,
        x,
        y,
        r,
        np.clip(1.0 + style.face_sd * rng.standard_normal(n), 0.5, 1.5),
        style.tilt_sd * rng.standard_normal(n),
        style.tilt_sd * rng.standard_normal(n),
        spec_rho * np.cos(spec_phi),
        spec_rho * np.sin(spec_phi),
        r * rng.uniform(*style.specular_size_r, n),
        rng.uniform(*style.specular, n),
        np.minimum(rng.uniform(*style.rim_width_mm, n) * px_per_mm, 0.5 * r),
        rng.uniform(*style.rim_depth, n) * (style.rim_profile != "none"),
        float(style.lamp_asymmetry),
        float(np.cos(lamp)),
        float(np.sin(lamp)),
        np.full(n, style.texture * (style.texture_kind != "plain")),
        np.full(n, 2 * np.pi / max(style.texture_period_mm * px_per_mm, 1e-6)),
        rng.uniform(0, 2 * np.pi, n),
        _RIM_KINDS[style.rim_profile],
        rng.uniform(0, np.pi, n) if style.texture_kind == "brushed" else None,
        config.SYNTH_BRIGHT_BEVEL_GAIN,
    )
    bg = style.background * (
        1.0 + style.background_variation * _smooth_field(rng, rows, cols, 40.0 * px_per_mm)
    )
    if walls:
        bg = _add_walls(bg, walls, origin_mm, px_per_mm, style.wall_reflectance, rng)
    refl = acc + bg * np.maximum(1.0 - cov, 0.0)
    del acc, cov, bg

    # 2. dirt on the glass ---------------------------------------------------
    area_cm2 = rows * cols / px_per_mm**2 / 100.0
    n_dust = rng.poisson(style.dust_per_cm2 * area_cm2)
    lo, hi = np.log(style.dust_radius_mm[0]), np.log(style.dust_radius_mm[1])
    dust = pd.DataFrame(
        {
            "x_px": rng.uniform(0, cols - 1, n_dust),
            "y_px": rng.uniform(0, rows - 1, n_dust),
            "r_px": np.exp(rng.uniform(lo, hi, n_dust)) * px_per_mm,
        }
    )
    paint_blobs(
        refl,
        dust.x_px.to_numpy(),
        dust.y_px.to_numpy(),
        dust.r_px.to_numpy(),
        rng.uniform(0.5, 0.9, n_dust),
        np.full(n_dust, style.dust_level),
    )
    for _ in range(rng.poisson(style.fibres_per_cm2 * area_cm2)):
        length = rng.uniform(*style.fibre_length_mm) * px_per_mm
        fx, fy = _wiggly_path(rng, rng.uniform(0, cols), rng.uniform(0, rows), length, curl=1.5)
        paint_polyline(
            refl,
            fx,
            fy,
            rng.uniform(0.4, 1.0),
            float(rng.uniform(0.4, 0.8)),
            float(style.dust_level),
        )
    for _ in range(style.scratches):
        length = rng.uniform(0.3, 1.0) * np.hypot(rows, cols)
        sx, sy = _wiggly_path(rng, rng.uniform(0, cols), rng.uniform(0, rows), length, curl=0.05)
        paint_polyline(
            refl,
            sx,
            sy,
            rng.uniform(0.4, 0.8),
            float(rng.uniform(0.25, 0.5)),
            float(style.scratch_level),
        )

    # 3. illumination --------------------------------------------------------
    u = (np.arange(cols, dtype=f32) - 0.5 * (cols - 1)) / max(0.5 * (cols - 1), 1.0)
    v = np.arange(rows, dtype=f32) / max(rows - 1, 1) - 0.5
    refl *= (1.0 - style.vignetting * u * u)[None, :]
    refl *= (1.0 + 2.0 * style.scan_drift * v)[:, None]

    # 4. optics blur -----------------------------------------------------------
    sigma = max(style.blur_mm * px_per_mm, config.SYNTH_MIN_BLUR_PX)
    refl = cv2.GaussianBlur(refl, (0, 0), sigmaX=sigma, sigmaY=sigma, borderType=cv2.BORDER_REFLECT)

    # 5. sensor ---------------------------------------------------------------
    grey = refl
    grey *= f32(style.white_level - style.black_level)
    grey += f32(style.black_level)
    if style.polarity == "dark":
        np.subtract(f32(255.0), grey, out=grey)
    grey *= (1.0 + style.column_gain_sd * rng.standard_normal(cols)).astype(f32)[None, :]
    grey += (style.row_offset_sd * rng.standard_normal(rows)).astype(f32)[:, None]
    noise_sd = np.sqrt(style.read_noise**2 + style.shot_noise * np.maximum(grey, 0.0))
    noise_sd *= rng.standard_normal((rows, cols), dtype=f32)
    grey += noise_sd
    del noise_sd
    # the encoding is the tone curve of exponent 1/gamma (linearize's inverse)
    grey = linearize(grey, 1.0 / style.gamma, 255.0)
    if style.bit_depth == 16:
        image = np.clip(np.rint(grey * 257.0), 0, 65535).astype(np.uint16)
    else:
        image = np.clip(np.rint(grey), 0, 255).astype(np.uint8)
    if style.jpeg_quality is not None:
        _, buf = cv2.imencode(".jpg", image, [cv2.IMWRITE_JPEG_QUALITY, style.jpeg_quality])
        image = cv2.imdecode(buf, cv2.IMREAD_GRAYSCALE)

    mm_per_px = 1.0 / px_per_mm
    cut = (x - r < -0.5) | (x + r > cols - 0.5) | (y - r < -0.5) | (y + r > rows - 0.5)
    truth = pd.DataFrame(
        {
            "x_px": x,
            "y_px": y,
            "r_px": r,
            "x_mm": x * mm_per_px,
            "y_mm": y * mm_per_px,
            "d_mm": 2.0 * r * mm_per_px,
            "cut": cut,
        }
    )
    truth.attrs.update(
        dpi=dpi, origin_mm=tuple(origin_mm), seed=seed, style=asdict(style), dust=dust
    )
    return image, truth


def _validate_shape(shape) -> tuple[int, int]:
    try:
        rows, cols = (int(s) for s in shape)
    except (TypeError, ValueError):
        raise ValueError(f"shape must be (rows, columns) in px, got {shape!r}.") from None
    if min(rows, cols) < config.MIN_IMAGE_SIDE_PX:
        raise ValueError(
            f"shape {shape!r} is too small; each side must be ≥ {config.MIN_IMAGE_SIDE_PX} px."
        )
    return rows, cols


def _smooth_field(rng: np.random.Generator, rows: int, cols: int, scale_px: float) -> np.ndarray:
    """Zero-mean smooth random field in about [-1, 1] with correlation length ``scale_px``."""
    gr = max(2, int(np.ceil(rows / scale_px)) + 1)
    gc = max(2, int(np.ceil(cols / scale_px)) + 1)
    coarse = rng.uniform(-1.0, 1.0, (gr, gc)).astype(np.float32)
    return cv2.resize(coarse, (cols, rows), interpolation=cv2.INTER_CUBIC)


def _add_walls(bg, walls, origin_mm, px_per_mm, level, rng) -> np.ndarray:
    rows, cols = bg.shape
    cover = np.zeros_like(bg)
    jj = np.arange(cols, dtype=np.float32)
    ii = np.arange(rows, dtype=np.float32)
    for side, pos_mm in walls.items():
        if side in ("left", "right"):
            edge = (pos_mm - origin_mm[0]) * px_per_mm
            s = (edge - jj) if side == "left" else (jj - edge)  # > 0 inside the wall
            cover = np.maximum(cover, np.clip(s + 0.5, 0.0, 1.0)[None, :])
        else:
            edge = (pos_mm - origin_mm[1]) * px_per_mm
            s = (edge - ii) if side == "top" else (ii - edge)
            cover = np.maximum(cover, np.clip(s + 0.5, 0.0, 1.0)[:, None])
    wall = level * (1.0 + 0.08 * _smooth_field(rng, rows, cols, 3.0 * px_per_mm))
    return bg * (1.0 - cover) + wall * cover


def _wiggly_path(rng, x0, y0, length, curl):
    """A random gently curving path from (x0, y0), ``length`` px long; curl: rad per 100 px."""
    n = max(2, int(length / 4.0))
    step = length / (n - 1)
    heading = rng.uniform(0, 2 * np.pi) + np.cumsum(rng.normal(0.0, curl * step / 100.0, n))
    px = x0 + np.concatenate([[0.0], np.cumsum(step * np.cos(heading[:-1]))])
    py = y0 + np.concatenate([[0.0], np.cumsum(step * np.sin(heading[:-1]))])
    return px.astype(np.float64), py.astype(np.float64)
