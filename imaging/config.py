"""Every constant and tolerance of the imaging package, with where it comes from.

Lengths are in pixels (px) unless the name says ``_MM``; factors called
``*_R`` or ``*_D`` multiply the expected disk radius or diameter in px.
"Measured" means measured by ``benchmarks/bench_detect.py`` or the notes in
``/work/shared/notes/detection.md`` on this project's synthetic scans.
"""

from __future__ import annotations

# --------------------------------------------------------------------------
# Units (spec §1)
# --------------------------------------------------------------------------
DEFAULT_DPI = 600.0  # the experiment's scanner setting (paper §4: 600 x 600 dpi)
DPI_RANGE = (50.0, 4800.0)  # flatbed scanners offer 50-4800 dpi; outside this the value is a typo
# Tone-curve exponents a user may give (--gamma): 1 is linear data, 2.2 the sRGB-like
# encoding of 8-bit scanner and camera output; outside this range it is a typo (ours)
GAMMA_RANGE = (0.2, 5.0)
# Largest image the reader accepts: OpenCV's default CV_IO_MAX_IMAGE_PIXELS (2^30
# px, imgcodecs); an A4 page at 4800 dpi would be 2.2e9 px.
MAX_IMAGE_PIXELS = 2**30

# --------------------------------------------------------------------------
# The experiment (paper §4, issue 3)
# --------------------------------------------------------------------------
DIAMETER_TOLERANCE_MM = 0.05  # manufacturing tolerance of the cylinders (paper §4: ±0.05 mm)
DIAMETER_RANGE_MM = (0.5, 50.0)  # a --diameter-mm outside this is certainly a unit error
# --diameter-px: from the smallest disk the detector handles to a disk filling
# a large photo (ours; MIN_DIAMETER_PX is checked separately with its reason)
DIAMETER_RANGE_PX = (1.0, 5000.0)
# Window searched when the diameter is not given: covers 4-6 mm with margin.
ESTIMATE_DIAMETER_WINDOW_MM = (3.2, 7.2)  # (ours) 0.8 x 4 mm ... 1.2 x 6 mm
ESTIMATE_CROP_PX = 1024  # central crop searched for the estimate (~40 disks of 6 mm at 600 dpi)
# Smallest disk the detector is built for: below ~12 px diameter the ray edge
# fit has too few independent edge samples (ours; 4 mm at 75 dpi is 11.8 px).
MIN_DIAMETER_PX = 12.0
# Smallest image accepted: one disk of the minimum size plus its surroundings.
MIN_IMAGE_SIDE_PX = 32

