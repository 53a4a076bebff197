"""Progress: a tqdm bar on a terminal, one plain line per flight otherwise, nothing with --quiet."""
import io
import logging

from pipeline.batch.progress import Progress
from pipeline.record import FlightRecord


class _Tty(io.StringIO):
    def isatty(self):
        return True


def _rec(n, status="ok"):
    return FlightRecord(n, status, 0 if status == "ok" else 1, f"flight {n:3d}: {status}")


def test_plain_lines_without_a_terminal(capsys):
    err = io.StringIO()
    p = Progress([6, 7], workers=2, stream=err)
    p.done(_rec(7))
    p.done(_rec(6, "failed"))
    p.close()
    assert capsys.readouterr().out.splitlines() == ["[1/2] flight   7: ok", "[2/2] flight   6: failed"]
    assert err.getvalue() == ""  # no bar


def test_a_bar_on_a_terminal_with_the_rows_above_it(capsys):
    tty = _Tty()
    p = Progress([6, 7, 8], workers=2, stream=tty)
    assert p.bar is not None and "flight 6, 7" in tty.getvalue()  # the flights running
    p.done(_rec(6))
    p.close()
    assert "[1/3] flight   6: ok" in capsys.readouterr().out
    bar = tty.getvalue()
    assert "1/3" in bar and "flight 7, 8" in bar and "campaign" in bar


def test_quiet_prints_only_failures_as_errors(capsys, caplog):
    p = Progress([6, 7], workers=1, quiet=True, stream=_Tty())
    assert p.bar is None
    logger = logging.getLogger("pipeline.batch.progress")
    logger.addHandler(caplog.handler)  # the CLI may have stopped "pipeline" propagating to the root
    try:
        with caplog.at_level(logging.ERROR):
            p.done(_rec(6))
            p.done(_rec(7, "failed"))
    finally:
        logger.removeHandler(caplog.handler)
    assert capsys.readouterr().out == ""
    assert {r.getMessage() for r in caplog.records} == {"flight   7: failed"}


def test_a_bar_on_a_real_terminal_that_reports_no_size(capsys):
    # a pty whose size was never set (0 x 0, as under `script -qc` or some CI consoles): tqdm alone drew nothing
    import os
    import pty
    import select

    master, slave = pty.openpty()
    try:
        with os.fdopen(slave, "w", closefd=False) as tty:
            p = Progress([6, 7], workers=1, stream=tty)
            assert p.bar is not None
            p.done(_rec(6))
            p.close()
            tty.flush()
        got = b""
        while b"1/2" not in got and len(got) < 65536:  # the bar is in the pty already: never a blocking wait
            ready, _, _ = select.select([master], [], [], 10)
            if not ready:
                break
            got += os.read(master, 4096)
    finally:
        os.close(slave)
        os.close(master)
    assert b"campaign:" in got and b"1/2" in got
    assert "[1/2] flight   6: ok" in capsys.readouterr().out
