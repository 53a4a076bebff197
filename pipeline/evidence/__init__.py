"""Certification evidence packs: build (``margins evidence``), check (``margins verify``), sign (``margins keygen``).

A pack is one deterministic zip per flight, ``flight_<NNN>_<short input hash>.zip``, holding the
flight's results and reports, the exact inputs and configuration, the software that ran (version,
commit, source, locked dependencies, platform) and a ``MANIFEST.json`` of every file's SHA-256 and
size, optionally signed with Ed25519 (``MANIFEST.sig``).  ``docs/evidence.md`` is the user's page.

* :mod:`.pack` builds a pack; :mod:`.stage` runs the flight with relative paths in a directory of its own;
* :mod:`.zipio` writes the deterministic zip and the manifest; :mod:`.environment` gathers the software,
  its dependencies and the platform; :mod:`.readme` is the README inside the pack;
* :mod:`.verify` checks the files and the signature; :mod:`.rerun` re-derives and compares the numbers;
* :mod:`.signing` makes keys, signs and checks.
"""
