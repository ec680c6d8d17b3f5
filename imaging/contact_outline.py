"""The disks' outline from their contacts: hard disks that touch lie r_i + r_j apart.

Private to :mod:`imaging.detect` (its step 5). The rim fit
(:mod:`imaging.refine`) places each silhouette from the disk's own mean
profile, and where the rim is about as narrow as the blur it cannot tell a
narrow dark ring or ramp from a wider blur: at σ = 1.3 px a 0.05 mm flat
ring's silhouette moves ~3 px per px of σ, so σ would have to be known to
1.5 % (measured: radii 0.44 px short, ρ −0.017; a 0.1 mm ramp 0.95 px short).
A dense packing measures that offset another way. Its disks touch (a
mechanically stable packing of frictional disks has at least 3 contacts per
disk on average, so at least 1.5 touching pairs per disk), and a touching
pair's centres lie exactly r_i + r_j apart, whatever the rims look like. With
the steepest-edge radii s_k (well measured whatever the rim) and one offset
δ common to all disks, the N lowest gaps d_ij − s_i − s_j (N disks) pile up
at 2δ; where the rims are machined alike that pile is sharp (robust spread
0.03-0.3 px on the synthetic looks) and the mean of its shortest half
(:func:`shortest_half_mean`) is 2δ to within +0.01 ± 0.02 px in radius
(at most 0.045 px over 3 seeds of 20 looks). The shortest half still finds
the pile when only ~0.6 touching pairs per disk are left (two disks in five
taken away).

The contacts are believed only when they describe the packing better than the
rim fits do: the same gaps with the rim fits' own radii are a sharper pile
when those radii are right and the rims differ from disk to disk (rim widths
drawn per disk: spread 0.06-0.4 px with the fitted radii, 0.6-0.7 px with one
common offset). :func:`contact_outline` takes the common offset when its pile
is narrower than ``CONTACT_SPREAD_SIGMAS`` blur σ (a loose packing has no
pile: its lowest gaps spread over many px), lies within
``CONTACT_AGREE_SIGMAS`` σ of the rim fits' median offset (the ambiguity of
a blurred profile; a packing whose disks do not touch but whose gaps are all
alike could otherwise pass for one that touches), and either is the sharper
of the two piles or the fits' pile lies more than ``CONTACT_FIT_OFF_SPREADS``
of its spreads off zero while the common offset's pile is at most
``CONTACT_OFF_ZERO_RATIO`` times as wide (fitted radii alike but all wrong: a
0.15 mm ramp read as one step, its pile at +2.95 px with a spread of 0.15 px,
the common offset's 0.16 px; an evenly lit 0.2 mm ramp, its fits 0.7 px short,
2.1 times as wide; disks of rims that differ, held apart at equal
gaps, give a fits' pile off zero too, but the common offset's 6-12 times as
wide). Fits whose pile lies that far below zero make the disks overlap, which
hard disks cannot: the common offset, whose touching pairs just touch, is then
nearer the truth (disks apart only make the true radii smaller still), and it
is taken when its pile is sharp whatever its distance from the fits (a 4.9 px
blur on unchamfered disks put the fits 6.9 px out, 4.6 σ). Lengths in px.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from scipy.spatial import cKDTree

from imaging import config

__all__ = ["ContactOutline", "contact_outline", "lowest_gaps", "shortest_half_mean"]


class ContactOutline(NamedTuple):
    """What the contacts say of a packing's outline (px); see :func:`contact_outline`."""

    #: silhouette beyond the steepest edge, common to the disks (half the gaps' shorth)
    offset_px: float
    #: robust spread (1.4826 MAD) of the lowest gaps with that common offset
    spread_px: float
    #: the same with the rim fits' own radii
    fit_spread_px: float
    #: where those gaps pile up (px; 0 when the fitted radii make the contacts touch)
    fit_pile_px: float
    #: median rim-fit offset (silhouette − steepest edge)
    fit_offset_px: float
    #: whether the common offset replaces the rim fits (the rule in the module docstring)
    used: bool


def lowest_gaps(x: np.ndarray, y: np.ndarray, r: np.ndarray, reach: float) -> np.ndarray:
    """The N lowest gaps d_ij − r_i − r_j (px) over the neighbour pairs of N disks, sorted.

    Parameters
    ----------
    x, y, r : ndarray, shape (N,)
        Centres and radii (px).
    reach : float
        Pairs farther apart than r_i + r_j + ``reach`` (px) are not neighbours.

    Returns
    -------
    ndarray, shape (min(N, pairs),)
        The N lowest gaps over all neighbour pairs (px), ascending: in a packing
        whose disks touch, contacts (at least 1.5 N of them).
    """
    return _lowest(*_pairs(x, y, float(r.max()) if len(r) else 0.0, reach), r, reach, len(x))


def _pairs(x, y, r_max, reach):
    """Index pairs (i, j) closer than 2 ``r_max`` + ``reach`` and their distances (px)."""
    if len(x) < 2:
        return np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0)
    pairs = cKDTree(np.column_stack([x, y])).query_pairs(2.0 * r_max + reach,
                                                          output_type="ndarray")
    i, j = pairs[:, 0], pairs[:, 1]
    return i, j, np.hypot(x[i] - x[j], y[i] - y[j])


