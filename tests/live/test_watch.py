"""margins watch: live verdicts equal the batch ones; a short stream, a bad batch and damaged framing said so."""
import csv
import io
import subprocess
import sys
import threading
import time
from pathlib import Path

import pandas as pd
import pyarrow.parquet as pq
import pytest

from pipeline.estimate.clearance.verdict import HEADLINE_METHOD
from pipeline.live.stream import FollowFile, write_stream
from pipeline.live.watch import watch
from pipeline.results import fmt
from pipeline.settings import Settings
from streams import flight_log, stream_bytes

ROOT = Path(__file__).resolve().parents[2]
ADIR = ROOT / "configs" / "aircraft"


_log = flight_log


def _stream(df, md) -> io.BytesIO:
    return io.BytesIO(stream_bytes(df, md))


def _rows(path):
    return list(csv.DictReader(open(path, encoding="utf-8")))


@pytest.fixture(scope="module")
def batch8(run8):
    """margins.csv of flight 8's batch run."""
    return _rows(run8.out_dir / "margins.csv")


@pytest.mark.slow  # a 500 s flight through the watcher, ~25 s
def test_a_stream_at_full_speed_gives_the_batch_margins(campaign_dir, batch8, tmp_path):
    df, md = _log(campaign_dir, 8)
    lines = []
    r = watch(_stream(df, md), name="test-stream", out=tmp_path, settings=Settings(), aircraft_dir=ADIR,
              report=False, say=lines.append)
    assert r.error is None and not r.refused
    head = {x["segment"]: x for x in batch8 if (x["source"], x["method"]) == ("flight", HEADLINE_METHOD)}
    assert [v.segment for v in r.verdicts] == list(head) and len(lines) == len(head) == 5
    for v in r.verdicts:  # the live line carries the batch's numbers and verdict, word for word
        b = head[v.segment]
        assert v.verdict == b["verdict"]
        assert f"GM {b['gm_db']} dB, GM- {b['gm_lower_db']} dB, PM {b['pm_deg']}° ({b['status']})" in v.line
        assert f"{b['verdict'].upper()} — {b['verdict_reason']}" in v.line
    # the recorded log and the end-of-stream batch run: margins.csv as margins run writes it (the log's hash aside)
    live = _rows(tmp_path / "flight_008" / "margins.csv")
    assert [{k: v for k, v in x.items() if k != "input_hash"} for x in live] == \
        [{k: v for k, v in x.items() if k != "input_hash"} for x in batch8]
    assert (tmp_path / "flight_008" / "results.json").is_file()
    rec = pq.read_table(tmp_path / "flight_008.parquet").to_pandas()
    pd.testing.assert_frame_equal(rec, df[rec.columns], check_dtype=False)


@pytest.mark.slow
def test_a_stream_that_stops_a_second_after_the_input_is_window_cut_live_and_batch_alike(campaign_dir, tmp_path):
    """Issue 24: a stream ending 1 s after the 3-2-1-1 (its settling cut) used to give "no verdict" live and
    then "cleared" in the batch run at the end of the same watch.  Now one rule: the window is cut short of
    post_s, every estimate carries ``window cut``, and live and batch give the same verdict, never cleared."""
    df, md = _log(campaign_dir, 6)
    first = df[df["time_s"] <= 120.0]  # F6_seg1 (57-74 s) and its settling, not F6_seg2 (from 168 s)
    full = watch(_stream(first, md), name="s", out=tmp_path / "full", settings=Settings(), aircraft_dir=ADIR,
                 report=False, say=lambda s: None)
    (v,) = full.verdicts
    assert v.verdict == "cleared"  # the test can fail: the whole window clears
    post = Settings().segments.post_s
    cut = df[df["time_s"] <= v.window_end_s - post + 1.0]  # one second of settling after the input
    lines = []
    r = watch(_stream(cut, md), name="s", out=tmp_path / "cut", settings=Settings(), aircraft_dir=ADIR,
              report=False, say=lines.append)
    (lv,) = r.verdicts
    assert lv.verdict == "inconclusive" and "window cut: the log ends 1.0" in lv.line, lv.line
    # what to fly next follows the inconclusive point's line, naming the note that bars its clearance
    assert lines[lines.index(lv.line) + 1].startswith("  next: ") and "window cut" in lines[-1]
    batch = {x["segment"]: x for x in _rows(tmp_path / "cut" / "flight_006" / "margins.csv")
             if (x["source"], x["method"]) == ("flight", HEADLINE_METHOD)}
    assert batch[lv.segment]["verdict"] == lv.verdict and "window cut" in batch[lv.segment]["status"]
    assert f"{lv.verdict.upper()} — {batch[lv.segment]['verdict_reason']}" in lv.line