# --------------------------------------------------------------------------
# First pass: cv2.HoughCircles (HOUGH_GRADIENT; see imaging/detect.py for the
# comparison with HOUGH_GRADIENT_ALT that justifies the choice)
# --------------------------------------------------------------------------
# The Hough pass runs on an image downscaled so that the expected radius is
# about HOUGH_TARGET_RADIUS_PX: the accumulator and the edge list shrink by the
# square of the factor (measured on A4, 4 mm: 1.6 s at full size -> ~1 s).
# The first-pass centre error grows to ~1.4 px rms (max ~7 px) of the full
# image, which the coarse ray pass below absorbs. At 20 px Hough missed
# disks and erred by up to 15 px (measured), so 24 it is.
HOUGH_TARGET_RADIUS_PX = 24.0
HOUGH_BLUR_SIGMA_PX = 1.5  # Gaussian blur before Hough (notes: RMSE 1.44 -> 0.63 px with σ 1.5)
HOUGH_CANNY_HIGH = 60.0  # Canny high threshold on the stretched 0-255 tile (ours, measured)
# Accumulator threshold as a fraction of the expected circumference 2πr (in
# Hough-scale px): a full circle casts ~2πr votes; touching neighbours and the
# border hide up to ~half of it (ours, measured recall 1.0 on dense packings).
HOUGH_VOTES_FRACTION = 0.15
HOUGH_MIN_RADIUS_R = 0.80  # radius window, x expected r: covers ±0.05 mm tolerance and Hough's
HOUGH_MAX_RADIUS_R = 1.20  # radius quantisation (notes: radii biased small) with margin
# minDist below the smallest centre distance of touching disks (1 d) but above
# the scatter of duplicate votes on one disk (~0.1 d).
HOUGH_MIN_DIST_D = 0.60
# Contrast stretch percentiles before Hough (ours): maps background and face
# levels to ~0 and ~255 whatever the exposure, so Canny thresholds are fixed.
STRETCH_PERCENTILES = (1.0, 99.0)
# A polarity given by the user is refused when at least this fraction of at
# least this many first-pass circles is brighter/darker the other way round:
# with relative thresholds the wrong polarity would fit the disks'
# surroundings (on the dark-disk fixture 19 of 25 at 1.08 r; ours).
POLARITY_CONTRADICTION = 0.9  # fraction of circles (ours)
POLARITY_MIN_SAMPLE = 10  # circles: fewer say too little (ours)
# ... and measured from the darkest and brightest level of each ray over this
# range x the first-pass radius: past the rim (bevel, ring) into the gaps, for
# Hough radii 0.85-1.2 x the true one (ours; one level at 1.08 r lay on a bright
# bevel where the Hough circle had taken the bevel's inner edge)
POLARITY_OUTSIDE_R = (1.0, 1.35)

# --------------------------------------------------------------------------
# Tiling (bounded memory for a full A4 at 600 dpi, 4960 x 7016 px)
# --------------------------------------------------------------------------
TILE_CORE_PX = 2048  # tile core side in full-resolution px (ours: ~4 MB uint8 per tile)
TILE_OVERLAP_D = 1.5  # margin around the core: a disk centred in the core fits with its rays

