"""The aircraft and its exact sampled-data loop: the lowest floor of the numerical stages (it imports none of them).

* :mod:`.sigproc` -- small helpers on 1-D sampled signals: runs of a mask, gap filling, smoothing, level crossings.
* :mod:`.atmosphere` -- the ISA (density, speed of sound, true airspeed) and the vertical Dryden gust.
* :mod:`.aircraft` -- the aircraft definition every stage reads the aircraft through (never the TOML).
* :mod:`.discrete` -- exact zero-order-hold discretisation with a computation delay of any length.
* :mod:`.loop` -- the exact sampled-data broken loop of DESIGN.md §2 and the realisations it is built from.
* :mod:`.modal` -- the same exact plant P2 -> (q, Nz) in closed form, for many parameter vectors at once.
"""
