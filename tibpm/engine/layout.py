"""Where the per-bond state lives: the history slots of each channel and the storage order of
the bond arrays (a row per bond, a row per history slot, or 8-bond blocks).

History of bond b (``H = HistoryLayout.size`` f64): slot 0 the bond's extension at the last
step (m), then the law's ``history_per_channel`` slots of the normal channel, 2 per slot of the
tangential channel, 2 per slot of the bending channel, the twisting channel, and, when a vector
channel is on, the bond axis at the last step (unit vector, 3 slots) and the bond frame's first
vector t₁ (unit, normal to the axis, 3 slots). A vector history is kept in the co-rotating bond
frame (t₁, t₂ = n × t₁): its slots hold the components along t₁ and t₂ (interleaved), so turning
the histories with the bond means turning t₁ alone.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np
import taichi as ti


@dataclass(frozen=True)
class HistoryLayout:
    """First slot of each channel (0 where the channel is off) and the slot count."""

    hpc: int
    tangential: int
    bending: int
    twisting: int
    axis: int
    size: int
    normal: int = 1
    frame: int = 0
    #: slots per history vector (its components along t₁ and t₂)
    width: ClassVar[int] = 2

    @classmethod
    def of(cls, history_per_channel: int, tangential: bool, moments: bool) -> "HistoryLayout":
        hpc = int(history_per_channel)
        cursor = 1 + hpc
        off_t = off_b = off_tw = off_ax = off_fr = 0
        if tangential:
            off_t, cursor = cursor, cursor + cls.width * hpc
        if moments:
            off_b, cursor = cursor, cursor + cls.width * hpc
            off_tw, cursor = cursor, cursor + hpc
        if tangential or moments:
            off_ax, off_fr, cursor = cursor, cursor + 3, cursor + 6
        return cls(hpc, off_t, off_b, off_tw, off_ax, cursor, frame=off_fr)

    def __getitem__(self, channel: str) -> int:
        """First slot of ``channel`` (KeyError where it is off), as the older dict layout."""
        return self.as_dict()[channel]

    def as_dict(self) -> dict:
        out = {"normal": self.normal}
        for name in ("tangential", "bending", "twisting", "axis", "frame"):
            if getattr(self, name):
                out[name] = getattr(self, name)
        return out


class BondStorage:
    """Allocates bond-indexed fields in one storage order: ``blocks`` (8-bond blocks,
    component-major per block, for the SIMD bond code) or a vector per bond."""

    def __init__(self, n_bonds: int, blocks: bool):
        self.n_bonds, self.blocks = int(n_bonds), bool(blocks)

    def block_field(self, dtype, width: int):
        """(B, width) indexed [b, k], stored in blocks of 8 bonds, component-major per block."""
        arr = ti.field(dtype)
        n_blocks = max(1, -(-self.n_bonds // 8))
        ti.root.dense(ti.i, n_blocks).dense(ti.j, width).dense(ti.i, 8).place(arr)
        return arr

    def array(self, dtype, width: int, layout=ti.Layout.AOS):
        if self.blocks:
            return self.block_field(dtype, width)
        return ti.Vector.field(width, dtype, max(1, self.n_bonds), layout=layout)

    def history(self, size: int, order: str):
        """The (B, size) history: "bond" (row-major), "channel" (slot-major) or "block"."""
        if order == "bond":
            return ti.field(ti.f64, (max(1, self.n_bonds), size))
        if order == "channel":
            hist = ti.field(ti.f64)
            ti.root.dense(ti.j, size).dense(ti.i, max(1, self.n_bonds)).place(hist)
            return hist
        return self.block_field(ti.f64, size)

    def padded(self, arr, values: np.ndarray) -> np.ndarray:
        """(B, width) values shaped as the bond array ``arr`` holds them (blocks padded with
        zeros to a multiple of 8)."""
        if self.blocks:
            padded = np.zeros((arr.shape[0],) + values.shape[1:], values.dtype)
            padded[:len(values)] = values
            return padded
        return values

    def fill(self, arr, values: np.ndarray):
        """Copy (B, width) values into a bond array (blocks padded to a multiple of 8)."""
        if self.blocks or len(values):
            arr.from_numpy(self.padded(arr, values))
