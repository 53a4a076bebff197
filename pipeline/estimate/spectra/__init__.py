"""Spectra: the frequency responses of one analysis window.

* :mod:`.transform` -- de-biasing, FFT or chirp-z over a band, dB levels;
* :mod:`.coherence` -- coherence and the random errors of the responses.
"""