def _lowest(i, j, d, r, reach, n):
    """The ``n`` lowest gaps d − r_i − r_j of the pairs (i, j) at distances d, those ≤ reach."""
    gap = d - r[i] - r[j]
    return np.sort(gap[gap <= reach])[:n]


def shortest_half_mean(v: np.ndarray) -> float:
    """Mean of the shortest interval holding half the sample (the shorth), any units.

    A location robust to a one-sided tail (Andrews et al. 1972): the gaps
    beyond the contacts lie on one side of the contact pile and leave it
    alone. Measured on the synthetic looks, it placed the pile within 0.045
    px of the truth (in radius) where the pile spreads up to 0.35 px; a
    recursive half-sample mode, within 0.1 px.
    """
    v = np.sort(np.asarray(v, dtype=float))
    if not len(v):
        raise ValueError("shortest_half_mean needs at least one value, got an empty array.")
    h = (len(v) + 1) // 2
    k = int(np.argmin(v[h - 1 :] - v[: len(v) - h + 1]))
    return float(v[k : k + h].mean())


def _spread(g: np.ndarray) -> float:
    return float(1.4826 * np.median(np.abs(g - np.median(g))))


def contact_outline(
    x: np.ndarray, y: np.ndarray, r_steep: np.ndarray, r_fit: np.ndarray, sigma: float | None
) -> ContactOutline | None:
    """The outline offset the disks' contacts give, and whether it is to be used.

    Parameters
    ----------
    x, y : ndarray, shape (N,)
        Centres of the accepted disks (px).
    r_steep : ndarray, shape (N,)
        Their radii at the steepest edge (px).
    r_fit : ndarray, shape (N,)
        Their radii from the rim fits, the silhouette (px).
    sigma : float or None
        The image's blur σ measured by the rim fits (px); None: not measured.

    Returns
    -------
    ContactOutline or None
        None when fewer than ``CONTACT_MIN_DISKS`` disks or pairs, or σ is
        not a positive number. The radii
        to report are ``r_steep + offset_px`` when ``used``, else ``r_fit``.
    """
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    r_steep, r_fit = np.asarray(r_steep, dtype=float), np.asarray(r_fit, dtype=float)
    shapes = {a.shape for a in (x, y, r_steep, r_fit)}
    if len(shapes) != 1 or x.ndim != 1:
        raise ValueError(f"x, y, r_steep and r_fit must be 1-D arrays of one length, got shapes "
                         f"{[a.shape for a in (x, y, r_steep, r_fit)]}.")
    if not all(np.isfinite(a).all() for a in (x, y, r_steep, r_fit)):
        raise ValueError("x, y, r_steep and r_fit must be finite (px), got NaN or inf.")
    if (len(x) < config.CONTACT_MIN_DISKS or sigma is None
            or not (np.isfinite(sigma) and sigma > 0)):
        return None
    fit_offset = float(np.median(r_fit - r_steep))
    # a common offset can put the steepest edges up to 2 (|offset| + window) apart
    reach = 2.0 * (abs(fit_offset) + config.CONTACT_AGREE_SIGMAS * sigma) + sigma
    # one pair query for both radii: a pair within reach with either lies within this
    near = _pairs(x, y, float(max(r_steep.max(), r_fit.max())), reach)
    g_steep = _lowest(*near, r_steep, reach, len(x))
    g_fit = _lowest(*near, r_fit, reach, len(x))
    if min(len(g_steep), len(g_fit)) < config.CONTACT_MIN_DISKS:
        return None
    offset = 0.5 * shortest_half_mean(g_steep)
    fit_pile = shortest_half_mean(g_fit)
    spread, fit_spread = _spread(g_steep), _spread(g_fit)
    # contacts seen: a sharp pile, where a blurred profile leaves the outline open
    sharp = spread <= config.CONTACT_SPREAD_SIGMAS * sigma
    agree = abs(offset - fit_offset) <= config.CONTACT_AGREE_SIGMAS * sigma
    # the fits contradicted: their own pile lies off zero by more than its width
    # allows (their radii are alike but all wrong: a 0.15 mm ramp read as a step),
    # and the common offset's pile is about as sharp (disks of per-disk rim widths
    # held apart at equal gaps pile up off zero too, but only with the fits' radii)
    off_zero = (abs(fit_pile) > config.CONTACT_FIT_OFF_SPREADS * fit_spread
                and spread <= config.CONTACT_OFF_ZERO_RATIO * fit_spread)
    # ... below zero, the fits make the disks overlap, which hard disks cannot: the
    # common offset, whose touching pairs just touch, is then nearer the truth however
    # far it lies from the fits (a 4.9 px blur put them 6.9 px out, 4.6 σ)
    overlap = off_zero and fit_pile < 0.0
    used = bool(sharp and ((agree and (spread < fit_spread or off_zero)) or overlap))
    return ContactOutline(offset, spread, fit_spread, fit_pile, fit_offset, used)
