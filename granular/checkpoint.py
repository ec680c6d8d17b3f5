"""Checkpoints of a tapping run: everything needed to continue bit for bit.

Between taps every disk is at rest, so the engine state is just the static
packing (positions, at-rest flags, the bed). A checkpoint stores it together
with the random generator's exact state (``bit_generator.state``), the index
of the last finished tap, the per-tap table so far, the number of valid frames
of the partial GSD file, and a hash of the run's parameters (a checkpoint is
only resumed by the same run). Resuming rebuilds the generator from that state
and continues with the next tap, so the continuation draws exactly the numbers
an uninterrupted run would have drawn.

File format: a NumPy ``.npz`` (no pickles) with the arrays plus one JSON
string ``meta``; written atomically (:func:`compare.fileio.atomic_path`), so a
kill during the write leaves the previous checkpoint intact.
"""

from __future__ import annotations

import hashlib
import json
import os
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from compare.fileio import UnreadableFileError, atomic_path

__all__ = [
    "Checkpoint",
    "generator_from_state",
    "load_checkpoint",
    "params_hash",
    "save_checkpoint",
]

#: Format tag stored in every checkpoint; bump when the layout changes.
FORMAT = "granular-tapping-checkpoint/1"


def params_hash(params: dict) -> str:
    """SHA-256 of the canonical JSON of ``params`` (hex)."""
    text = json.dumps(params, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def generator_from_state(state: dict) -> np.random.Generator:
    """A ``numpy.random.Generator`` whose bit generator has exactly ``state``.

    Parameters
    ----------
    state : dict
        ``Generator.bit_generator.state`` as saved (names the bit generator,
        e.g. ``"PCG64"``).
    """
    name = state.get("bit_generator")
    cls = getattr(np.random, str(name), None)
    if cls is None or not isinstance(cls, type) or not issubclass(cls, np.random.BitGenerator):
        raise ValueError(f"unknown bit generator {name!r} in checkpoint state.")
    bg = cls()
    bg.state = state
    return np.random.Generator(bg)


@dataclass
class Checkpoint:
    """State of a run after tap ``tap``.

    Attributes
    ----------
    params_hash : str
        :func:`params_hash` of the run's parameters.
    tap : int
        Last finished tap (0 = settled initial state).
    n_frames : int
        Valid frames in the partial GSD file.
    rng_state : dict
        ``bit_generator.state`` after tap ``tap``.
    positions : ndarray, shape (N, 2)
        Disk centres of the static packing, units of L.
    at_rest : ndarray of bool, shape (N,)
        Engine at-rest flags (all True after a completed settle).
    bed_x : ndarray, shape (M,)
        Bed-disk x centres, units of L.
    table : dict of str -> ndarray
        Per-tap columns so far (``tap, xi, rho, events, seconds``).
    extra : dict
        JSON-serialisable run bookkeeping (e.g. closest density seen).
    """

    params_hash: str
    tap: int
    n_frames: int
    rng_state: dict
    positions: np.ndarray
    at_rest: np.ndarray
    bed_x: np.ndarray
    table: dict = field(default_factory=dict)
    extra: dict = field(default_factory=dict)


def save_checkpoint(path: str | os.PathLike, ckpt: Checkpoint) -> Path:
    """Write ``ckpt`` to ``path`` (``.npz``) atomically; return the path."""
    meta = {
        "format": FORMAT,
        "params_hash": ckpt.params_hash,
        "tap": int(ckpt.tap),
        "n_frames": int(ckpt.n_frames),
        "rng_state": ckpt.rng_state,
        "table_columns": list(ckpt.table),
        "extra": ckpt.extra,
    }
    arrays = {
        "meta": np.array(json.dumps(meta, sort_keys=True)),
        "positions": np.asarray(ckpt.positions, dtype=np.float64),
        "at_rest": np.asarray(ckpt.at_rest, dtype=bool),
        "bed_x": np.asarray(ckpt.bed_x, dtype=np.float64),
    }
    for k, v in ckpt.table.items():
        arrays["table/" + k] = np.asarray(v)
    with atomic_path(path, suffix=".npz") as tmp:
        with open(tmp, "wb") as fh:
            np.savez(fh, **arrays)
            fh.flush()
            os.fsync(fh.fileno())
    return Path(path)


def load_checkpoint(path: str | os.PathLike) -> Checkpoint:
    """Read a checkpoint written by :func:`save_checkpoint`.

    Raises
    ------
    compare.fileio.UnreadableFileError
        (a ValueError) If the file is not a checkpoint of this format.
    """
    try:
        with np.load(path, allow_pickle=False) as z:
            meta = json.loads(str(z["meta"][()]))
            arrays = {k: z[k] for k in z.files}
    except (OSError, KeyError, ValueError, zipfile.BadZipFile, EOFError) as exc:
        raise UnreadableFileError(
            f"{path} is not a readable tapping checkpoint ({exc}).") from exc
    if meta.get("format") != FORMAT:
        raise UnreadableFileError(
            f"{path} has checkpoint format {meta.get('format')!r}, expected {FORMAT!r}."
        )
    return Checkpoint(
        params_hash=meta["params_hash"],
        tap=int(meta["tap"]),
        n_frames=int(meta["n_frames"]),
        rng_state=meta["rng_state"],
        positions=arrays["positions"],
        at_rest=arrays["at_rest"],
        bed_x=arrays["bed_x"],
        table={k: arrays["table/" + k] for k in meta["table_columns"]},
        extra=meta.get("extra", {}),
    )
