"""Scene files: found, read (strict TOML), overridden (``section.key=value``) and validated
against the schema (:mod:`tibpm.scenes.schema`), before Taichi starts.

A scene file names its runner (``scene = "oscillatory_shear"``) and holds the sections
``packing``, ``material``, ``bonds``, ``law``, ``time`` and ``run``. Every key is checked
against the runner's schema: an unknown key, a wrong type or a non-physical value raises
:class:`SceneError` with the dotted key and the value, and nothing is silently defaulted from a
typo. Values not given come from the runner's defaults (its packaged scene file).
"""

from __future__ import annotations

import copy
import tomllib
from pathlib import Path

from tibpm.laws.registry import law_class, law_names
from tibpm.scenes.schema import (COMMON_SCHEMA, LAW_META_KEYS, LAW_SECTIONS, LIST_SCHEMA,
                                 SCENE_DIR, Scene, SceneError, Spec)
from tibpm.scenes.term_sections import check_list_section
from tibpm.laws.params import plain

#: the two ways a [volumetric] section gives K: a scene file (or --set) giving one drops the
#: other from the packaged scene it is merged with
VOLUMETRIC_ALTERNATIVES = (("poisson_ratio", "bulk_modulus"), ("bulk_modulus", "poisson_ratio"))
#: the sections whose K may be given either way (the other way's packaged value then goes)
BULK_SECTIONS = ("volumetric", "kernel_stress")

__all__ = ["SCENE_DIR", "Scene", "SceneError", "Spec", "load_scene", "validate_scene",
           "find_scene", "packaged_scenes", "runner_registry", "parse_override"]


# ----------------------------------------------------------------------------- lookup
def runner_registry():
    """Runner name → :class:`~tibpm.scenes.runner.SceneRunner`, imported on first use (the
    runner modules import this one)."""
    from tibpm.scenes import RUNNERS

    return RUNNERS


def packaged_scenes() -> dict[str, Path]:
    return {p.stem: p for p in sorted(SCENE_DIR.glob("*.toml"))}


def find_scene(name_or_path: str) -> Path:
    """A path as given, else ``scenes/NAME.toml`` in the working directory, else the scene
    packaged with tibpm."""
    p = Path(name_or_path)
    if p.suffix == ".toml" or p.exists():
        if not p.exists():
            raise SceneError(f"scene file {str(p)!r} does not exist")
        return p
    local = Path("scenes") / f"{name_or_path}.toml"
    if local.exists():
        return local
    packaged = packaged_scenes()
    if name_or_path in packaged:
        return packaged[name_or_path]
    raise SceneError(f"scene {name_or_path!r} not found (looked for {local} and packaged "
                     f"scenes: {', '.join(packaged) or 'none'})")


