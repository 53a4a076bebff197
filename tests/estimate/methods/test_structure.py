"""The whiteness test of a fit's residuals: its false-alarm rate on white residuals, what it detects,
and the ``unmodelled`` note it gives (a usable status that still starts with ``ok``)."""
import math

import numpy as np
import pytest

from pipeline.fusion.fuse import qualifier_words, usable_status
from pipeline.estimate.status import Issue, Status, status_text, usable
from pipeline.estimate.methods.structure import portmanteau, whiteness


def _white(rng, n):
    return (rng.standard_normal(n) + 1j * rng.standard_normal(n)) / math.sqrt(2.0)


def test_false_alarm_rate_on_white_residuals_is_alpha():
    """2000 pairs of white residual sequences: Q is chi-squared on 2 lags dof (mean 12), and the test rejects
    about alpha of them (binomial 99.9 % band)."""
    rng = np.random.default_rng(0)
    n, trials, alpha = 95, 2000, 0.02
    q = np.array([portmanteau(_white(rng, n), 6) for _ in range(trials)])
    assert q.mean() == pytest.approx(12.0, rel=0.06)
    rejected = sum(not whiteness((_white(rng, n), _white(rng, n)), lags=6, alpha=alpha).white for _ in range(trials))
    sd = math.sqrt(trials * alpha * (1 - alpha))
    assert abs(rejected - trials * alpha) < 3.3 * sd, rejected


def test_detects_a_response_localised_in_time_and_a_smooth_misfit():
    rng = np.random.default_rng(1)
    n = 95
    k = np.arange(n)
    # a response at t0 = 0.45 T into the record: its phase turns by 2 pi 0.45 per bin
    burst = 0.8 * np.exp(-2j * np.pi * 0.45 * k)
    # a misfit smooth in frequency (a zero pair the model cannot make): a slowly turning offset
    smooth = 0.8 * np.exp(1j * np.linspace(0.0, 2.0, n))
    for misfit in (burst, smooth):
        w = whiteness((_white(rng, n) + misfit, _white(rng, n)), lags=6, alpha=1e-4)
        assert not w.white and w.p_value[0] < 1e-6 and w.p_value[1] > 1e-4
        note = w.issue()
        assert note.code is Status.UNMODELLED and "in q (" in note.detail and "Nz" not in note.detail
    assert whiteness((_white(rng, n), _white(rng, n)), lags=6, alpha=1e-4).issue() is None


def test_the_note_keeps_the_status_usable_and_starting_with_ok():
    note = Issue(Status.UNMODELLED, "residual not white in q")
    assert status_text([note]) == "ok; unmodelled: residual not white in q"
    assert usable([note]) and usable_status(status_text([note]))
    both = status_text([note, Issue(Status.ON_BOUND, "a")])
    assert both == "on bound: a; unmodelled: residual not white in q" and usable_status(both)
    assert qualifier_words(both) == ("on bound", "unmodelled")
    # a failure still comes first and is not usable
    bad = status_text([note, Issue(Status.NOISY, "15 crossings")])
    assert bad.startswith("noisy") and not usable_status(bad)
    assert status_text([]) == "ok"


def test_the_variance_inflation_of_correlated_residuals():
    """White residuals: 1.  Residuals correlated across bins (a smooth misfit): 1 + 2 L r with r the rms lag
    correlation beyond its expectation, the variance a sum over such bins has against white ones."""
    import math

    import numpy as np

    from pipeline.estimate.methods.structure import whiteness

    rng = np.random.default_rng(3)
    n = 400
    white = (rng.standard_normal(n) + 1j * rng.standard_normal(n)) / math.sqrt(2)
    assert whiteness((white, white), lags=6, alpha=1e-4).variance_inflation() == 1.0
    smooth = np.convolve(white, np.ones(8) / math.sqrt(8), "same")  # neighbouring bins share 7/8 of their terms
    wh = whiteness((smooth, white), lags=6, alpha=1e-4)
    assert not wh.white
    k = wh.variance_inflation()
    # the exact variance ratio of a sum over this moving average against white bins is 8 (its kernel's length)
    assert 3.0 < k < 13.0, k
