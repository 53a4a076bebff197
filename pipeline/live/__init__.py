"""Live mode: margins on the test-point console as the telemetry arrives (``margins watch``).

* :mod:`.stream` -- flight-test telemetry as an Arrow IPC stream: writing one, reading one as it arrives.
* :mod:`.page` -- the live page, ``OUT/live.html``, rewritten after each test point.
* :mod:`.watch` -- the watch: each 3-2-1-1 analysed once its window has passed, its verdict said.
* :mod:`.cli` -- the command line of the live mode: ``margins watch`` and ``margins simulate --live``.
"""
