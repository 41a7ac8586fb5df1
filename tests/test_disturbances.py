"""Disturbances: the paper's impulse, directions, sums, ramps, and seeded randomness."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.signal import welch

from rfp_sim.disturbance.profiles import Constant, Impulse, Noise, RandomPushes, Step

T = np.arange(0.0, 1.0, 1e-4)


def test_impulse_matches_paper_fig9():
    f = Impulse(0.0).force_world(T)
    mag = np.linalg.norm(f, axis=1)
    assert mag.max() == pytest.approx(350.0, rel=1e-9)
    assert T[np.argmax(mag)] == pytest.approx(0.5)
    wide = np.arange(-2.0, 3.0, 1e-4)  # the whole pulse
    total = np.trapezoid(np.linalg.norm(Impulse(0.0).force_world(wide), axis=1), wide)
    assert total == pytest.approx(87.73, abs=0.01)  # paper: impulse 87.73 N s
    assert Impulse(0.0).impulse_ns == pytest.approx(total, rel=1e-6)


def test_direction_convention_angle_names_the_side_the_push_comes_from():
    np.testing.assert_allclose(Impulse(0.0)(0.5), [-350.0, 0.0, 0.0], atol=1e-9)  # from front
    np.testing.assert_allclose(Impulse(90.0)(0.5), [0.0, -350.0, 0.0], atol=1e-9)  # from left
    np.testing.assert_allclose(Impulse([0.0, 0.0, 2.0])(0.5), [0.0, 0.0, 350.0], atol=1e-9)


def test_sum_and_step_ramp():
    step = Step([1.0, 0.0, 0.0], 10.0, onset_s=0.2, rise_s=0.2, end_s=0.8)
    total = step + Constant([0.0, 1.0, 0.0], 3.0)
    f = total.force_world(np.array([0.1, 0.3, 0.4, 0.5, 0.9]))
    np.testing.assert_allclose(f[:, 0], [0.0, 5.0, 10.0, 10.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(f[:, 1], 3.0)


def test_random_pushes_deterministic_per_seed():
    a = RandomPushes.draw(np.random.default_rng(7), 4, window_s=(0.0, 1.0)).force_world(T)
    b = RandomPushes.draw(np.random.default_rng(7), 4, window_s=(0.0, 1.0)).force_world(T)
    c = RandomPushes.draw(np.random.default_rng(8), 4, window_s=(0.0, 1.0)).force_world(T)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)
    flat = RandomPushes.draw(np.random.default_rng(7), 4, window_s=(0.0, 1.0), horizontal=True)
    assert np.all(flat.force_world(T)[:, 2] == 0.0)


@pytest.mark.parametrize("horizontal", [False, True])
def test_random_pushes_peaks_per_push_and_overlaps_add(horizontal):
    """Over many seeds: each push's peak lies in ``peak_per_push_n`` and a push alone reaches
    it; where pushes overlap the force is their vector sum, bounded by the sum of their peaks
    (so it may exceed the range's maximum)."""
    low, high = 20.0, 150.0
    exceeded = 0
    for seed in range(200):
        pushes = RandomPushes.draw(np.random.default_rng(seed), 3, window_s=(0.0, 1.0),
                                   peak_per_push_n=(low, high), horizontal=horizontal)
        assert np.all((pushes.peaks_n >= low) & (pushes.peaks_n <= high))
        t = np.linspace(-0.1, 1.5, 3201)
        f = pushes.force_world(t)  # (K, 3)
        ends = pushes.onsets_s + pushes.durations_s
        active = (t[:, None] >= pushes.onsets_s) & (t[:, None] <= ends)  # (K, P)
        expected = sum(  # each push on its own, summed as vectors
            np.where(active[:, p], pushes.peaks_n[p] * np.sin(
                np.pi * (t - pushes.onsets_s[p]) / pushes.durations_s[p]), 0.0)[:, None]
            * pushes.directions[p] for p in range(3))
        np.testing.assert_allclose(f, expected, atol=1e-9)
        bound = (active * pushes.peaks_n).sum(axis=1)  # (K,)
        assert np.all(np.linalg.norm(f, axis=1) <= bound + 1e-9)
        apex = pushes.onsets_s + 0.5 * pushes.durations_s  # each push's own peak time
        for p in np.flatnonzero(~np.any((apex[:, None] >= pushes.onsets_s) & (apex[:, None] <= ends)
                                        & ~np.eye(3, dtype=bool), axis=1)):
            alone = np.linalg.norm(pushes.force_world(apex[p:p + 1]))
            assert alone == pytest.approx(pushes.peaks_n[p], rel=1e-9)
        exceeded += np.linalg.norm(f, axis=1).max() > high
    assert exceeded > 0  # overlaps do exceed the largest single peak: documented, not capped


def test_noise_is_band_limited_with_requested_std():
    noise = Noise.draw(np.random.default_rng(3), std_n=5.0, cutoff_hz=10.0, duration_s=20.0)
    f = noise.force_world(np.arange(0.0, 20.0, 1e-3))
    assert np.std(f, axis=0) == pytest.approx([5.0] * 3, rel=0.05)
    freq, power = welch(f[:, 0], fs=1000.0, nperseg=4096)
    assert power[freq > 50.0].mean() < 1e-3 * power[freq < 5.0].mean()
    again = Noise.draw(np.random.default_rng(3), std_n=5.0, cutoff_hz=10.0, duration_s=20.0)
    np.testing.assert_array_equal(again.samples_n, noise.samples_n)
