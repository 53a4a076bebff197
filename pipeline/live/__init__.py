"""Live mode: telemetry streams (:mod:`.stream`) and ``margins watch`` (:mod:`.watch`)."""
