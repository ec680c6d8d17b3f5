"""Event calendar of the engine (private; see :mod:`granular._engine`).

The tournament tree that gives the moving disk with the earliest event:
``_tree_build`` fills it, ``_tree_update`` replays one disk's path after its
event time changed, ``_match4`` is one match.

* **Calendar**: complete 4-ary tournament tree over the N mobile disks (leaf i
  = disk i, read straight from ``et``; each internal node = index and time of
  its subtree's earliest event, ties to the lower index so runs are
  deterministic).  O(log N) per update.
"""

from __future__ import annotations

from compare.jit import njit


@njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def _match4(k0, k1, k2, k3, i0, i1, i2, i3):
    """Winner (key, index) of four (key, index) pairs; ties to the leftmost.
    Selects between preloaded values, so no branch (with a binary tree looking
    up ``et[tree[child]]`` the calendar was 24 % of the gas run, measured with
    perf; four-way halves the levels)."""
    a = k1 < k0
    ka = k1 if a else k0
    ia = i1 if a else i0
    b = k3 < k2
    kb = k3 if b else k2
    ib = i3 if b else i2
    c = kb < ka
    return (kb if c else ka), (ib if c else ia)


@njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def _tree_update(tree, tk, et, B, i):
    """Disk i's key et[i] changed: replay the matches on its path to the root.

    A 4-ary tournament tree over the P (a power of 4, >= 4) slots of ``et``
    (disks, then padding at inf): the B = (P - 1) / 3 internal nodes hold their
    subtree's winner, index in ``tree`` and key in ``tk``; node k's children
    are 4k+1 .. 4k+4, the root is node 0, and the children B .. B + P - 1 are
    the disks themselves, read straight from ``et`` (disks 4m .. 4m + 3 are one
    group of 32 bytes; a stored leaf level would duplicate ``et`` and cost a
    cache line per update).  Ties go to the leftmost child, i.e. the lower disk
    index.  Stops once a node is unchanged: its ancestors then see the same
    keys as before."""
    k = (B + i - 1) >> 2
    f = i & ~3  # the first disk of i's group, 4 k + 1 - B
    key, idx = _match4(et[f], et[f + 1], et[f + 2], et[f + 3], f, f + 1, f + 2, f + 3)
    if key == tk[k] and idx == tree[k]:
        return
    tk[k] = key
    tree[k] = idx
    while k > 0:
        k = (k - 1) >> 2
        f = 4 * k + 1
        key, idx = _match4(tk[f], tk[f + 1], tk[f + 2], tk[f + 3],
                           tree[f], tree[f + 1], tree[f + 2], tree[f + 3])
        if key == tk[k] and idx == tree[k]:
            return
        tk[k] = key
        tree[k] = idx


@njit(cache=True, _nrt=False, error_model="numpy")
def _tree_build(tree, tk, et, B):
    """Fill the internal nodes from ``et`` (its P = 3 B + 1 slots)."""
    for k in range(B - 1, -1, -1):
        f = 4 * k + 1
        if f >= B:  # children are disks
            g = f - B
            key, idx = _match4(et[g], et[g + 1], et[g + 2], et[g + 3], g, g + 1, g + 2, g + 3)
        else:
            key, idx = _match4(tk[f], tk[f + 1], tk[f + 2], tk[f + 3],
                               tree[f], tree[f + 1], tree[f + 2], tree[f + 3])
        tree[k] = idx
        tk[k] = key
