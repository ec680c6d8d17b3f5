"""Where an output came from: the distribution's name and installed version.

Every output file carries these (spec §8), so a result can be traced back to
the code that wrote it.
"""

from __future__ import annotations

from importlib import metadata

__all__ = ["DISTRIBUTION", "package_version"]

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