@pytest.mark.slow
def test_a_batch_that_breaks_the_contract_is_reported_and_the_watch_goes_on(campaign_dir, tmp_path):
    df, md = _log(campaign_dir, 10)
    bad = df.copy()
    k = (bad["time_s"] >= 5.0) & (bad["time_s"] < 5.25)
    bad.loc[k, "time_s"] = bad.loc[k, "time_s"] - 100.0  # a batch whose clock jumped back
    lines = []
    r = watch(_stream(bad, md), name="tele", out=tmp_path, settings=Settings(), aircraft_dir=ADIR, report=False,
              say=lines.append)
    assert len(r.refused) == 1 and "tele: batch from t=-95.000 s to t=-94.7" in r.refused[0]
    assert "breaks the contract (time_s not increasing): skipped" in r.refused[0]
    assert [v.segment for v in r.verdicts] == ["F10_seg1"] and r.verdicts[0].verdict is not None
    # F10_seg1 of this campaign is inconclusive (its fit's note 'unmodelled'): the console says what to fly next
    # under its line, and the live page shows it (pipeline.plan.advice)
    v = r.verdicts[0]
    assert v.verdict == "inconclusive"
    nxt = lines[lines.index(v.line) + 1]
    assert nxt.startswith("  next: ") and "3-2-1-1" in nxt and "after fusion" in nxt
    assert "<b>Next:</b> " + nxt[len("  next: "):].split(" (")[0] in (tmp_path / "live.html").read_text()


@pytest.mark.slow
def test_damaged_framing_ends_the_watch_with_a_clear_error_keeping_the_verdicts(campaign_dir, tmp_path):
    df, md = _log(campaign_dir, 10)
    raw = _stream(df, md).getvalue()
    broken = raw[:int(len(raw) * 0.97)] + b"\x00\x11garbage" * 4  # after the segment's window
    lines = []
    r = watch(io.BytesIO(broken), name="tele", out=tmp_path, settings=Settings(), aircraft_dir=ADIR, report=False,
              say=lines.append)
    assert r.error and r.error.startswith("tele: the stream's framing is damaged")
    assert [v.segment for v in r.verdicts] == ["F10_seg1"] and r.verdicts[0].verdict is not None
    assert r.outcome is None


@pytest.mark.slow
def test_a_file_that_a_recorder_appends_to_is_followed(campaign_dir, tmp_path):
    df, md = _log(campaign_dir, 10)
    path = tmp_path / "tele.arrows"
    path.write_bytes(b"")

    def record():
        with open(path, "ab") as fh:
            write_stream(df, fh, flight=10, aircraft=md["aircraft"], sample_rate_hz=float(md["sample_rate_hz"]),
                         speed=400.0)

    th = threading.Thread(target=record)
    th.start()
    try:
        # the stream's end-of-stream marker ends the watch; the idle timeout is only the ceiling of a failure
        r = watch(io.BufferedReader(FollowFile(path, idle_timeout_s=300.0)), name=str(path), out=tmp_path / "o",
                  settings=Settings(), aircraft_dir=ADIR, report=False, say=lambda s: None)
    finally:
        th.join()
    assert r.error is None and [v.segment for v in r.verdicts] == ["F10_seg1"]
    assert (tmp_path / "o" / "flight_010" / "margins.csv").is_file()


