"""Rerunning a record: the scene stored in a record's ``scene_toml`` attribute, and the ``--set``
overrides a resumed checkpoint's scene refuses (no Taichi)."""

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


#: the sections that build the sample a checkpoint holds: its particles, bonds, their laws
#: and histories, the volumetric term's state
SAMPLE_SECTIONS = ("packing", "material", "bonds", "law", "volumetric", "volumetric_law")


def refuse_changing_overrides(resumed: dict, overrides) -> None:
    """Refuse (SceneError) the first ``--set`` of ``overrides`` (``section.key=value`` texts)
    that changes the scene of the checkpoint ``resumed`` (:func:`read_scene_checkpoint`):
    the checkpoint holds the sample as it was built and the rows and state of the run as it
    went, so a resume can honour no change; the message names the key and why, and says to
    start a new run. An override that leaves the scene as it is passes."""
    from tibpm.scenes.loader import load_scene_text, parse_override

    text, source, name = (resumed["scene_toml"], resumed.get("scene_source", "checkpoint"),
                          resumed["scene_name"])
    base = load_scene_text(text, source, name=name).to_toml()
    for override in overrides:
        if load_scene_text(text, source, [override], name=name).to_toml() == base:
            continue
        key = parse_override(override)[0]
        why = (f"alters the sample ([{key.split('.')[0]}]), which the checkpoint holds as it "
               "was built" if key.split(".")[0] in SAMPLE_SECTIONS else
               "changes the run, whose rows and state so far the checkpoint holds as they were "
               "made without it")
        raise SceneError(f"--set {override}: {key} {why}; a resume cannot honour it: resume "
                         f"without --set, or start a new run: tibpm scene run {name} --set "
                         f"{override}")
