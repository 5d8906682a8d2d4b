"""Checkpoints of a :class:`~tibpm.engine.simulation.Simulation`: everything a run needs to go
on, in one ``.npz`` file (numpy's zip of arrays, read without pickle), written atomically (a
``.part`` file, then a rename: a kill while writing leaves the previous checkpoint).

What a checkpoint holds:

- ``meta``: a JSON text: the format name and :data:`FORMAT_VERSION`, tibpm's and Taichi's
  versions, time (s), step, Δt (s), the sample's size (particles, bonds, history slots and the
  channels' first slots), the host state of the terms (neighbour-list counters, the motions of
  prescribed groups, walls and a deforming cell) and a caller's own JSON (``extra``);
- ``mass``, ``inertia``: (N,) kg and kg·m², as set (mass-scaled or not);
- ``field/<path>``: every Taichi field of the simulation, of its particle state, prescribed
  motions, space and force terms, by attribute path (``field/hist``, ``field/terms.0.
  neighbours.hist``...), as ``to_numpy`` gives it: in logical index order, whatever the storage
  order (bond rows, slot rows or 8-bond blocks). The bond history ``field/hist`` (B, H) holds
  per bond its extension (m), the law's scalar histories and the vector histories as their
  components in the co-rotating bond frame (t₁, t₂ = n × t₁, with n and t₁ themselves in the
  last six slots): a form that a rotation of the whole sample leaves unchanged
  (:mod:`tibpm.engine.layout`). Scratch fields (names with a leading underscore) are left out;
- ``extra/<name>``: a caller's arrays (a scene's rows gathered so far).

A checkpoint is loaded into a Simulation built as the saved one was (same system, law, flags,
motions' groups and terms): every field's path, shape and dtype must agree, else
:class:`CheckpointError` names what differs. Resumed on the serial path, a run goes on
bit-identically; the threaded paths sum bond forces in an order that is not fixed, so they agree
to rounding only (they do so without a checkpoint, too).
"""

from __future__ import annotations

import dataclasses
import json
import os
from pathlib import Path

import numpy as np

from tibpm.laws.params import plain

#: the format's name in ``meta`` and its version; a checkpoint of another version is refused
FORMAT = "tibpm-checkpoint"
FORMAT_VERSION = 1

#: attributes never walked: kernels, the sample and law (given again at load), thread
#: barriers (their counters belong to the process)
_NOT_STATE = frozenset({"kit", "model", "diag", "system", "law", "tuning", "storage",
                        "domain_plan", "builder"})

#: host (non-Taichi) state per class name: plain numbers, or motions (``Motion`` values in a
#: dict, list or a single one)
HOST_STATE = {
    "NeighbourList": ("rebuilds", "built", "rebuild_seconds", "first_build_seconds"),
    "Contacts": ("broken_seen",),
    "BondRenewal": ("broken", "formed", "short", "renewals", "renewal_seconds", "next_renewal"),
    "PrescribedMotion": ("motions",),
    "Walls": ("motions",),
    "DeformingCell": ("rows",),
    "FlowingNodalVolume": ("next_rebuild", "rebuilds", "rebuild_seconds"),
}


class CheckpointError(ValueError):
    """A checkpoint that cannot be read or does not fit the simulation it is loaded into."""


def _engine_object(value) -> bool:
    module = getattr(type(value), "__module__", "") or ""
    return module.startswith("tibpm.") and hasattr(value, "__dict__")


def walk(sim):
    """(fields, hosts): ``{path: Taichi field}`` and ``{path: object}`` of the objects with
    host state (:data:`HOST_STATE`), for the simulation and everything it holds."""
    from taichi.lang.field import Field

    fields, hosts, seen = {}, {}, set()

    def visit(obj, prefix):
        if id(obj) in seen:
            return
        seen.add(id(obj))
        if type(obj).__name__ in HOST_STATE:
            hosts[prefix.rstrip(".") or "sim"] = obj
        for name, value in vars(obj).items():
            if name.startswith("_") or name in _NOT_STATE:
                continue
            item(value, prefix + name)

    def item(value, path):
        if isinstance(value, Field):
            if id(value) not in seen:
                seen.add(id(value))
                fields[path] = value
        elif isinstance(value, dict):
            for key, sub in value.items():
                item(sub, f"{path}.{key}")
        elif isinstance(value, (list, tuple)):
            for k, sub in enumerate(value):
                item(sub, f"{path}.{k}")
        elif _engine_object(value):
            visit(value, path + ".")

    visit(sim, "")
    return fields, hosts


# ----------------------------------------------------------------- host values as JSON
def _motion_json(motion):
    return {"motion": dataclasses.asdict(motion)}


def _motion_of(data):
    from tibpm.engine.motion import Motion

    values = {k: (tuple(tuple(r) if isinstance(r, list) else r for r in v)
                  if isinstance(v, list) else v) for k, v in data["motion"].items()}
    return Motion(**values)


def _host_json(value):
    from tibpm.engine.motion import Motion

    if isinstance(value, Motion):
        return _motion_json(value)
    if isinstance(value, dict):
        return {"dict": [[k, _host_json(v)] for k, v in value.items()]}
    if isinstance(value, list):
        return {"list": [_host_json(v) for v in value]}
    if isinstance(value, (bool, int, float, str)) or value is None:
        return {"value": value}
    raise TypeError(f"host state {plain(value)!r}: not storable in a checkpoint")


def _host_value(data):
    if "motion" in data:
        return _motion_of(data)
    if "dict" in data:
        return {k: _host_value(v) for k, v in data["dict"]}
    if "list" in data:
        return [_host_value(v) for v in data["list"]]
    return data["value"]