# --------------------------------------------------------------------------
# Refinement: rays from the first-pass centre, sub-pixel edge per ray, robust
# circle fit (notes: 128 rays + LSQ fit -> 0.06 px)
# --------------------------------------------------------------------------
# Two passes. Coarse: few rays, a wide search band around the Hough circle
# (its centre error reaches ~7 px and its radius error ~4 px at the Hough
# scale, measured). Fine: many rays, a narrow band around the coarse circle.
COARSE_RAYS = 48
COARSE_BAND_R = 0.2  # x expected r: ±9.4 px for 4 mm at 600 dpi
COARSE_BAND_MIN_PX = 4.0  # ... but at least this (small disks at low dpi)
COARSE_STEP_PX = 0.5  # the coarse circle only has to be within the fine band (ours)
N_RAYS = 128  # fine rays per disk (notes: 128 rays -> 0.06 px; 1 ray per 2.3 px of a 4 mm rim)
FINE_BAND_PX = 2.5  # coarse circles are within ~0.3 px (measured); edge peak must lie inside
RAY_STEP_PX = 0.25  # sampling step along a ray (notes)
# Derivative along the ray = difference of the means of two boxes of this
# length (px) on either side of the sample: smooths pixel noise; symmetric, so
# it does not move a symmetric edge (ours).
PROFILE_BOX_PX = 1.0
# ... widened on a noisy image (imaging.refine.fine_box): the centre's noise
# share, 2 x the edge points' ray-to-ray scatter / sqrt(rays kept), is held to
# FINE_NOISE_TARGET_SIGMA x the image's blur σ (0.025 px at the 600 dpi default
# σ of 1.2 px, half the issue-13 centre goal of 0.05 px, the other half left to
# the edge's shape; in units of σ because the edges' scatter grows with the
# blur, as a 2400 dpi scan's σ of 4.7 px shows). The scatter falls about as
# 1 / box (measured: 0.36 -> 0.20 px, box 1 -> 2 px, read noise 8), so the box
# grows in proportion to the excess. Step edges only (rim family flat): a
# ramp's steepest point is a plateau the box moves along
FINE_NOISE_TARGET_SIGMA = 0.02
# ... at most this x PROFILE_BOX_PX: a longer box reaches across a chamfer ring
# (at 2 px on every look, a 0.1 mm bright bevel's radius bias went +0.010 ->
# +0.032 px, measured)
FINE_BOX_MAX_FACTOR = 2.0
# A ray is kept only if, just outside its edge, the profile reaches the dark
# background and stays there: otherwise it ran into a touching neighbour.
OUTSIDE_CHECK_PX = 4.0  # how far beyond the edge the profile must stay dark (ours, ~3 blur σ)
OUTSIDE_DARK_FRACTION = 0.35  # "dark" = below bg + this x (face - bg) (ours)
EDGE_MIN_CONTRAST_FRACTION = 0.35  # edge drop ≥ this x the disk's median drop (ours)
MAD_CUT = 3.0  # reject edge points with |residual| > MAD_CUT x 1.4826 MAD (robust statistics)
MAD_FLOOR_PX = 0.05  # lower bound on the MAD scale, so a perfect fit does not reject everything
FIT_ITERATIONS = 3  # rounds of (geometric fit, MAD rejection) (notes: twice was enough)
GAUSS_NEWTON_STEPS = 4  # Gauss-Newton steps of the geometric circle fit per round (notes)
MIN_RAYS_FRACTION = 0.15  # fewer accepted rays than this x N_RAYS: not a disk (ours)
# Outer silhouette of the rim (imaging._rim_kernel.measure_rims). The
# steepest drop found above may lie inside the disk's outline (a dark chamfer
# ring, a ramp, a bright bevel). The mean profile of the rays that reach the
# open background is fitted with a generic rim: face level, a linear segment
# (its two end levels free within the image's family, below), background, all
# blurred by the image's Gaussian σ; the radius is the outer end of the segment
# when it differs from the background, else the face edge.
RIM_RAYS = 48  # rays per disk for the mean profile (ours: averaging, not geometry)
RIM_STEP_PX = 0.5  # sampling step along those rays (ours: < σ/2 of the 600-dpi blur)
RIM_INSIDE_PX = 4.0  # profile starts this far inside the face edge (~3 blur σ at 600 dpi)
# ... or RIM_INSIDE_SIGMAS measured blur σ when that is more (ours: the face level seen
# inside the blurred steps), σ measured again, up to RIM_INSIDE_ROUNDS times
RIM_INSIDE_SIGMAS = 3.0  # (see above)
RIM_INSIDE_ROUNDS = 3  # (see above)
# widest rim segment searched, x expected r: 8.0 px for 4 mm at 600 dpi covers a
# 0.3 mm chamfer (7.1 px) with margin; a wider window loses rays to touching
# neighbours and biases small disks inwards (300-dpi fixture: radius bias
# −0.04 px at 0.12, −0.11 at 0.17, −0.12 at 0.2; measured)
RIM_MAX_WIDTH_R = 0.17
RIM_MAX_WIDTH_MIN_PX = 3.0  # ... but at least this (low dpi)
# ... and, on a scan (a scale known), at least this many mm: chamfers are machined
# in mm whatever the disk size (issue 13: 0-0.3 mm); at 0.17 r a 2 mm disk's
# 0.2 mm ring was cut short and its radius came out 0.45 px small at 600 dpi
# (ρ -0.029; with the neighbour cut a wider window no longer loses the rays; ours)
RIM_MAX_WIDTH_MM = 0.33  # 0.3 mm + 10 %; below 0.17 r for 4 mm disks
RIM_TAIL_PX = 4.0  # profile continues this far beyond the widest ring (ours, ~3 σ)
RIM_TAIL_FRACTION = 0.015  # a ray's tail must be within this x contrast of the background (ours)
# ... or within this many sd of the image's tail noise, when that is wider:
# the median over the sample disks of their tails' spread (each an sd from the
# 10-25 % quantiles, where a neighbour's light does not reach). A one-sided cut
# at 2 sd keeps 98 % of clean tails and lowers their mean by only 0.06 sd; at
# 1.5 % of the contrast, read noise 12 kept 9 of 14 rays per disk and read the
# radii +0.15 px large (measured). One disk's own spread, from ~14 rays, is too
# noisy a cut: at blur 2 px it let neighbours' light in, radii -0.25 px (ours)
RIM_TAIL_NOISE_SIGMAS = 2.0
# a neighbour's light reaches this many blur σ beyond its silhouette (Gaussian
# tail 0.13 % at 3σ); rays of a rim profile stop there (ours)
RIM_NEIGHBOUR_SIGMAS = 3.0
# ... unless that leaves fewer than this fraction of the sample's profiles (ours)
RIM_CUT_KEEP = 0.5
# ... and its own edge must have fallen below OUTSIDE_DARK_FRACTION of the
# contrast within RIM_FALL_PX of the steepest point, and not rise to it again
# (no touching neighbour). The distance is doubled until the rim sample has
# profiles, up to RIM_FALL_MAX_SIGMAS x the largest blur σ searched (6 px at
# 600 dpi; 21 px at 3600 dpi): a wide blur keeps the disk's own edge bright
# farther out (a fixed 1.5 px rejected every ray of a 1200-dpi scan, σ = 2.4
# px, and left its radii 7 px short; 6 px every ray at 3600 dpi; ours)
RIM_FALL_PX = 1.5  # (see above)
RIM_FALL_MAX_SIGMAS = 1.5  # (see above)
# an image's largest level is a saturation (of the sensor or the encoder) when
# at least this fraction of its pixels sit exactly at it (ours: an unsaturated
# 8-bit scan has a few pixels at its largest level, ~1e-6 of them; the bright
# 0.3 mm bevel look of bench_detect.py has 12 % at 255)
CLIP_PILEUP_FRACTION = 1e-4
# the image's common centre error (imaging.refine._common_centre_shift): the
# silhouette is measured in sectors of the sample disks' rims (ours: 8 resolve
# a first harmonic with 4 to spare; 32 rays per sector, most rims losing half
# to their touching neighbours), a disk counting when half its sectors fit
RIM_SECTORS = 8  # sectors of each sample rim
RIM_SECTOR_RAYS = 256  # rays per disk over the whole circle (32 per sector)
RIM_SECTOR_MIN = 4  # sectors a disk needs fitted
RIM_MIN_RAYS = 8  # fewer clean rays: the disk takes the scan's median rim offset (ours)
RIM_SIGMA_RANGE_PX = (0.3, 4.0)  # blur σ allowed in the free fit (px; ours, wide: issue 13 ≤ 3)
# ... up to this many mm at the scan's scale when that is more: a flatbed's optics
# blur is bounded in mm (0.05 mm in imaging.synthetic), so in px it grows with the
# dpi; at 2400 dpi (0.05 mm = 4.7 px) 4 px capped σ and left the radii 1.6 px
# short (ours: 2× the model's blur; 2.4 px < 4 px at 600 dpi)
RIM_SIGMA_MAX_MM = 0.1
RIM_BLUR_SAMPLE = 100  # disks whose fits give the image's blur σ and rim family (ours)
RIM_SIGMA_GRID = 13  # σ values of the family choice, geometric over RIM_SIGMA_RANGE_PX (x1.24)
# A ring→background step below this fraction of the whole face→background
# drop is no chamfer: a weak far "step" is light of a neighbour or the
# background's slope in the tail (measured: up to 0.023 on scans without a
# chamfer; synthetic chamfers give ≥ 0.08 in 99 % of disks)
RIM_MIN_STEP_FRACTION = 0.04
# A disk whose rim fit finds no segment (its silhouette at the face edge) in a
# scan where the disks' median segment level is above this x RIM_MIN_STEP_FRACTION
# of the drop, and most disks have one, lost the segment in its fit: it takes the
# scan's median offset (blur 2 px, 0.1-0.2 mm rings: 4 of the 8 worst disks of a
# scan found none and read 2.4-2.9 px short; radii -0.123 -> -0.087 px over six
# seeds of the looks benchmark; ours)
RIM_SEGMENT_CLEAR = 3.0
# The image's rim family is a ramp from the face level (an edge that darkens
# gradually) rather than a flat segment (a ring, a bevel, none) when the ramp's
# least total residual over the σ grid, summed over the sample disks, is below
# this x the flat one's: the flat family is kept unless the ramp fits clearly
# better (ours; the two are nearly degenerate under blur, see spec §9.1). On
# profiles cut at the neighbours' light (detect step 2, which decides) a blurred
# step without a rim gives 0.94-0.98 and a 0.1-0.2 mm ramp 0.80-0.85 (1500 and
# 3000 px scans, measured); at 0.95 an unchamfered 3000 px scan took the ramp
# and its radii came out 0.38 px large
RIM_RAMP_GAIN = 0.9
# A family choice is clear when one family's total residual is below this x the
# other's; then the profiles cut at the neighbours' light only measure σ again
# (uncut: 1.7-39 for flat rings, bevels and plain edges, 0.04-0.16 for 0.3 mm
# ramps; 0.58-1.04 for 0.1-0.2 mm ramps, which the cut profiles decide; ours)
RIM_FAMILY_CLEAR = 0.5
RIM_MIN_DISKS = 5  # fewer sample disks with a profile: the scan's σ is not measured (ours)
RIM_ITERATIONS = 12  # Levenberg–Marquardt iterations per start (ours; converges in ~5-10)
# The outline from the disks' contacts (imaging.contact_outline): one offset
# common to all disks replaces the rim fits when the N lowest gaps with it (N
# disks) pile up more sharply than with the fitted radii, and that pile is narrower
# than CONTACT_SPREAD_SIGMAS blur σ and lies within CONTACT_AGREE_SIGMAS σ of
# the fits' median offset (ours; bench_detect.py looks: the common-offset pile
# spreads 0.2-0.26 σ where the rims are machined alike, 0.45-0.55 σ where their
# widths are drawn per disk; the fits miss the silhouette by up to 0.65 σ on
# narrow rims, 0.4 σ at blur 3 px)
CONTACT_SPREAD_SIGMAS = 0.5  # (see above)
CONTACT_AGREE_SIGMAS = 1.5  # (see above)
# ... or, however sharp the fits' own pile, when it lies more than this many of
# its spreads off zero: then the fitted radii are alike but all wrong (a 0.15 mm
# ramp read as one blurred step: pile at +2.95 px, spread 0.15 px; where the fits
# are right it lies within 0.3 spreads of zero, up to 1 spread at noise 8; ours)
CONTACT_FIT_OFF_SPREADS = 2.0
# ... provided the common offset's pile is at most this many times as wide as the
# fits' (ours: 1.1 where the fits were wrong on blur 3 px and a 0.15 mm ramp, 2.1 on
# an evenly lit 0.2 mm ramp, whose fits were 0.7 px short: ρ −0.031; 6-12 for
# default-look disks held apart at equal gaps of 0.05-0.15 mm, where the fits were
# right and the contacts read the gaps as disk: radii +0.2 to +1.4 px)
# (a fits' pile that far off zero *below* it means overlapping disks: the contacts
# are then taken whatever CONTACT_AGREE_SIGMAS says; imaging.contact_outline)
CONTACT_OFF_ZERO_RATIO = 3.0
CONTACT_MIN_DISKS = 20  # fewer disks or neighbour pairs: no contact outline (ours)

