"""Certification evidence packs: build (``margins evidence``), check (``margins verify``), sign (``margins keygen``).

A pack is one deterministic zip per flight, ``flight_<NNN>_<short input hash>.zip``, holding the
flight's results and reports, the exact inputs and configuration, the software that ran (version,
commit, source, locked dependencies, platform) and a ``MANIFEST.json`` of every file's SHA-256 and
size, optionally signed with Ed25519 (``MANIFEST.sig``).  ``docs/evidence.md`` is the user's page.

* :mod:`.layout` -- the pack's file layout: every file's name in the zip and what it is (the README's table).
* :mod:`.stage` -- the flight run in a directory of its own, relative paths only (the pack's run, verify's re-run).
* :mod:`.environment` -- what ran: the software, its locked dependencies, the platform.
* :mod:`.zipio` -- the deterministic zip and the manifest.
* :mod:`.signing` -- Ed25519 keys: make them, sign, check.
* :mod:`.readme` -- the README inside the pack: what each file is, how to verify the pack.
* :mod:`.pack` -- builds a pack (``margins evidence``).
* :mod:`.rerun` -- re-derives a pack's numbers and compares its ``margins.csv`` (bit for bit, or within a tolerance).
* :mod:`.verify` -- checks a pack: its files, its signature, then the re-run (``margins verify``).
* :mod:`.cli` -- the command line's side: the options of ``margins evidence``, ``verify`` and ``keygen``.
"""