def _sample_size(sim) -> dict:
    return {"particles": int(sim.system.n_particles), "bonds": int(sim.system.n_bonds),
            "history_slots": int(sim.history_size), "channels": sim.layout.as_dict(),
            "law": type(sim.law).__name__, "rotation": bool(sim.particles.rotation)}


# ----------------------------------------------------------------- save and load
def save(sim, path, extra: dict | None = None, arrays: dict | None = None) -> Path:
    """Write ``sim``'s checkpoint to ``path`` (atomically); ``extra``: JSON-able values and
    ``arrays``: ``{name: array}`` of the caller, given back by :func:`read`. Returns the path."""
    import taichi as ti

    import tibpm

    fields, hosts = walk(sim)
    host = {}
    for key, obj in hosts.items():
        for attr in HOST_STATE[type(obj).__name__]:
            if hasattr(obj, attr):
                host[f"{key}.{attr}"] = _host_json(getattr(obj, attr))
    meta = {"format": FORMAT, "format_version": FORMAT_VERSION,
            "tibpm_version": tibpm.__version__,
            "taichi_version": ".".join(map(str, ti.__version__)),
            "time": float(sim.time), "step": int(sim.step_count), "dt": float(sim.dt),
            "sample": _sample_size(sim), "host": host, "extra": extra or {}}
    out = {"meta": np.array(json.dumps(meta)),
           "mass": np.asarray(sim.mass, float), "inertia": np.asarray(sim.inertia, float)}
    for key, fld in fields.items():
        out[f"field/{key}"] = fld.to_numpy()
    for name, value in (arrays or {}).items():
        out[f"extra/{name}"] = np.asarray(value)
    return write_atomically(path, out)


def write_atomically(path, arrays: dict) -> Path:
    """``np.savez`` of ``arrays`` to ``path`` + ``.part``, flushed, then renamed to ``path``."""
    path = Path(path)
    part = path.with_name(path.name + ".part")
    with open(part, "wb") as fh:
        np.savez(fh, **arrays)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(part, path)
    return path


def read(path) -> tuple[dict, dict]:
    """(meta, arrays) of the checkpoint at ``path``, every array read and checked (each zip
    member's CRC). Raises :class:`CheckpointError` naming what is wrong: missing, truncated or
    corrupt, not a tibpm checkpoint, another format version."""
    import zipfile

    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"checkpoint {str(path)!r} does not exist")
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {key: data[key] for key in data.files}
    except (zipfile.BadZipFile, EOFError, OSError, ValueError, KeyError) as exc:
        raise CheckpointError(f"checkpoint {str(path)!r} is truncated or corrupt "
                              f"({type(exc).__name__}: {exc})") from None
    try:
        meta = json.loads(str(arrays.pop("meta")))
    except (KeyError, ValueError) as exc:
        raise CheckpointError(f"checkpoint {str(path)!r}: no readable meta record "
                              f"({type(exc).__name__}: {exc})") from None
    if meta.get("format") != FORMAT:
        raise CheckpointError(f"{str(path)!r} is not a tibpm checkpoint (format "
                              f"{meta.get('format')!r})")
    if meta.get("format_version") != FORMAT_VERSION:
        raise CheckpointError(f"checkpoint {str(path)!r} has format version "
                              f"{meta.get('format_version')!r}; this tibpm reads version "
                              f"{FORMAT_VERSION} only")
    return meta, arrays


def restore(sim, path) -> dict:
    """Load the checkpoint at ``path`` into ``sim`` (built as the saved simulation was);
    returns its meta (the caller's ``extra`` under "extra") with the caller's arrays under
    "arrays". Nothing of ``sim`` is changed when the checkpoint does not fit."""
    meta, arrays = read(path)
    fields, hosts = walk(sim)
    want = _sample_size(sim)
    if meta["sample"] != json.loads(json.dumps(want)):
        raise CheckpointError(f"checkpoint {str(path)!r} is of another sample: "
                              f"{meta['sample']}, this simulation {want}")
    saved = {k[len("field/"):] for k in arrays if k.startswith("field/")}
    missing, unknown = sorted(set(fields) - saved), sorted(saved - set(fields))
    if missing or unknown:
        raise CheckpointError(f"checkpoint {str(path)!r} does not fit this simulation's terms: "
                              f"fields missing {missing[:6]}, not in this simulation "
                              f"{unknown[:6]}")
    for key, fld in fields.items():
        value = arrays[f"field/{key}"]
        if value.shape != tuple(fld.shape) + _element_shape(fld):
            raise CheckpointError(f"checkpoint {str(path)!r}: field {key} has shape "
                                  f"{value.shape}, this simulation's "
                                  f"{tuple(fld.shape) + _element_shape(fld)}")
    sim.set_masses(arrays["mass"], arrays["inertia"])
    sim.set_dt(meta["dt"])
    for key, fld in fields.items():
        fld.from_numpy(arrays[f"field/{key}"])
    for key, data in meta["host"].items():
        owner, attr = key.rsplit(".", 1)
        if owner in hosts:
            setattr(hosts[owner], attr, _host_value(data))
    sim.time, sim.step_count = float(meta["time"]), int(meta["step"])
    meta["arrays"] = {k[len("extra/"):]: v for k, v in arrays.items() if k.startswith("extra/")}
    return meta


def _element_shape(fld) -> tuple:
    n, m = getattr(fld, "n", None), getattr(fld, "m", None)
    if n is None:
        return ()
    return (n,) if m == 1 and getattr(fld, "ndim", 1) == 1 else (n, m)