@pytest.mark.slow
def test_cli_simulate_live_into_watch(tmp_path):
    exe = [sys.executable, "-m", "pipeline"]
    sim = subprocess.run(exe + ["simulate", "--live", "--flight", "10", "--speed", "0", "--stream",
                                str(tmp_path / "s.arrows"), "--aircraft-dir", str(ADIR)], capture_output=True)
    assert sim.returncode == 0, sim.stderr
    said = sim.stdout.decode().strip().splitlines()  # every command says what it wrote
    assert said[-1].startswith(f"{tmp_path / 's.arrows'} (flight 10: ") and "streamed" in said[-1]
    w = subprocess.run(exe + ["watch", "--stream", str(tmp_path / "s.arrows"), "--out", str(tmp_path / "o"),
                              "--aircraft-dir", str(ADIR), "--no-report", "--idle-timeout", "60"],
                       capture_output=True, text=True)
    assert w.returncode == 0, w.stderr
    first = w.stdout.splitlines()[0]
    assert first.startswith("F10_seg1  M 0.3") and (" CLEARED — " in first or " NOT CLEARED — " in first
                                                    or " INCONCLUSIVE — " in first)
    assert "flight  10: 1 segment," in w.stdout
    assert f"recorded log: {tmp_path / 'o' / 'flight_010.parquet'}; live page: {tmp_path / 'o' / 'live.html'}" in w.stdout
    last = w.stdout.splitlines()[-1]  # the batch run's verdict, as `margins run` ends
    assert last.startswith("flight 10: ") and last.endswith(f"-> {tmp_path / 'o' / 'flight_010' / 'margins.csv'}")
    assert fmt.number(0.0, "gm_db") == "0.00"  # the console prints numbers as margins.csv does
    bad = subprocess.run(exe + ["simulate", "--flight", "10"], capture_output=True, text=True)
    assert bad.returncode == 2 and "--flight, --speed and --stream go with --live" in bad.stderr
    bad = subprocess.run(exe + ["simulate", "--live", "--flight", "9"], capture_output=True, text=True)
    assert bad.returncode == 2 and "no flight 9 (its flights are 6, 7, 8, 10)" in bad.stderr
    _ = time  # noqa: F841


@pytest.mark.slow
def test_the_live_page_shows_each_verdict_offline(campaign_dir, tmp_path):
    """OUT/live.html: self-contained (no script, nothing fetched), reloading while live, a row per test point
    in the console's words and the latest Nichols chart; kept up to date as the stream advances."""
    import re

    df, md = _log(campaign_dir, 10)
    seen = []

    def say(line):  # the page as it stood when each console line was printed (the row comes right after)
        seen.append((tmp_path / "live.html").read_text(encoding="utf-8"))

    r = watch(_stream(df, md), name="s", out=tmp_path, settings=Settings(), aircraft_dir=ADIR, report=False, say=say)
    (v,) = r.verdicts
    assert "no test point yet" in seen[0] and 'http-equiv="refresh"' in seen[0]
    page = (tmp_path / "live.html").read_text(encoding="utf-8")
    assert "<script" not in page and not re.search(r'(src|href)="(https?:)?//', page)
    assert 'http-equiv="refresh"' not in page and "The stream has ended" in page
    row = re.search(r'<tr class="point" id="seg-F10_seg1">(.*?)</tr>', page, re.S).group(1)
    assert v.verdict.upper() in row and "0.385" in row
    assert '<img id="nichols" src="data:image/png;base64,' in page


def _with_late_corrections(df):
    """Flight 10 (one 3-2-1-1 at 47 s) lengthened to 300 s with copies of its first 40 s (stick and P1 at a fifth:
    a calmer pilot), and at 250 s the pilot's corrections drawing a 3-2-1-1 at 0.15 of the real one's size
    (P1 through the stick filter)."""
    import numpy as np
    from scipy.signal import lfilter

    from pipeline.io.aircraft_file import load_aircraft

    fs = 80.0
    quiet = df[df["time_s"] < 40.0]
    parts, t_end = [df], float(df["time_s"].iloc[-1])
    while t_end < 300.0:
        q = quiet.copy()
        q["time_s"] = t_end + (np.arange(len(q)) + 1) / fs
        q["stick_pitch"] *= 0.2
        q["p1_deg"] *= 0.2
        parts.append(q)
        t_end = float(q["time_s"].iloc[-1])
    out = pd.concat(parts, ignore_index=True)
    t = out["time_s"].to_numpy()
    shape = np.zeros(len(t))
    for (a, b), lv in zip(((250.0, 252.1), (252.1, 253.5), (253.5, 254.2), (254.2, 254.9)), (0.15, -0.15, 0.15, -0.15)):
        shape[(t >= a) & (t < b)] = lv
    tf = load_aircraft("lca-like", ADIR).stick_filter.discrete(1.0 / fs)
    out["stick_pitch"] = out["stick_pitch"] + shape
    out["p1_deg"] = out["p1_deg"] + lfilter(np.atleast_1d(tf.num), np.atleast_1d(tf.den), shape)
    return out


