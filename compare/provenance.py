"""Where an output came from: the distribution's name, installed version and code.

Every output file carries these (spec §8), so a result can be traced back to
the code that wrote it; :func:`code_fingerprint` tells two checkouts of the
same version apart (a rerun that skips finished work compares it).
"""

from __future__ import annotations

import hashlib
from functools import cache
from importlib import metadata, util
from pathlib import Path

__all__ = ["DISTRIBUTION", "code_fingerprint", "package_version"]

#: Name of the distribution on PyPI / in ``pyproject.toml``.
DISTRIBUTION = "granular-compaction"


def package_version() -> str:
    """Installed version of the distribution, or ``"unknown"`` when it is not installed.

    Returns
    -------
    str
        The version string of :data:`DISTRIBUTION` (``importlib.metadata``);
        ``"unknown"`` when the code runs from a checkout that was never
        installed (``pip install -e .`` fixes that).
    """
    try:
        return metadata.version(DISTRIBUTION)
    except metadata.PackageNotFoundError:  # pragma: no cover - a bare checkout
        return "unknown"


@cache
def code_fingerprint(packages: tuple[str, ...]) -> str:
    """SHA-256 (hex, first 16 digits) of the Python sources of ``packages``.

    Parameters
    ----------
    packages : tuple of str
        Importable package names, e.g. ``("imaging", "compare")``.

    Returns
    -------
    str
        A digest of every ``*.py`` file of those packages (relative path and
        bytes, in sorted order): the same for the same code, whatever the
        version string says (an editable checkout keeps its version while its
        code changes). Computed once per process.
    """
    h = hashlib.sha256()
    for name in packages:
        spec = util.find_spec(name)
        if spec is None or not spec.submodule_search_locations:
            raise ValueError(f"code_fingerprint: {name!r} is not an importable package.")
        root = Path(next(iter(spec.submodule_search_locations)))
        for path in sorted(root.rglob("*.py")):
            h.update(f"{name}/{path.relative_to(root).as_posix()}".encode())
            h.update(path.read_bytes())
    return h.hexdigest()[:16]
