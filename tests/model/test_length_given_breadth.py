"""The hand length expected of a hand's breadth (anatomy.length_given_breadth), against hands
drawn from the same population (anatomy.random_anatomy)."""

import numpy as np

from hpe_cli.model.anatomy import length_given_breadth, random_anatomy


def test_the_expected_length_is_unbiased_and_as_uncertain_as_it_says_over_adult_hands():
    rng = np.random.default_rng(12)
    hands = [random_anatomy(rng) for _ in range(2000)]
    length = np.array([a.hand_length_m for a in hands])
    breadth = np.array([a.hand_breadth_m for a in hands])
    expected, sd = zip(*(length_given_breadth(b) for b in breadth), strict=True)
    residual = length - np.array(expected)
    # the anatomies are drawn within the 5th–95th percentiles, with their own finger and
    # metacarpal spreads on top: the residual spread is close to, not exactly, the regression's
    assert abs(residual.mean()) < 0.002
    assert 0.6 * sd[0] < residual.std() < 1.3 * sd[0]
    # and the breadth explains much of the length: far less spread than the length's own
    assert residual.std() < 0.8 * length.std()


def test_broader_hands_are_expected_longer():
    lengths = [length_given_breadth(b)[0] for b in (0.07, 0.08, 0.09)]
    assert lengths[0] < lengths[1] < lengths[2]
    assert 0.17 < length_given_breadth(0.0815)[0] < 0.19  # the adults' average, about 181 mm
