"""Random packings' radius distributions (tibpm.sample.size_distributions) against their
closed-form moments, a size table by volume against its fractions, and the scene keys."""

import math

import numpy as np
import pytest
from scipy import integrate, stats

from tibpm.sample.packing import random_packing
from tibpm.sample.size_distributions import (LognormalRadii, NormalRadii, TableRadii,
                                             UniformRadii, size_distribution)
from tibpm.scenes.loader import SceneError, load_scene

DRAWS = 400_000
MEAN, STD = 0.5e-3, 0.1e-3   # m


def clipped_lognormal_moments(mean, std):
    """Mean and standard deviation (m) of exp(μ + s clip(Z, −2, 2)), Z standard normal, by
    quadrature: the truncation the class applies."""
    s2 = math.log1p((std / mean) ** 2)
    mu, s = math.log(mean) - 0.5 * s2, math.sqrt(s2)

    def moment(k):
        inner = integrate.quad(lambda z: math.exp(k * (mu + s * z)) * stats.norm.pdf(z), -2, 2)[0]
        tails = stats.norm.sf(2.0) * (math.exp(k * (mu + 2 * s)) + math.exp(k * (mu - 2 * s)))
        return inner + tails

    m1, m2 = moment(1), moment(2)
    return m1, math.sqrt(m2 - m1 * m1)


@pytest.mark.parametrize("dist, expected", [
    (UniformRadii(MEAN, STD), (MEAN, STD)),
    (LognormalRadii(MEAN, STD), clipped_lognormal_moments(MEAN, STD)),
])
def test_drawn_radii_have_the_named_mean_and_spread(dist, expected):
    r = dist.draw(np.random.default_rng(1), DRAWS)
    se = STD / math.sqrt(DRAWS)   # the sample mean's standard error, m
    assert abs(r.mean() - expected[0]) < 4 * se
    assert abs(r.std() - expected[1]) < 4 * se * math.sqrt(2)   # of the std, about
    if isinstance(dist, UniformRadii):
        a, b = dist.bounds
        assert a <= r.min() and r.max() <= b
        assert math.isclose(dist.mean_volume(), 4 / 3 * math.pi * np.mean(r ** 3), rel_tol=2e-3)


def test_uniform_mean_volume_is_the_exact_third_moment():
    a, b = UniformRadii(MEAN, STD).bounds
    third = integrate.quad(lambda r: r ** 3 / (b - a), a, b)[0]
    assert math.isclose(UniformRadii(MEAN, STD).mean_volume(), 4 / 3 * math.pi * third,
                        rel_tol=1e-12)


def test_a_size_table_by_volume_gives_its_volume_fractions():
    """A sieve table's fractions are by volume: the drawn particles' volume in each class must
    match them (each class's volume share has a sampling error well below 0.3 %)."""
    radii, fractions = (0.3e-3, 0.5e-3, 0.8e-3), (0.2, 0.5, 0.3)
    table = TableRadii(radii, fractions, "volume")
    r = table.draw(np.random.default_rng(2), DRAWS)
    v = r ** 3
    share = np.array([v[np.isclose(r, c)].sum() for c in radii]) / v.sum()
    assert np.allclose(share, fractions, atol=3e-3)
    number = TableRadii(radii, fractions, "number").draw(np.random.default_rng(2), DRAWS)
    counts = np.array([np.isclose(number, c).mean() for c in radii])
    assert np.allclose(counts, fractions, atol=3e-3)
    assert math.isclose(table.mean, float(np.dot(table.number_fractions, radii)))


def test_a_packing_from_a_table_meets_its_solid_fraction_with_the_tables_classes():
    box = np.array([6e-3, 6e-3, 6e-3])
    table = TableRadii((0.3e-3, 0.5e-3), (0.5, 0.5), "volume")
    x, r, _ = random_packing(box, 0.5, 0.0, seed=3, sizes=table)
    assert math.isclose(np.sum(4 / 3 * math.pi * r ** 3) / np.prod(box), 0.5, rel_tol=1e-12)
    ratios = np.unique(np.round(r / r.min(), 9))
    assert np.allclose(ratios, [1.0, 0.5 / 0.3])   # the classes, scaled by one factor
    x2, r2, _ = random_packing(box, 0.5, 0.0, seed=3, sizes=table)
    assert np.array_equal(x, x2) and np.array_equal(r, r2)


def test_the_default_normal_radii_are_the_packing_s_own():
    box = (4e-3, 4e-3, 6e-3)
    a = random_packing(box, 0.524, MEAN, STD, seed=5)
    b = random_packing(box, 0.524, MEAN, STD, seed=5, sizes=NormalRadii(MEAN, STD))
    assert all(np.array_equal(p, q) for p, q in zip(a, b))


RANDOM = [("packing.kind", "random"), ("packing.box", [4e-3, 4e-3, 6e-3]),
          ("packing.solid_fraction", 0.524), ("bonds.lambda", 1.2)]


def test_scene_keys_make_the_distribution_and_name_bad_values():
    scene = load_scene("oscillatory_shear", RANDOM + [
        ("packing.radius_distribution", "table"), ("packing.radius_classes", [0.4e-3, 0.6e-3]),
        ("packing.class_fractions", [0.5, 0.5])])
    expected = TableRadii((0.4e-3, 0.6e-3), (0.5, 0.5)).mean
    assert math.isclose(scene["packing"]["radius"], expected)
    bad = [
        ([("packing.radius_distribution", "uniform"), ("packing.radius_std", 4e-4)],
         "packing.radius_std = 0.0004 m"),
        ([("packing.radius_distribution", "lognormal")], "needs radius_std > 0"),
        ([("packing.radius_distribution", "table")], "packing.radius_classes: required"),
        ([("packing.class_fractions", [1.0])], "set packing.radius_distribution = 'table'"),
    ]
    for sets, words in bad:
        with pytest.raises(SceneError, match=words.replace("(", r"\(")):
            load_scene("oscillatory_shear", RANDOM + list(sets))
    with pytest.raises(SceneError, match="only a random packing takes it"):
        load_scene("oscillatory_shear", [("packing.radius_distribution", "lognormal")])
    with pytest.raises(ValueError, match="radius_distribution = 'gamma'"):
        size_distribution("gamma", MEAN, STD)
