"""The running means of the noise estimates (:mod:`pipeline.estimate.margins.intervals`)."""
import numpy as np

from pipeline.estimate.margins.intervals import running_mean, smoothed_power


def test_running_mean_keeps_the_length_of_a_channel_shorter_than_its_kernel():
    """A Method III channel with 3 bins above its cut-off and a ±4-bin kernel: 3 values, each the mean of all
    (np.convolve "same" returned 9, and the sandwich covariance failed on an airframe far from its table)."""
    e = np.array([1.0, 2.0, 3.0])
    p = smoothed_power(e, 4)
    assert p.shape == (3,) and np.allclose(p, np.mean(e ** 2))
    assert np.allclose(running_mean(e, 4, leave_out=True), [2.5, 2.0, 1.5])
    assert np.allclose(running_mean(np.array([5.0]), 4, leave_out=True), [5.0])  # no neighbours: its own value


def test_running_mean_is_the_centred_mean_with_fewer_bins_at_the_ends():
    x = np.arange(20.0) ** 2
    got = running_mean(x, 2, leave_out=True)
    want = [np.mean([x[j] for j in range(max(0, i - 2), min(20, i + 3)) if j != i]) for i in range(20)]
    assert np.allclose(got, want)
    c = x * (1 + 1j)
    assert np.allclose(running_mean(c, 2), [np.mean(c[max(0, i - 2):i + 3]) for i in range(20)])
