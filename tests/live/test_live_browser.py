"""The live page in a real browser (headless Chromium over WebDriver): as a recorder appends the telemetry,
the page that ``margins watch`` keeps gains each test point's verdict by itself (its own refresh, no
reload by the test), loads with the network off, and shows no console error."""
import io
import threading
from pathlib import Path

import pytest

from pipeline.live.stream import FollowFile
from pipeline.live.watch import watch
from pipeline.settings import Settings
from streams import flight_log, stream_bytes

ROOT = Path(__file__).resolve().parents[2]
ADIR = ROOT / "configs" / "aircraft"
EOS = 8  # the Arrow IPC end-of-stream marker: continuation token and a zero length


def _rows(b):
    """(segment, verdict text) of every test point row on the page as it stands."""
    ids = b.driver.execute_script("return Array.from(document.querySelectorAll('tr.point')).map("
                                  "r => [r.id, r.querySelector('td.verdict').textContent.trim()]);")
    return [(i.removeprefix("seg-"), v) for i, v in ids]


# flight 6 (218 s, two test points) through the watcher and a browser, ~10 s on a quiet machine.  Every wait
# is for an event, with a ceiling of at least 10x what it needs on a loaded machine (the stream's end, with the
# watcher's last test point and its batch run, took up to ~50 s under load for flight 8's 500 s: 600 s)
@pytest.mark.slow
def test_the_live_page_gains_each_verdict_as_the_stream_advances(campaign_dir, campaign_runs, tmp_path, browser):
    df, md = flight_log(campaign_dir, 6)
    segs = campaign_runs[1][6].segments
    raw = stream_bytes(df, md)
    # the recorder pauses 3 s after the first test point's analysis window, then after the second's
    cuts = []
    for s in segs[:2]:
        per = round(0.25 * float(md["sample_rate_hz"]))  # write_stream's rows per batch
        k = -(-int((df["time_s"] <= s.segment.win_end_s + 3.0).sum()) // per) * per
        prefix = stream_bytes(df.iloc[:k], md)[:-EOS]
        assert raw.startswith(prefix)  # the same batches: the file holds exactly the stream up to `mid`
        cuts.append(len(prefix))
    path = tmp_path / "tele.arrows"
    path.write_bytes(raw[:cuts[0]])
    out = tmp_path / "live"
    result, written = {}, [cuts[0]]

    def record(upto: int) -> None:
        """The recorder appends the stream's bytes up to ``upto``."""
        with open(path, "ab") as fh:
            fh.write(raw[written[0]:upto])
        written[0] = max(written[0], upto)

    def run():
        result["r"] = watch(io.BufferedReader(FollowFile(path, idle_timeout_s=600.0)), name=str(path), out=out,
                            settings=Settings(), aircraft_dir=ADIR, report=False, say=lambda s: None)

    th = threading.Thread(target=run, daemon=True)
    th.start()
    try:
        page = out / "live.html"
        browser.wait_for(lambda b: page.is_file(), timeout_s=300, what="live.html")
        browser.open(page, offline=True)
        first = browser.wait_for(lambda b: _rows(b), timeout_s=300, what="the first test point's row")
        assert [s for s, _ in first] == ["F6_seg1"]
        assert "Live: this page reloads every 2 s" in browser.wait_for(lambda b: " ".join(b.text("#state")),
                                                                       timeout_s=300, what="the page's state line")
        record(cuts[1])  # the recorder goes on: the second test point
        second = browser.wait_for(lambda b: len(_rows(b)) == 2 and _rows(b), timeout_s=300,
                                  what="the second test point's row, after the page's own refresh")
        record(len(raw))  # and to the end of the stream
        # mid-reload the page may have no #state yet: an empty list, look again
        browser.wait_for(lambda b: "The stream has ended" in " ".join(browser.text("#state")), timeout_s=600,
                         what="the end of the stream")
        th.join(timeout=600)
        final = _rows(browser)
        assert browser.images_loaded() == [True]  # the latest Nichols chart, embedded
        errors = browser.console_errors()
    finally:
        record(len(raw))  # a failed wait: the stream still ends, so the watcher ends now, not at its idle timeout
        th.join(timeout=600)
    r = result["r"]
    assert r.error is None
    live = [(v.segment, v.verdict.upper()) for v in r.verdicts]
    assert [s.segment.name for s in segs] == [s for s, _ in live] and len(live) == 2
    assert second == live[:2] and final == live  # each row in the console's words, as the stream advanced
    assert errors == []
