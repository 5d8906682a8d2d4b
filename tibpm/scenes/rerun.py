"""Rerunning a record: the scene stored in a record's ``scene_toml`` attribute (no Taichi)."""

from __future__ import annotations

from pathlib import Path

from tibpm.scenes.schema import Scene, SceneError


def scene_from_record(path, overrides=()) -> Scene:
    """The scene a record was made by, with ``section.key=value`` overrides applied; it keeps
    the record's scene name (so its rerun is named alike). Raises :class:`SceneError` naming the
    file when it is not a tibpm record."""
    from netCDF4 import Dataset

    from tibpm.scenes.loader import load_scene_text

    path = Path(path)
    if not path.is_file():
        raise SceneError(f"--from-record {str(path)!r}: no such file")
    try:
        with Dataset(path) as nc:
            attrs = {k: nc.getncattr(k) for k in nc.ncattrs()}
    except OSError as exc:
        raise SceneError(f"--from-record {str(path)!r}: not a readable netCDF record "
                         f"({exc})") from None
    if "scene_toml" not in attrs:
        raise SceneError(f"--from-record {str(path)!r}: no scene_toml attribute (not a tibpm "
                         "record)")
    return load_scene_text(str(attrs["scene_toml"]), str(path), overrides,
                           name=str(attrs.get("scene_name", "")))
