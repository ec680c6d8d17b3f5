"""Cell grid and neighbourhood arrays of the engine (private; see :mod:`granular._engine`).

Which disks a prediction looks at: each disk's cell, the neighbourhood arrays
``nbc``/``nbn`` and the entry positions ``epos``; their construction
(``assign_cells``, ``build_cells``), their update at a cell crossing
(``_nbh_move``; ``_nbh_remove`` and ``_nbh_insert`` on grids under 3 x 3 cells),
the room tests that come before it, the shift tables of the entries
(``set_shifts``) and the widening of full arrays (``widen_nbh``).

* **Cell grid** with square-ish cells of side ≥ d; x is periodic with ``nx``
  columns; rows are periodic with ``ny`` rows when y is periodic, otherwise the
  (unbounded) row index ``kr`` is hashed modulo ``ny`` (an "infinitely tall" grid:
  a disk far above lands in the same hashed cell as low disks, which only costs
  a rejected pair test).  Pair images are chosen from the column/row offsets, so
  the 3 x 3 neighbourhood is correct for any nx, ny ≥ 1.
* **Neighbourhood arrays** instead of per-cell linked lists: ``nbc[c, :nbn[c]]``
  lists every disk of the 3 x 3 cells around cell c, each entry an int32
  ``(j << 8) | (slot << 4) | shift`` (the periodic image to use is in the entry).
  A prediction reads one contiguous array and makes one combined test per
  candidate before the sqrt; walking nine short linked lists mispredicted a
  branch at the end of each list.  Measured on the elastic gas at N = 4000:
  238 -> 164 ns per prediction, 1.22e6 -> 1.31e6 collisions/s.  A
  disk sits in nine arrays and ``epos[j, slot]`` says where: a cell crossing
  shifts the block (six entries rewritten in place, three O(1) swap-removals,
  three appends; grids under 3 x 3 cells re-list the disk).  A crossing into a
  full array returns RC_GROW and the caller widens the arrays.  Limits: N + bed
  disks < 2**23, at most NBH_MAX_CAP entries per array (int16 positions).
"""

from __future__ import annotations

import math

import numpy as np

from compare.jit import njit
from granular._layout import (
    FX,
    FY,
    I_M,
    I_NX,
    I_NY,
    I_PERY,
    ICELL,
    ICI,
    IKR,
    P_CH,
    P_CW,
    P_H,
    P_L,
    P_SHX,
    P_SHY,
    _aligned_zeros,
)

# neighbourhood arrays: at least this many int32 entries per cell (16 = one cache
# line), and this much room above the largest count at construction; a crossing
# that would overflow returns RC_GROW and the caller widens.  Measured: slack 3
# keeps the elastic gas at 16 entries, 9 doubled them and cost 8 % at N = 16000
NBH_MIN_CAP = 16
NBH_SLACK = 3
# entry positions ``epos`` are int16 in 32-byte rows (one cache line per disk;
# int32 rows of 36 bytes straddled lines: measured 1.98e6 -> 2.00e6 coll/s)
NBH_MAX_CAP = 32767


@njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def _wrap(a, n):
    """Periodic index a in [-1, n] -> (a mod n, image code): 2 if a wrapped up
    from -1 (seen from there the disk is one period further on), 0 if it wrapped
    down from n, 1 if it did not wrap."""
    if a < 0:
        return a + n, 2
    if a >= n:
        return a - n, 0
    return a, 1


@njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def _cell_index(ci, kr, ny, per_y):
    """Index of cell (column ci, row kr)'s neighbourhood array, ``ist[:, ICELL]``:
    rows are periodic (kr in [0, ny)) or hashed modulo ny."""
    return ci * ny + (kr if per_y != 0 else kr % ny)


@njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def _nbh_target(ci, kr, slot, nx, ny, per_y):
    """Cell A whose neighbourhood array lists a disk of cell (ci, kr) through
    ``slot`` = 3 (dc + 1) + (dr + 1), A = (ci + dc, kr + dr) wrapped, and the
    shift code ``(ix << 2) | iy``: seen from A the disk is at x + (ix - 1) L,
    y + (iy - 1) H (the image a disk of A meets across the periodic edge)."""
    ac, ix = _wrap(ci + slot // 3 - 1, nx)
    if per_y != 0:
        ar, iy = _wrap(kr + slot % 3 - 1, ny)
    else:
        ar = (kr + slot % 3 - 1) % ny
        iy = 1
    return ac * ny + ar, (ix << 2) | iy


@njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def _nbh_insert(nbc, nbn, epos, j, ci, kr, nx, ny, per_y):
    """List disk j (in cell (ci, kr)) in the 9 neighbourhood arrays around it."""
    for slot in range(9):
        c, sc = _nbh_target(ci, kr, slot, nx, ny, per_y)
        m = nbn[c]
        nbc[c, m] = (j << 8) | (slot << 4) | sc
        epos[j, slot] = m
        nbn[c] = m + 1


@njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def _nbh_drop(nbc, nbn, epos, c, m):
    """Remove entry m of cell c's array: the array's last entry takes its place
    and that entry's position record is updated."""
    last = nbn[c] - 1
    code = nbc[c, last]
    nbc[c, m] = code
    epos[code >> 8, (code >> 4) & 15] = m
    nbn[c] = last


@njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def _nbh_remove(nbc, nbn, epos, j, ci, kr, nx, ny, per_y):
    """Undo ``_nbh_insert`` of disk j (cell (ci, kr))."""
    for slot in range(9):
        c, _sc = _nbh_target(ci, kr, slot, nx, ny, per_y)
        _nbh_drop(nbc, nbn, epos, c, epos[j, slot])


def _slot_step(slot: int, off: int) -> bool:
    """Slot ``slot + off`` is a slot of the same 3 x 3 block (off = +-3: one
    column, off = +-1: one row within the column)."""
    if off in (3, -3):
        return 0 <= slot + off <= 8
    return 0 <= slot % 3 + off <= 2


def _move_tables() -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Slot tables of a cell crossing, one row per direction q = type - EV_XP
    (+x, -x, +y, -y; slot offset ``MOVE_OFF[q]``): the 3 slots of the old
    block that leave it (``MOVE_DROP``), the 6 new slots s that keep their
    entry from old slot s + off (``MOVE_KEEP``, in an order that reads each
    source before it is overwritten) and the 3 new slots that get a new entry
    (``MOVE_ADD``).  Tables instead of per-slot tests on the direction: those
    tests were branches that the random direction made unpredictable."""
    offs = np.array([3, -3, 1, -1], dtype=np.int64)
    drop = np.zeros((4, 3), dtype=np.int64)
    keep = np.zeros((4, 6), dtype=np.int64)
    add = np.zeros((4, 3), dtype=np.int64)
    for q, off in enumerate(offs):
        drop[q] = [s for s in range(9) if not _slot_step(s, -off)]
        order = range(9) if off > 0 else range(8, -1, -1)
        keep[q] = [s for s in order if _slot_step(s, off)]
        add[q] = [s for s in order if not _slot_step(s, off)]
    return offs, drop, keep, add


MOVE_OFF, MOVE_DROP, MOVE_KEEP, MOVE_ADD = _move_tables()


@njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def _nbh_move(nbc, nbn, epos, j, ci0, kr0, ci1, kr1, q, nx, ny, per_y):
    """Move disk j's entries from the block around cell (ci0, kr0) to the block
    around the adjacent cell (ci1, kr1) in direction q, for grids of at least
    3 x 3 cells: new slot s is old slot s + MOVE_OFF[q].  The six shared cells
    keep their entry, rewritten with the new slot and shift; three entries are
    removed and three appended (the appended cells are the new row, distinct
    from the kept ones, so the order of the two loops does not matter)."""
    off = MOVE_OFF[q]
    for r in range(3):
        slot = MOVE_DROP[q, r]
        c, _sc = _nbh_target(ci0, kr0, slot, nx, ny, per_y)
        _nbh_drop(nbc, nbn, epos, c, epos[j, slot])
    for r in range(6):
        slot = MOVE_KEEP[q, r]
        c, sc = _nbh_target(ci1, kr1, slot, nx, ny, per_y)
        m = epos[j, slot + off]
        nbc[c, m] = (j << 8) | (slot << 4) | sc
        epos[j, slot] = m
    for r in range(3):
        slot = MOVE_ADD[q, r]
        c, sc = _nbh_target(ci1, kr1, slot, nx, ny, per_y)
        m = nbn[c]
        nbn[c] = m + 1
        nbc[c, m] = (j << 8) | (slot << 4) | sc
        epos[j, slot] = m


@njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def _nbh_move_fits(nbn, cap, ci1, kr1, q, nx, ny, per_y):
    """Whether ``_nbh_move`` into cell (ci1, kr1) in direction q finds room:
    only its three appended entries add to an array."""
    room = True
    for r in range(3):
        c, _sc = _nbh_target(ci1, kr1, MOVE_ADD[q, r], nx, ny, per_y)
        room &= nbn[c] < cap
    return room


@njit(cache=True, _nrt=False, error_model="numpy")
def _nbh_fits(nbn, cap, ci, kr, ci_new, kr_new, nx, ny, per_y):
    """Whether moving a disk from cell (ci, kr) to (ci_new, kr_new) keeps every
    neighbourhood array within ``cap`` entries."""
    roomy = True
    for slot in range(9):
        c, _sc = _nbh_target(ci_new, kr_new, slot, nx, ny, per_y)
        if nbn[c] > cap - 9:
            roomy = False
    if roomy:
        return True
    for slot in range(9):
        c, _sc = _nbh_target(ci_new, kr_new, slot, nx, ny, per_y)
        add = 0
        for s2 in range(9):
            c2, _sc2 = _nbh_target(ci_new, kr_new, s2, nx, ny, per_y)
            if c2 == c:
                add += 1
            c2, _sc2 = _nbh_target(ci, kr, s2, nx, ny, per_y)
            if c2 == c:
                add -= 1
        if nbn[c] + add > cap:
            return False
    return True


@njit(cache=True, _nrt=False, error_model="numpy")
def assign_cells(fs, ist, nbn, fpar, ipar):
    """Assign cells to all M disks (mobile then bed) and count the entries of
    every neighbourhood array into ``nbn``; returns the largest count."""
    M = ipar[I_M]
    nx = ipar[I_NX]
    ny = ipar[I_NY]
    per_y = ipar[I_PERY]
    cw = fpar[P_CW]
    ch = fpar[P_CH]
    nbn[:] = 0
    for i in range(M):
        ci = int(fs[i, FX] // cw)
        if ci < 0:
            ci = 0
        if ci >= nx:
            ci = nx - 1
        kr = int(fs[i, FY] // ch)
        if per_y != 0:
            if kr < 0:
                kr = 0
            if kr >= ny:
                kr = ny - 1
        ist[i, ICI] = ci
        ist[i, IKR] = kr
        ist[i, ICELL] = _cell_index(ci, kr, ny, per_y)
        for slot in range(9):
            c, _sc = _nbh_target(ci, kr, slot, nx, ny, per_y)
            nbn[c] += 1
    most = 0
    for c in range(nbn.size):
        if nbn[c] > most:
            most = nbn[c]
    return most


@njit(cache=True, _nrt=False, error_model="numpy")
def build_cells(fs, ist, nbc, nbn, epos, fpar, ipar):
    """Fill the neighbourhood arrays from the cells of ``assign_cells`` (``nbc``
    must have at least its returned number of columns)."""
    M = ipar[I_M]
    nx = ipar[I_NX]
    ny = ipar[I_NY]
    per_y = ipar[I_PERY]
    nbn[:] = 0
    for i in range(M):
        _nbh_insert(nbc, nbn, epos, i, ist[i, ICI], ist[i, IKR], nx, ny, per_y)


def set_shifts(fpar: np.ndarray) -> None:
    """Fill the shift tables of fpar from its period L and height H: a
    neighbourhood entry with shift code (ix << 2) | iy is seen at
    x + (ix - 1) L, y + (iy - 1) H."""
    for code in range(16):
        fpar[P_SHX + code] = ((code >> 2) - 1) * fpar[P_L]
        fpar[P_SHY + code] = ((code & 3) - 1) * fpar[P_H]


def widen_nbh(nbc: np.ndarray, need: int) -> np.ndarray:
    """Neighbourhood arrays with room for ``need`` entries per cell plus slack
    (a multiple of 16 int32 = whole cache lines), the entries of ``nbc`` kept."""
    cap = max(NBH_MIN_CAP, 16 * math.ceil((need + NBH_SLACK) / 16))
    if cap > NBH_MAX_CAP:
        raise ValueError(f"a cell's 3 x 3 neighbourhood would list {need} disks; the engine "
                         f"holds at most {NBH_MAX_CAP} (are the disks spread far above the "
                         f"grid, so that many share a hashed row?).")
    out = _aligned_zeros((nbc.shape[0], cap), np.int32)
    out[:, : nbc.shape[1]] = nbc
    return out
