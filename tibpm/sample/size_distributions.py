"""Particle size distributions of random packings: each draws N radii (m) from a seeded
generator and states its mean particle volume (m³), from which a packing takes its particle
count. :data:`SIZE_DISTRIBUTIONS` names them for the scenes' ``packing.radius_distribution``.

- ``normal``: Normal(mean, std) truncated to mean ± 2 std (by clipping);
- ``lognormal``: ln r Normal with the number mean ``mean`` and standard deviation ``std`` of
  r, truncated to ± 2 standard deviations of ln r (by clipping);
- ``uniform``: uniform on mean ± √3 std;
- ``table``: a measured size table: radius classes r_k (m) with their fractions f_k by number
  or by volume (a sieve or laser-diffraction table is by volume: its number fractions are
  f_k / r_k³, normalised); each particle takes one class's radius.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


def _volume(r3: float) -> float:
    return 4.0 / 3.0 * math.pi * r3


@dataclass(frozen=True)
class NormalRadii:
    """Normal(mean, std) radii (m), clipped to mean ± 2 std."""

    mean: float
    std: float = 0.0

    def mean_volume(self) -> float:
        """m³ (of the untruncated distribution)."""
        return _volume(self.mean ** 3 + 3 * self.mean * self.std ** 2)

    def draw(self, rng, n: int) -> np.ndarray:
        r = self.mean + self.std * rng.standard_normal(n)
        return np.clip(r, self.mean - 2 * self.std, self.mean + 2 * self.std)


@dataclass(frozen=True)
class LognormalRadii:
    """Lognormal radii with number mean ``mean`` (m) and standard deviation ``std`` (m),
    clipped to ± 2 standard deviations of ln r."""

    mean: float
    std: float

    @property
    def log_params(self) -> tuple[float, float]:
        s2 = math.log1p((self.std / self.mean) ** 2)
        return math.log(self.mean) - 0.5 * s2, math.sqrt(s2)

    def mean_volume(self) -> float:
        mu, s = self.log_params
        return _volume(math.exp(3 * mu + 4.5 * s * s))

    def draw(self, rng, n: int) -> np.ndarray:
        mu, s = self.log_params
        return np.exp(mu + s * np.clip(rng.standard_normal(n), -2.0, 2.0))


@dataclass(frozen=True)
class UniformRadii:
    """Radii uniform on mean ± √3 std (m): the standard deviation is ``std``."""

    mean: float
    std: float

    @property
    def bounds(self) -> tuple[float, float]:
        half = math.sqrt(3.0) * self.std
        return self.mean - half, self.mean + half

    def mean_volume(self) -> float:
        a, b = self.bounds
        return _volume((b ** 4 - a ** 4) / (4 * (b - a)) if b > a else a ** 3)

    def draw(self, rng, n: int) -> np.ndarray:
        a, b = self.bounds
        return a + (b - a) * rng.random(n)


@dataclass(frozen=True)
class TableRadii:
    """A measured size table: ``radii`` (K,) m, the classes' radii, and ``fractions`` (K,),
    their fractions by ``basis`` ("number" or "volume"), any positive scale."""

    radii: tuple
    fractions: tuple
    basis: str = "volume"

    @property
    def number_fractions(self) -> np.ndarray:
        r, f = np.asarray(self.radii, float), np.asarray(self.fractions, float)
        p = f / r ** 3 if self.basis == "volume" else f
        return p / p.sum()

    @property
    def mean(self) -> float:
        """The number-mean radius (m)."""
        return float(np.dot(self.number_fractions, self.radii))

    def mean_volume(self) -> float:
        return _volume(float(np.dot(self.number_fractions, np.asarray(self.radii, float) ** 3)))

    def draw(self, rng, n: int) -> np.ndarray:
        return np.asarray(self.radii, float)[rng.choice(len(self.radii), size=n,
                                                        p=self.number_fractions)]


#: ``packing.radius_distribution`` -> its class
SIZE_DISTRIBUTIONS = {"normal": NormalRadii, "lognormal": LognormalRadii,
                      "uniform": UniformRadii, "table": TableRadii}


def size_distribution(kind: str = "normal", mean: float | None = None, std: float = 0.0,
                      radii=(), fractions=(), basis: str = "volume"):
    """The named distribution; ValueError naming the bad value where the parameters cannot
    make one (mean, std in m; radii m and fractions for a table)."""
    if kind not in SIZE_DISTRIBUTIONS:
        raise ValueError(f"radius_distribution = {kind!r}: expected one of "
                         f"{', '.join(SIZE_DISTRIBUTIONS)}")
    if kind == "table":
        r, f = np.asarray(radii, float), np.asarray(fractions, float)
        if r.ndim != 1 or r.size == 0 or r.shape != f.shape:
            raise ValueError(f"radius_classes = {r.tolist()} and class_fractions = "
                             f"{f.tolist()}: a size table needs two lists of the same length")
        if np.any(~(r > 0)) or np.any(~np.isfinite(r)):
            raise ValueError(f"radius_classes = {r.tolist()} m: expected radii > 0")
        if np.any(~(f >= 0)) or np.any(~np.isfinite(f)) or not f.sum() > 0:
            raise ValueError(f"class_fractions = {f.tolist()}: expected fractions ≥ 0, not "
                             "all zero")
        if basis not in ("number", "volume"):
            raise ValueError(f"fraction_basis = {basis!r}: expected 'number' or 'volume'")
        return TableRadii(tuple(r.tolist()), tuple(f.tolist()), basis)
    if not (mean is not None and math.isfinite(mean) and mean > 0):
        raise ValueError(f"radius = {mean!r} m: expected a positive number")
    if not (math.isfinite(std) and std >= 0):
        raise ValueError(f"radius_std = {std!r} m: expected a number ≥ 0")
    if kind == "lognormal" and not std > 0:
        raise ValueError("radius_distribution = 'lognormal' needs radius_std > 0 (m); "
                         "radius_std = 0 is one radius: use 'normal'")
    if kind == "uniform" and not math.sqrt(3.0) * std < mean:
        raise ValueError(f"radius_std = {std!r} m with radius_distribution = 'uniform': "
                         f"expected below radius/√3 = {mean / math.sqrt(3.0):.4g} m (the "
                         "smallest radius mean − √3 std must stay positive)")
    return SIZE_DISTRIBUTIONS[kind](float(mean), float(std))