# --------------------------------------------------------------------------
# Quality score and false-detection removal
# --------------------------------------------------------------------------
# score = (accepted-ray fraction / SCORE_RAYS_FULL, capped at 1)
#         x exp(-(fit rms / τ)^2) x min(1, contrast / median contrast)
# with τ and the median contrast measured on the image's own candidates
# (imaging/acceptance.py): no absolute pixel constant decides whether a disk exists.
SCORE_RAYS_FULL = 0.5  # half the rim free of neighbours counts as fully visible (ours)
# τ = RMS_SCALE_FACTOR x the median fit rms of the image's plausible candidates:
# the typical disk keeps exp(-1/9) = 0.9, one fitting 3x worse than its peers
# exp(-1) = 0.37 (ours). Synthetic scans fit to ~0.15 px (τ ≈ 0.45 px, close to
# the 0.5 px once fixed here), camera photos to ~0.6-1 px (measured).
RMS_SCALE_FACTOR = 3.0
# Bounds on that median, x the nominal radius: a perfectly sharp image still
# has a pixel-level edge scatter (0.002 r = 0.09 px at r = 47 px), and an
# image whose candidates fit worse than 5 % of r on average holds no circles
# to learn from (ours; coins: 0.02-0.04 r, beads 0.014 r, measured).
RMS_FLOOR_R = 0.002  # x r (ours, see above)
RMS_MAX_R = 0.05  # x r (ours, see above)
MIN_SCORE = 0.15  # below: rejected as a false detection (ours, measured on dust/scratches)
DOUBTFUL_SCORE = 0.4  # accepted, but below this: listed for a person to check (ours)
RADIUS_WINDOW_R = (0.85, 1.15)  # refined radius must lie in this window x the nearest size
# class (one size, a list) or of the given range's ends (ours)
MAX_SHIFT_R = 0.35  # refined centre may move at most this x r from the first pass (ours)
# A bright region left uncovered by the accepted circles, of this range x πr²,
# is refined as a disk the first pass missed (Hough dropped ~1 in 3 000, measured).
# Lower end below 0.5: a disk centred on the image border shows half its area,
# and the dark chamfer ring takes ~15 % of that off the bright region (ours).
FILL_IN_AREA = (0.35, 1.3)
# Second pass (imaging.missed_disks.material_candidates): disk material is what lies
# above the background by this fraction of the accepted disks' median contrast
# (ours: a face 5x darker than its peers still counts; the gaps' low-frequency
# variation is ~2 % of the contrast on the synthetic scans, measured)
MATERIAL_LEVEL = 0.08
# ... a disk "fits" where the material, the accepted disks erased, is at least
# this x the smallest expected radius deep (distance transform; ours: the dark
# chamfer ring and the blur take ~0.1 r off a face, a scratch more)
MATERIAL_FIT_R = 0.6
MATERIAL_RADIUS_PX = 12.0  # the second pass runs where disks are ≥ this radius (px; ours: speed)
MATERIAL_BG_STRIDE = 7  # every 7th uncovered pixel gives the background median (ours: speed)
MATERIAL_CLOSE_PX = 1  # closing radius (Hough-scale px) bridging scratches across a face (ours)
# Two accepted circles whose centres lie closer than this x the smallest expected
# radius overlap by more than 20 % of its diameter, which hard disks cannot: only
# the better score stays (the second pass, accepted on geometry, put two circles
# of score 0.03-0.05 between the disks of a blurred crystal, 1.1 r from them)
HARD_DISK_MIN_DIST_R = 1.6
# A disk's face must be brighter than its surroundings by this fraction of the
# image's 1st-99th percentile range (10 grey levels of a 0-255 scan; ours).
MIN_CONTRAST_FRACTION = 0.04

