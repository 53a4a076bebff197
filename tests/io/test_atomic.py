"""The one atomic writer (pipeline/io/atomic.py)."""
import stat

import pytest

from pipeline.io.atomic import atomic_write


def test_bytes_written_with_parent_and_mode(tmp_path):
    p = tmp_path / "new" / "dir" / "out.bin"
    assert atomic_write(p, b"hello\n") == p
    assert p.read_bytes() == b"hello\n"
    assert stat.S_IMODE(p.stat().st_mode) == 0o644
    assert sorted(x.name for x in p.parent.iterdir()) == ["out.bin"]


def test_writer_function_gets_a_temporary_in_the_same_directory(tmp_path):
    p = tmp_path / "out.txt"
    seen = []

    def writer(tmp):
        seen.append(tmp)
        assert tmp.parent == p.parent and tmp != p and tmp.exists()
        tmp.write_text("content", encoding="utf-8")

    atomic_write(p, writer)
    assert p.read_text(encoding="utf-8") == "content"
    assert len(seen) == 1 and not seen[0].exists()
    # a second write replaces the first
    atomic_write(p, b"second")
    assert p.read_bytes() == b"second"
    assert [x.name for x in tmp_path.iterdir()] == ["out.txt"]


def test_failing_writer_leaves_no_temporary_and_the_old_file(tmp_path):
    p = tmp_path / "out.txt"
    p.write_bytes(b"previous")

    def writer(tmp):
        tmp.write_bytes(b"half a fi")
        raise RuntimeError("disk on fire")

    with pytest.raises(RuntimeError, match="disk on fire"):
        atomic_write(p, writer)
    assert p.read_bytes() == b"previous"
    assert [x.name for x in tmp_path.iterdir()] == ["out.txt"]


def test_failing_writer_without_a_previous_file(tmp_path):
    p = tmp_path / "out.txt"

    def writer(tmp):
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        atomic_write(p, writer)
    assert list(tmp_path.iterdir()) == []


def test_bad_bytes_leave_no_temporary(tmp_path):
    p = tmp_path / "out.txt"
    p.write_bytes(b"previous")
    with pytest.raises(TypeError):
        atomic_write(p, "text, not bytes")
    assert p.read_bytes() == b"previous"
    assert [x.name for x in tmp_path.iterdir()] == ["out.txt"]


def test_several_files_are_written_together_or_not_at_all(tmp_path, monkeypatch):
    from pipeline.io import atomic
    from pipeline.io.atomic import atomic_write_many

    a, b = tmp_path / "flight_001.parquet", tmp_path / "sub" / "flight_001.import.json"
    assert atomic_write_many({a: b"log", b: b"summary"}) == [a, b]
    assert (a.read_bytes(), b.read_bytes()) == (b"log", b"summary")
    assert stat.S_IMODE(a.stat().st_mode) == 0o644
    real = atomic.os.fdopen
    calls = []

    def failing(fd, mode):  # the second file cannot be written (a full disk): neither is replaced
        calls.append(fd)
        if len(calls) == 2:
            atomic.os.close(fd)
            raise OSError(28, "No space left on device")
        return real(fd, mode)

    monkeypatch.setattr(atomic.os, "fdopen", failing)
    with pytest.raises(OSError):
        atomic_write_many({a: b"new log", b: b"new summary"})
    assert (a.read_bytes(), b.read_bytes()) == (b"log", b"summary")
    assert sorted(p.name for p in tmp_path.rglob("*") if p.is_file()) == ["flight_001.import.json", "flight_001.parquet"]