@pytest.mark.slow  # a 300 s flight through the watcher, ~10 s
def test_live_thresholds_are_those_of_the_flight_so_far_not_of_the_buffer(campaign_dir, tmp_path):
    """150 s after the flight's only 3-2-1-1 has left the buffer, corrections at 0.15 of its size draw the
    shape: the batch run takes them as corrections (``min_amp_frac``), and so does the live view, whose
    thresholds are relative to the largest input flown so far, not to what is left in its buffer."""
    from pipeline.estimate.segments.label import find_segments
    from pipeline.io.flightlog import read_flight, write_flight

    df, md = _log(campaign_dir, 10)
    long = _with_late_corrections(df)
    p = write_flight(long, tmp_path / "flight_010.parquet", flight=10, aircraft="lca-like", sample_rate_hz=80.0)
    segs = find_segments(read_flight(p, aircraft_dir=ADIR), overrides_dir=None)
    assert [round(s.start_s) for s in segs] == [47]  # the batch: one test point
    r = watch(_stream(long, md), name="s", out=tmp_path / "live", settings=Settings(), aircraft_dir=ADIR,
              report=False, say=lambda s: None)
    assert [round(v.start_s) for v in r.verdicts] == [47], [(v.segment, v.start_s) for v in r.verdicts]


@pytest.mark.parametrize("how", ["shrink", "replace", "remove"])
def test_a_followed_file_that_shrinks_or_is_replaced_ends_the_reading_with_a_clear_error(tmp_path, how):
    """Issue 24: a followed file that shrank made ``watch`` wait forever, silently.  A file the recorder only
    appends to that shrinks, is replaced by another or removed ends the reading with a StreamError naming it."""
    import os

    from pipeline.live.stream import StreamError

    p = tmp_path / "tele.arrow"
    p.write_bytes(b"x" * 100)
    f = FollowFile(p, poll_s=0.01)
    assert f.read(100) == b"x" * 100
    if how == "shrink":
        with open(p, "r+b") as fh:
            fh.truncate(10)
    elif how == "replace":
        (tmp_path / "new").write_bytes(b"y" * 200)
        os.replace(tmp_path / "new", p)
    else:
        p.unlink()
    with pytest.raises(StreamError, match={"shrink": "shrank from 100 to 10 bytes", "replace": "replaced by another",
                                           "remove": "was removed after 100 bytes"}[how]):
        f.read(1)
    f.close()


def test_watch_ends_with_the_error_of_a_followed_file_that_shrank(campaign_dir, tmp_path):
    """The watch keeps what it had, says why it ended, and exits 1 (its result carries the error)."""
    df, md = _log(campaign_dir, 10)
    raw = _stream(df, md).getvalue()
    p = tmp_path / "tele.arrow"
    p.write_bytes(raw[:len(raw) // 2])  # the recorder has written half of the flight
    fh = io.BufferedReader(FollowFile(p, poll_s=0.01))

    def shrink():
        _wait_for(lambda: (tmp_path / "o" / "flight_010.parquet").exists())
        with open(p, "r+b") as out:
            out.truncate(1000)
    threading.Thread(target=shrink, daemon=True).start()
    r = watch(fh, name=str(p), out=tmp_path / "o", settings=Settings(), aircraft_dir=ADIR, report=False,
              say=lambda s: None)
    assert r.error is not None and "the followed file shrank from" in r.error and str(p) in r.error


def _wait_for(pred, timeout_s=120.0):
    t0 = time.monotonic()
    while not pred():
        assert time.monotonic() - t0 < timeout_s
        time.sleep(0.02)