# --------------------------------------------------------------------------
# Wrong scale is never a silent success (imaging/scale_check.py)
# --------------------------------------------------------------------------
SCALE_CHECK_SIDE_PX = 1024  # the check runs on the image downscaled to this side (ours: speed)
SCALE_DT_TOP_FRACTION = 0.6  # blob size: distance-transform peaks ≥ this x their 99th pct (ours)
# Detected disks covering less than this fraction of the image's disk phase
# (Otsu) leave most of it unexplained (ours; a correct detection covers 0.79-0.99,
# measured on the fixtures and the real photos; a bidisperse photo read as one size 0.34)
SCALE_MIN_COVERAGE = 0.6  # (lowest correct: coins 0.79 on their textured background)
# The fitting scale is measured by a detection with a size range of this
# window x the blobs' diameter (ours: covers the blob bias of ~0.9 and its spread)
SCALE_REFIT_WINDOW_D = (0.8, 1.4)
# Usual flatbed settings; a suggested dpi within SCANNER_DPI_SNAP (relative)
# of one is given as that one (ours)
SCANNER_DPIS = (  # dpi
    75, 100, 150, 200, 240, 300, 400, 600, 800, 1200, 1600, 2400, 3200, 4800,
)
SCANNER_DPI_SNAP = 0.04  # relative (log) distance (ours)
# ... and the scale is wrong when the disks found around the blobs' size lie
# outside RADIUS_WINDOW_R x the expected diameters (imaging/scale_check.py)
# ρ at the detected and at the nominal diameters disagreeing by more than this
# is reported as a warning (issue 13: 0.005, half the paper's ±0.01)
RHO_NOMINAL_WARNING = 0.005
# two detected disks overlapping by more than this x the smaller diameter are
# reported (ours: hard disks do not overlap; 5 % is ~10x the radius error)
OVERLAP_WARNING_D = 0.05

