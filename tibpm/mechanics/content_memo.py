"""Answers kept by the content of their inputs: a scene asks the same static question of the
same sample several times (its checks, each run's set-up, every task of a sweep planned in one
process), and the answer does not change."""

from __future__ import annotations

import copy
import dataclasses
import hashlib

import numpy as np


def content_key(system, *args) -> str:
    """A digest of every array field of ``system`` (a dataclass such as
    :class:`tibpm.sample.system.BondedSystem`) and of ``args`` (arrays by their bytes, the rest
    by ``repr``)."""
    digest = hashlib.sha1()
    for f in dataclasses.fields(system):
        value = np.ascontiguousarray(getattr(system, f.name))
        digest.update(f"{f.name}{value.dtype}{value.shape}".encode())
        digest.update(value.tobytes())
    for a in args:
        a = np.ascontiguousarray(a) if isinstance(a, np.ndarray) else a
        digest.update(a.tobytes() if isinstance(a, np.ndarray) else repr(a).encode())
    return digest.hexdigest()


class ContentMemo:
    """The last ``keep`` answers by content key; :meth:`get` gives each caller its own deep
    copy, so a caller that changes an answer changes no later one."""

    def __init__(self, keep: int = 8):
        self.keep = int(keep)
        self.answers: dict = {}

    def get(self, key: str, compute):
        if key not in self.answers:
            if len(self.answers) >= self.keep:
                self.answers.pop(next(iter(self.answers)))
            self.answers[key] = compute()
        return copy.deepcopy(self.answers[key])
