"""Fixtures of the evidence-pack tests: packs of flight 10 (one segment, the fastest) of the session's
synthetic campaign (``campaign_dir``), built once per session without the report (the report is not
what these tests are about; the slow tests build full packs), and a zip rewriter that tampers with one."""
import zipfile
from pathlib import Path

import pytest

from pipeline.evidence.pack import build_pack
from pipeline.evidence.signing import keygen

ROOT = Path(__file__).resolve().parents[2]
ADIR = ROOT / "configs" / "aircraft"
FLIGHT = 10


@pytest.fixture(scope="session")
def keys(tmp_path_factory):
    """(private key, public key) made by ``margins keygen``'s function."""
    key, pub, _ = keygen(tmp_path_factory.mktemp("keys"))
    return key, pub


def _pack(campaign_dir, out, **kw):
    return build_pack(FLIGHT, data_dir=campaign_dir, out_dir=out, aircraft_dir=ADIR, report=False, **kw)


@pytest.fixture(scope="session")
def pack(campaign_dir, tmp_path_factory):
    """An unsigned pack of flight 10, no report."""
    return _pack(campaign_dir, tmp_path_factory.mktemp("pack"))


@pytest.fixture(scope="session")
def signed_pack(campaign_dir, tmp_path_factory, keys):
    """A signed pack of flight 10, no report."""
    return _pack(campaign_dir, tmp_path_factory.mktemp("signed"), sign_key=keys[0])


@pytest.fixture(scope="session")
def no_inputs_pack(campaign_dir, tmp_path_factory):
    """A ``--no-inputs`` pack of flight 10, no report."""
    return _pack(campaign_dir, tmp_path_factory.mktemp("noinputs"), no_inputs=True)


@pytest.fixture
def rewrite(tmp_path):
    """``rewrite(src, change={name: bytes}, remove=(names), add={name: bytes})``: a copy of the zip ``src``."""
    def _rewrite(src: Path, *, change=None, remove=(), add=None) -> Path:
        change, add = change or {}, add or {}
        dst = tmp_path / f"tampered_{len(list(tmp_path.iterdir()))}_{src.name}"
        with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w", zipfile.ZIP_DEFLATED) as zout:
            for info in zin.infolist():
                if info.filename in remove:
                    continue
                zout.writestr(info, change.get(info.filename, zin.read(info.filename)))
            for name, data in add.items():
                zout.writestr(name, data)
        return dst
    return _rewrite