# --------------------------------------------------------------------------
# Edge flag and measuring region (spec §5, §8)
# --------------------------------------------------------------------------
EDGE_MARGIN_PX = 2.0  # a disk whose rim comes closer than this to the border is `edge` (ours)
# The measuring region's margins and strips are shared with the simulation:
# compare.config.REGION_MARGIN_D, REGION_STRIP_D, REGION_BORDER_SLACK_D (spec §5).

# --------------------------------------------------------------------------
# Default region from the packing's own extent (imaging/region_extent.py)
# --------------------------------------------------------------------------
EXTENT_GRID_PX_PER_D = 8.0  # grid cells per disk diameter (ours: 1/8 d resolution, fast on A4)
EXTENT_CLOSE_D = 1.0  # closing disk, x d: fills the gaps between touching disks (ours)
EXTENT_SIMPLIFY_D = 0.1  # polygon simplification tolerance, x d (ours; well below 3 d)
# The rectangle is kept when at least this fraction of it lies inside the
# packing (≥ 2 d from its outline): a box packing keeps its rectangle (ours)
EXTENT_RECT_INSIDE_FRACTION = 0.99

# --------------------------------------------------------------------------
# Overlay
# --------------------------------------------------------------------------
OVERLAY_MAX_SIDE_PX = 3200  # larger scans are downscaled (A4: 43 px per 4 mm disk; ours)

