"""Real photographs with hand-checked truth (fixtures/real/README.md): every disk a person sees.

The detector runs with the same parameters on every photo except what a user
would say about it: the disk size in px (these photos have no physical
scale) as one size, a list of size classes or a range. Every ``full`` disk
(whole rim visible) must be found, and every detection must be a disk of the
truth table (``full``, ``dim`` or ``cut``): nothing else.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from scipy.spatial import cKDTree

from imaging.detect import locate_file
from imaging.truth_match import match_centers

REAL = Path(__file__).resolve().parents[1] / "fixtures" / "real"

#: image -> what a user would say about it (disk diameters in px)
PHOTOS = {
    "coins/coins.png": "36-64",  # several coin sizes: a range
    "pegs-step09/Step09-0001.jpg": "100,150",  # bidisperse: two classes
    "beads/DSC00002.JPG": "105-235",  # polydisperse beads: a range
    "beads/DSC00005.JPG": "105-235",
}
#: centre error allowed, x the disk's radius: the issue's 2 % for the typical
#: disk (median), and for every disk the scale of the departures from a circle
#: of these objects (coins' bumps and flats, dark rim rings: up to ~8 % of r
#: between two independent fits, fixtures/real/README.md)
MEDIAN_CENTRE_ERROR_R = 0.02
MAX_CENTRE_ERROR_R = 0.08
#: a detection within this x r of a truth disk's (approximate) centre is that disk
MATCH_R = 0.3


@pytest.fixture(scope="module", params=sorted(PHOTOS))
def photo(request):
    name = request.param
    truth = pd.read_csv(REAL / name.replace(Path(name).suffix, ".truth.csv"))
    det = locate_file(REAL / name, diameter_px=PHOTOS[name])
    return name, truth, det


def test_camera_photo_has_no_scale(photo):
    _, _, det = photo
    params = det.attrs["params"]
    assert params["dpi"] is None and params["size_unit"] == "px"
    assert det[["x_mm", "y_mm", "d_mm"]].isna().all().all()


def test_every_fully_visible_disk_found(photo):
    name, truth, det = photo
    full = truth[truth.visibility == "full"]
    assert len(full) >= 20, name
    m = match_centers(
        full[["x_px", "y_px"]].to_numpy(),
        det[["x_px", "y_px"]].to_numpy(),
        MATCH_R * float(full.r_px.min()),
    )
    missed = sorted(set(range(len(full))) - set(m.pairs[:, 0].tolist()))
    assert m.n_matched == len(full), f"{name}: full disks missed: {full.iloc[missed]}"


def test_nothing_but_disks_detected(photo):
    name, truth, det = photo
    dist, j = cKDTree(truth[["x_px", "y_px"]].to_numpy()).query(det[["x_px", "y_px"]].to_numpy())
    false = dist > MATCH_R * truth.r_px.to_numpy()[j]
    assert not false.any(), f"{name}: detections on no disk at {det[false][['x_px', 'y_px']]}"
    assert len(set(j)) == len(j), f"{name}: one disk detected twice"


def test_centres_of_full_disks(photo):
    name, truth, det = photo
    full = truth[truth.visibility == "full"]
    dist, _ = cKDTree(det[["x_px", "y_px"]].to_numpy()).query(full[["x_px", "y_px"]].to_numpy())
    rel = dist / full.r_px.to_numpy()
    assert np.median(rel) <= MEDIAN_CENTRE_ERROR_R, (name, np.median(rel))
    assert rel.max() <= MAX_CENTRE_ERROR_R, (name, rel.max())


def test_size_classes_of_the_bidisperse_photo():
    det = locate_file(REAL / "pegs-step09/Step09-0001.jpg", diameter_px="100,150")
    d = 2.0 * det.r_px.to_numpy()
    cls = det.size_class.to_numpy()
    assert set(cls) == {0, 1}
    # every disk in the class whose nominal size is nearer its diameter
    assert np.all(np.abs(np.log(d / np.where(cls == 1, 150.0, 100.0)))
                  <= np.abs(np.log(d / np.where(cls == 1, 100.0, 150.0))))
