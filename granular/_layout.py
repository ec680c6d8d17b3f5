"""Layout of the event-driven engine's arrays (private; see :mod:`granular._engine`).

The column indices of the state arrays ``fs`` and ``ist``, the status and event
type codes, the slots of the parameter arrays ``fpar``/``ipar`` and of the
counters ``stats``/``fstats``, and the allocation of all the kernel arrays
(cache-line aligned).

* **Flat state, delayed states** (Lubachevsky 1991).  ``fs[i] = (x, y, vx, vy, ω,
  t_local, t_last_collision, status)`` (status mirrored as a float so the
  neighbour loop touches one cache line per neighbour) is disk i's state at its own last event time;
  a disk is advanced only when it takes part in an event.  ``ist[i] = (status,
  column, row, counter, n_low, n_collisions, n_fast, cell)`` (cell = the index
  of its neighbourhood array, column * ny + row mod ny, kept so that no
  prediction divides by ny).  Rows 0..N-1 are the
  mobile disks, rows N..M-1 the bed disks (status FIXED).  One 64-byte row per
  disk and dtype, so a disk's state is one cache line.
"""

from __future__ import annotations

import math

import numpy as np

# ---- column indices of fs (float64 state) ----
FX, FY, FVX, FVY, FW, FT, FTC, FST = 0, 1, 2, 3, 4, 5, 6, 7
NF = 8
# ---- column indices of ist (int64 state) ----
IST, ICI, IKR, ICNT, ILOW, INCOLL, IFAST, ICELL = 0, 1, 2, 3, 4, 5, 6, 7
NI = 8
# ---- status ----
MOVING, FROZEN, FIXED = 0, 1, 2
# ---- event types (ei[:, 0]) ----
EV_NONE, EV_PAIR, EV_STATIC, EV_FLOOR, EV_XP, EV_XM, EV_YP, EV_YM = 0, 1, 2, 3, 4, 5, 6, 7
# ---- fpar ----
(P_D, P_L, P_H, P_G, P_EPS0, P_MU, P_BETA0, P_V0, P_Q, P_CW, P_CH, P_VCUT, P_VDET,
 P_ETT, P_ETR, P_ZDT, P_OVTOL) = range(17)
P_SHX = 17  # fpar[P_SHX + code & 15]: x shift of a neighbourhood entry (see set_shifts)
P_SHY = 33  # fpar[P_SHY + code & 15]: its y shift
P_SGAP, P_STOL = 49, 50  # balance test of the rest rule: contact gap / d, tolerance
NFPAR = 51
# ---- ipar ----
I_N, I_M, I_NX, I_NY, I_PERY, I_FLOOR, I_LEAF0, I_RESTN, I_ZENON, I_STAB, I_KICKN = range(11)
NIPAR = 11
# ---- stats (int64) ----
(S_EVENTS, S_PAIR, S_WALL, S_FLOOR, S_BED, S_RESTOBS, S_CELL, S_STALE, S_OVERLAP,
 S_CLAMP, S_GRAZE, S_DETACH, S_ELASTIC, S_FREEZE, S_FORCED, S_NMOVING, S_POPPED,
 S_VETO, S_RELEASE, S_KICK) = range(20)
NSTATS = 20
STAT_NAMES = ("events", "pair_collisions", "wall_collisions", "floor_collisions",
              "bed_collisions", "rest_disk_collisions", "cell_crossings", "stale_events",
              "overlap_corrections", "time_clamps", "grazes_skipped", "detachments",
              "elastic_cutoffs", "freezes", "forced_rests", "n_moving", "popped",
              "rest_vetoes", "releases", "release_kicks")
# ---- fstats ----
F_TIME, F_VIRIAL, F_MAXOVL, F_KICK = 0, 1, 2, 3
NFSTATS = 4

INF = math.inf  # no event (et), no contact


def _aligned_zeros(shape, dtype, align=64):
    """Zeroed C-contiguous array whose data starts on a cache-line boundary, so
    each 64-byte disk row of ``fs``/``ist`` is exactly one cache line."""
    dtype = np.dtype(dtype)
    nbytes = int(np.prod(shape)) * dtype.itemsize
    buf = np.zeros(nbytes + align, dtype=np.uint8)
    off = (-buf.ctypes.data) % align
    return buf[off:off + nbytes].view(dtype).reshape(shape)


def empty_arrays(M: int, N: int, P: int, ncells: int):
    """Allocate the kernel arrays for M disks (N mobile), P calendar leaves (a
    power of 4) and ncells cells: float state, int state, events, neighbourhood
    arrays with 0 columns (see ``widen_nbh``), their counts, entry positions,
    tournament tree (winner indices and keys)."""
    fs = _aligned_zeros((M, NF), np.float64)
    ist = _aligned_zeros((M, NI), np.int64)
    et = _aligned_zeros((max(P, N + 1),), np.float64)  # 4-disk groups on 32-byte lines
    et[:] = np.inf
    ei = np.zeros((N + 1, 3), dtype=np.int64)
    nbc = np.zeros((ncells, 0), dtype=np.int32)
    nbn = np.zeros(ncells, dtype=np.int64)
    epos = _aligned_zeros((M, 16), np.int16)  # slots 0..8 used (see NBH_MAX_CAP)
    # the 4-ary tree's internal nodes, placed so that each group of four
    # siblings 4k+1 .. 4k+4 (32 bytes) starts on a 32-byte boundary: one cache
    # line per match
    nodes = (P - 1) // 3
    tree = _aligned_zeros((nodes + 3,), np.int64)[3:]
    tk = _aligned_zeros((nodes + 3,), np.float64)[3:]
    tk[:] = np.inf
    return fs, ist, et, ei, nbc, nbn, epos, tree, tk