# --------------------------------------------------------------------------
# Synthetic scans (imaging.synthetic). Modelling choices (ours) for a flatbed
# scanner looking up through the bottom glass plate at the flat ends of
# metallic cylinders: bright faces on the dark background seen through the
# gaps (the room behind the top plate). Reflectances are relative to a
# perfect face (1.0); grey levels are of 0-255.
# --------------------------------------------------------------------------
SYNTH_BACKGROUND_REFLECTANCE = 0.07  # dark gap between the disks
SYNTH_BACKGROUND_VARIATION = 0.3  # ± relative low-frequency variation of the background
SYNTH_FACE_REFLECTANCE_SD = 0.06  # per-disk reflectivity spread (faces tilted/oxidised differently)
SYNTH_FACE_TILT_SD = 0.04  # per-disk linear shading across the face (tilt), relative per radius
SYNTH_TEXTURE_AMPLITUDE = 0.03  # concentric machining marks on the faces, relative amplitude
SYNTH_TEXTURE_PERIOD_MM = 0.12  # their period (mm)
SYNTH_SPECULAR_AMPLITUDE = (0.1, 0.45)  # relative peak of the specular patch, uniform range
SYNTH_SPECULAR_SIZE_R = (0.15, 0.35)  # its Gaussian σ, x disk radius
SYNTH_SPECULAR_OFFSET_R = 0.5  # its centre lies within this x radius of the disk centre
# The chamfer (edge break) of a turned cylinder is a ~45° facet. Seen from
# below, it sends the scanner's near-vertical light sideways instead of back
# into the lens, so it shows as a flat ring much darker than the face, lit
# only by scattered light (still a little brighter than the open gaps), not
# as a gradual darkening. Width per disk: 0.1-0.2 mm, i.e. 2.4-4.7 px at
# 600 dpi (ours: a typical 0.1-0.2 mm x 45° edge break on 4-6 mm rod).
SYNTH_RIM_WIDTH_MM = (0.10, 0.20)  # chamfer ring width (mm), uniform range per disk
SYNTH_RIM_DEPTH = (0.70, 0.85)  # reflectance lost on the ring: it keeps 15-30 % of the face
# The side of the facet facing the one-sided lamp catches more scattered
# light: the ring level is modulated by ± this x depth (ours; ±21-26 %).
SYNTH_LAMP_ASYMMETRY = 0.3
# A polished bevel (rim_profile "bright") reflects the lamp better than the
# face: the ring is 1 + this x depth of the face (ours; 1.35-1.43)
SYNTH_BRIGHT_BEVEL_GAIN = 0.5
SYNTH_LAMP_ANGLE_DEG = 90.0  # direction the lamp light comes from (90°: +y, the scan direction)
SYNTH_VIGNETTING = 0.12  # illumination falls by this fraction at the ends of the lamp (x)
SYNTH_SCAN_DRIFT = 0.05  # ± linear drift of the lamp along the scan (y)
SYNTH_BLUR_MM = 0.05  # optics blur σ (mm): ~1.2 px at 600 dpi
SYNTH_MIN_BLUR_PX = 0.6  # at low dpi the pixel integration still blurs (ours)
SYNTH_BLACK_LEVEL = 8.0  # grey level of zero reflectance
SYNTH_WHITE_LEVEL = 205.0  # grey level of a perfect face at full illumination (specular saturates)
SYNTH_READ_NOISE = 1.5  # sensor read noise σ (grey levels)
SYNTH_SHOT_NOISE = 0.03  # shot-noise variance per grey level (σ ≈ 2.9 at grey 200)
SYNTH_COLUMN_GAIN_SD = 0.004  # fixed-pattern gain spread of the CCD columns
SYNTH_ROW_OFFSET_SD = 0.3  # lamp flicker: per-row offset σ (grey levels)
SYNTH_DUST_PER_CM2 = 2.0  # dust specks per cm² of glass
SYNTH_DUST_RADIUS_MM = (0.01, 0.15)  # their radii (mm), log-uniform
SYNTH_FIBRES_PER_CM2 = 0.05  # lint fibres per cm²
SYNTH_FIBRE_LENGTH_MM = (0.5, 3.0)  # their lengths (mm)
SYNTH_SCRATCHES = 2  # scratches on the glass per scan
SYNTH_DUST_LEVEL = 0.3  # reflectance that dust and fibres blend towards (dark on a face)
SYNTH_SCRATCH_LEVEL = 0.45  # reflectance that a scratch blends towards
SYNTH_WALL_REFLECTANCE = 0.5  # container wall seen from below (e.g. an aluminium bar)
