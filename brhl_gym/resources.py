"""Locating the data files bundled with brhl-gym (the reference gait CSV, ...)."""

from __future__ import annotations

import importlib.resources
from pathlib import Path


def asset_path(name: str) -> Path:
    """Return the filesystem path of a bundled asset.

    An installed wheel carries the assets inside the package (``brhl_gym/assets/<name>``); a source checkout
    keeps them in the repository's top-level ``assets/`` directory. The packaged copy wins when it exists.

    Args:
        name: the asset's file name, e.g. ``"winter_gait.csv"``.

    Returns:
        The path of the asset. It is returned even if the file exists in neither place, so that the caller
        can report the missing file by name.

    """
    packaged = importlib.resources.files("brhl_gym") / "assets" / name
    if isinstance(packaged, Path) and packaged.is_file():
        return packaged
    return Path(__file__).resolve().parents[1] / "assets" / name