def parse_override(text: str) -> tuple[str, object]:
    """``section.key=value`` with a TOML value (a bare word is taken as a string)."""
    if "=" not in text:
        raise SceneError(f"--set {text!r}: expected section.key=value")
    key, raw = text.split("=", 1)
    key = key.strip()
    try:
        value = tomllib.loads(f"v = {raw.strip()}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw.strip()
    return key, value


def _read_toml(path: Path) -> dict:
    try:
        with open(path, "rb") as fh:
            return tomllib.load(fh)
    except tomllib.TOMLDecodeError as exc:
        raise SceneError(f"{path}: not valid TOML: {exc}") from None


def load_scene(name_or_path: str, overrides=()) -> Scene:
    """Read, merge with the runner's defaults, apply ``section.key=value`` overrides and
    validate. Raises :class:`SceneError` naming the key and value of the first problem."""
    path = find_scene(name_or_path)
    data = _read_toml(path)
    apply_overrides(data, overrides)
    return validate_scene(data, str(path))


def load_scene_text(text: str, source: str, overrides=(), name: str = "") -> Scene:
    """A scene from TOML text (e.g. the ``scene_toml`` of a record); ``name`` names its
    record. Relative paths in it are taken against the working directory."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise SceneError(f"{source}: the scene text is not valid TOML: {exc}") from None
    apply_overrides(data, overrides)
    scene = validate_scene(data, source)
    scene.name = name or scene.name
    return scene


def _schema(runner) -> dict:
    return {**COMMON_SCHEMA, "run": runner.run_schema}


def apply_overrides(data: dict, overrides=()):
    """Apply ``section.key=value`` texts (or (key, value) pairs) to a scene dict in place. An
    unknown section or key, or a bad value, is refused naming the override. A relative
    ``law.file`` given here is taken against the working directory."""
    runner = runner_registry().get(data.get("scene"))
    for text in overrides:
        key, value = parse_override(text) if isinstance(text, str) else text
        where = f"--set {text}" if isinstance(text, str) else f"--set {key}={plain(value)!r}"
        parts = key.split(".")
        if len(parts) != 2:
            raise SceneError(f"--set {key}: expected section.key")
        law_parameter = parts[0] in LAW_SECTIONS and parts[1] not in LAW_SECTIONS[parts[0]]
        if runner is not None and not law_parameter:  # a law's parameters: checked by the law
            schema = _schema(runner)
            if parts[0] not in schema:
                raise SceneError(f"{where}: unknown section [{parts[0]}]; sections: "
                                 + ", ".join(schema))
            if parts[1] not in schema[parts[0]]:
                raise SceneError(f"{where}: unknown key {key}; [{parts[0]}] takes: "
                                 + ", ".join(schema[parts[0]]))
            try:
                schema[parts[0]][parts[1]].check(key, value)
            except SceneError as exc:
                raise SceneError(f"{where}: {exc}") from None
        if key == "law.file" and isinstance(value, str) and not Path(value).is_absolute():
            value = str(Path.cwd() / value)
        data.setdefault(parts[0], {})
        if not isinstance(data[parts[0]], dict):
            raise SceneError(f"--set {key}: {parts[0]} is not a section")
        law = data.get("law", {})
        if key in ("law.name", "law.file") and isinstance(law, dict) and law.get(parts[1]) != value:
            # another law: the file's parameters belong to the old one; give the new ones
            # with further --set law.KEY=VALUE (or law.file)
            for k in [k for k in law if k not in LAW_META_KEYS]:
                law.pop(k)
            if key == "law.file":
                law.pop("name", None)
        if parts[0] in BULK_SECTIONS:  # K given the other way: this one replaces it
            for one, other in VOLUMETRIC_ALTERNATIVES:
                if parts[1] == one:
                    data[parts[0]].pop(other, None)
        data[parts[0]][parts[1]] = value


def validate_scene(data: dict, source: str = "<dict>") -> Scene:
    data = copy.deepcopy(data)
    runners = runner_registry()
    runner_name = data.pop("scene", None)
    if runner_name not in runners:
        raise SceneError(f"scene = {runner_name!r}: expected one of {', '.join(runners)}")
    runner = runners[runner_name]
    description = data.pop("description", "")
    if not isinstance(description, str):
        raise SceneError(f"description = {description!r}: expected a string")
    schema = _schema(runner)
    defaults = runner.defaults
    base = Path(source).parent if source != "<dict>" else Path(".")
    lists = {name: check_list_section(name, data.pop(name), source, base)
             for name in LIST_SCHEMA if name in data}
    sections = {}
    for name in data:
        if name not in schema:
            raise SceneError(f"unknown section [{name}] in {source}; sections: "
                             + ", ".join(schema))
        if not isinstance(data[name], dict):
            raise SceneError(f"{name} = {data[name]!r}: expected a [{name}] table")
    for name, spec in schema.items():
        given = data.get(name, {})
        merged = dict(defaults.get(name, {}))
        if name == "law" and ("name" in given or "file" in given):
            merged = {k: v for k, v in merged.items() if k in LAW_META_KEYS}
            if "file" in given:
                merged.pop("name", None)
        if name in BULK_SECTIONS:  # K given one way replaces the packaged scene's other way
            for one, other in VOLUMETRIC_ALTERNATIVES:
                if one in given and other not in given:
                    merged.pop(other, None)
        merged.update(given)
        out = {}
        for key, value in merged.items():
            if name in LAW_SECTIONS and key not in LAW_SECTIONS[name]:
                out[key] = value  # a law parameter: checked by the law's schema (_resolve_law)
                continue
            if key not in spec:
                raise SceneError(f"unknown key {name}.{key} = {plain(value)!r} in {source}; "
                                 f"[{name}] takes: " + ", ".join(spec))
            out[key] = spec[key].check(f"{name}.{key}", value)
        sections[name] = out
    sections.update(lists)
    scene = Scene(runner_name, description, sections, source)
    _resolve_law(scene, Path(source).parent if source != "<dict>" else Path("."))
    _resolve_volumetric_law(scene)
    from tibpm.scenes.build import check_sizes, check_terms

    if "kind" in sections.get("packing", {}):
        check_sizes(sections["packing"])
    runner.check(scene)
    check_terms(scene)
    return scene


def _law_values(law_cls, params: dict) -> dict:
    """The scene's leniency on law values: a list parameter given as one number is a 1-list,
    a scalar one given as a 1-list is its number, and keys a law declares a default for may be
    left out."""
    params = dict(params)
    for p in law_cls.parameters:
        if p.name not in params:
            if p.default is not None:
                params[p.name] = copy.deepcopy(p.default)
            continue
        value = params[p.name]
        if p.vector and not isinstance(value, list):
            params[p.name] = [value]
        elif not p.vector and isinstance(value, list):
            if len(value) != 1:
                raise SceneError(f"law.{p.name} = {plain(value)!r}: the {law_cls.name} law "
                                 "takes one "
                                 f"number ({p.describe()})")
            params[p.name] = value[0]
    return params


def _resolve_volumetric_law(scene: Scene):
    """Check [volumetric_law] against its law's schema (values normalised in place)."""
    vlaw = scene.sections.get("volumetric_law") or {}
    if not vlaw:
        return
    name = vlaw.get("name")
    if name is None:
        raise SceneError(f"[volumetric_law] {vlaw}: volumetric_law.name missing")
    vlaw.update(_checked_law_params("volumetric_law", name, {
        k: v for k, v in vlaw.items() if k not in LAW_SECTIONS["volumetric_law"]}))


def _checked_law_params(section: str, name: str, params: dict) -> dict:
    """``params`` of law ``name`` given in [``section``], with the scene's leniency
    (:func:`_law_values`), validated and normalised; SceneError naming the key otherwise."""
    try:
        law_cls = law_class(name)
    except ValueError:
        raise SceneError(f"{section}.name = {name!r}: expected one of "
                         + ", ".join(map(repr, law_names()))) from None
    try:
        return law_cls.check_params(_law_values(law_cls, params))
    except ValueError as exc:
        raise SceneError(f"{section}: {exc}") from None


def _law_at_temperature(law: dict, name: str, params: dict, meta: dict) -> dict:
    """``params`` of law ``name`` shifted to law.temperature by the a_T, b_T of the parameter
    file's master curve (``meta["shift"]``; tibpm.analysis.shift, tibpm.laws.scaling)."""
    from tibpm.analysis.fit_common import CalibrationError
    from tibpm.analysis.shift import parse_temperature, shift_factors_at
    from tibpm.laws.scaling import shift_params

    if "shift" not in meta:
        raise SceneError(f"law.temperature = {law['temperature']!r}: law.file = "
                         f"{law['file']!r} holds no master curve ([meta] shift): calibrate "
                         "with --shift to use law.temperature")
    try:
        a_t, b_t = shift_factors_at(meta["shift"],
                                    parse_temperature(law["temperature"], "law.temperature"))
        return shift_params(name, params, a_t, b_t)
    except (CalibrationError, ValueError, KeyError) as exc:
        raise SceneError(f"law.temperature = {law['temperature']!r}: {exc}") from None


def _resolve_law(scene: Scene, base: Path):
    law = scene["law"]
    params = {k: v for k, v in law.items() if k not in LAW_META_KEYS}
    name = law.get("name")
    if "file" in law:
        from tibpm.io.paramfile import read_param_file

        p = Path(law["file"])
        if not p.is_absolute():  # the scene file's folder first, then the working directory
            p = base / p if (base / p).exists() or not p.exists() else p
        try:
            file_law, file_params, file_meta = read_param_file(p)
        except (OSError, ValueError) as exc:
            raise SceneError(f"law.file = {law['file']!r}: {exc}") from None
        if name is not None and name != file_law:
            raise SceneError(f"law.name = {name!r} but law.file holds law {file_law!r}")
        name, params = file_law, file_params
        scene.law_covariance = file_meta.get("covariance")
        if "temperature" in law:
            params = _law_at_temperature(law, file_law, file_params, file_meta)
    elif "temperature" in law:
        raise SceneError(f"law.temperature = {law['temperature']!r}: needs law.file, a "
                         "parameter file of a master-curve calibration (tibpm calibrate "
                         "--shift)")
    if name is None:
        raise SceneError("law.name: missing (or give law.file)")
    scene.law_params = _checked_law_params("law", name, params)
    for key in [k for k in law if k not in LAW_META_KEYS and k in scene.law_params]:
        law[key] = scene.law_params[key]  # the normalised value (a file's values win)
    scene.law_name = name
    law["name"] = name
