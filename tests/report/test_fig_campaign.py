"""The campaign's "margins against the flight condition" figure (pipeline.report.fig_campaign, issue 25): the
linear model as markers (never a line through unrelated test points), each estimate with its interval as an
error bar, one marker per flight, and each panel's point coloured by that margin against its own
requirement (a point whose lower gain margin misses is red there and green where its upper gain margin meets)."""
import numpy as np
import pytest
from matplotlib.colors import to_hex

from pipeline.results.overview import RowMargins, PointRow
from pipeline.estimate.clearance.verdict import margin_met
from pipeline.report.fig_campaign import MET, ORDINATES, fig_margins_vs_condition, flight_marks
from pipeline.settings import Settings

REQ = Settings().requirement  # gm_db >= 6, gm_lower_db <= -6, pm_deg >= 45


def _ci(gm, gml, pm):
    return {"gm_db": gm, "gm_lower_db": gml, "pm_deg": pm, "level": 0.95}


def _point(flight, i, head, verdict):
    return PointRow(flight=flight, segment=f"F{flight}_seg{i}", mach=0.3 + 0.1 * i + 0.01 * flight,
                    alt_ft=4000.0 * i, q_kpa=5.0 + i, gear_down=False, flight_head=head, replay_head=None,
                    linear=RowMargins(9.0 - i, -8.0 + 0.5 * i, 55.0 + i), verdict=verdict, verdict_reason="",
                    normalised=None, link=None)


#: F6_seg1 cleared; F6_seg2 not cleared by its lower gain margin only (its upper gain margin meets, its phase
#: margin's interval straddles); F8_seg1 without an interval; F8_seg2 without a lower gain margin
POINTS = [
    _point(6, 1, RowMargins(10.0, -9.0, 60.0, ci=_ci((9.0, 11.0), (-10.0, -8.0), (55.0, 65.0))), "cleared"),
    _point(6, 2, RowMargins(12.0, -3.5, 46.0, ci=_ci((11.0, 13.0), (-4.5, -2.5), (43.0, 49.0))), "not cleared"),
    _point(8, 1, RowMargins(7.0, -7.0, 50.0), "cleared"),
    _point(8, 2, RowMargins(8.0, None, 52.0, ci=_ci((7.0, 9.0), (None, None), (50.0, 54.0))), "not cleared"),
]
WANT = {("F6_seg1", "gm_db"): "met", ("F6_seg1", "gm_lower_db"): "met", ("F6_seg1", "pm_deg"): "met",
        ("F6_seg2", "gm_db"): "met", ("F6_seg2", "gm_lower_db"): "missed", ("F6_seg2", "pm_deg"): "straddles",
        ("F8_seg1", "gm_db"): "met", ("F8_seg1", "gm_lower_db"): "met", ("F8_seg1", "pm_deg"): "met",
        ("F8_seg2", "gm_db"): "met", ("F8_seg2", "pm_deg"): "met"}


@pytest.fixture(scope="module")
def fig():
    f = fig_margins_vs_condition(POINTS, REQ)
    f.canvas.draw()
    return f


def _estimates(ax):
    """{segment: (data line, error-bar container)} of a panel."""
    out = {}
    for c in ax.containers:
        gid = c[0].get_gid() or ""
        if gid.startswith("estimate:"):
            out[gid.split(":")[2]] = (c[0], c)
    return out


def test_no_line_joins_test_points(fig):
    """The linear model used to be a dashed line through its values in order of the abscissa (a zig-zag
    across unrelated test points): every line of data is markers only; the requirement is the one line."""
    for ax in fig.axes:
        for ln in ax.lines:
            if ln.get_gid() == "requirement":
                continue
            assert ln.get_linestyle() == "None" or len(ln.get_xdata()) <= 1, ln.get_gid()
        lin = [ln for ln in ax.lines if ln.get_gid() == "linear"]
        assert len(lin) == 1 and lin[0].get_marker() not in (None, "None", "")


def test_estimates_carry_their_intervals_as_error_bars(fig):
    for ax, (margin, _, _) in zip(fig.axes[::3], ORDINATES):
        est = _estimates(ax)
        for p in POINTS:
            name = p.segment
            if getattr(p.flight_head, margin) is None:
                assert name not in est
                continue
            line, c = est[name]
            lo, hi = (p.flight_head.ci or {}).get(margin, (None, None))
            if lo is None:
                assert not c.has_yerr, (margin, name)
            else:
                assert c.has_yerr, (margin, name)
                seg = c[2][0].get_segments()[0]
                assert np.allclose(sorted(seg[:, 1]), [lo, hi]), (margin, name)


def test_each_panel_colours_its_own_margin(fig):
    """F6_seg2 is not cleared by its lower gain margin: green on the upper gain margin, red on the lower,
    amber on the phase margin (its interval straddles 45 deg), whatever its overall verdict."""
    for row, (margin, _, _) in enumerate(ORDINATES):
        for ax in fig.axes[3 * row:3 * row + 3]:
            est = _estimates(ax)
            for (name, m), word in WANT.items():
                if m == margin:
                    assert to_hex(est[name][0].get_markerfacecolor()) == to_hex(MET[word][0]), (margin, name)


def test_each_flight_has_its_marker_and_legend_entry(fig):
    marks = flight_marks(POINTS)
    assert set(marks) == {6, 8} and marks[6] != marks[8]
    for ax in fig.axes:
        for name, (line, _) in _estimates(ax).items():
            assert line.get_marker() == marks[int(name[1])]
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    assert any(t.startswith("F6") for t in labels) and any(t.startswith("F8") for t in labels)
    assert "linear model" in labels and "requirement" in labels


def test_margin_met_reads_one_margin_against_its_requirement():
    assert margin_met("gm_db", 7.0, requirement=REQ) == "met"
    assert margin_met("gm_db", 5.0, (4.0, 5.5), requirement=REQ) == "missed"
    assert margin_met("gm_db", 6.5, (5.5, 7.5), requirement=REQ) == "straddles"
    assert margin_met("gm_lower_db", -3.5, (-4.5, -2.5), requirement=REQ) == "missed"
    assert margin_met("gm_lower_db", -9.0, (-10.0, -8.0), requirement=REQ) == "met"
    assert margin_met("pm_deg", None, requirement=REQ) is None
    assert margin_met("pm_deg", float("nan"), requirement=REQ) is None


def test_text_of_the_overview_figures_prints_at_7_pt_or_more(fig):
    from dataclasses import replace

    from matplotlib.text import Text

    from pipeline.report.fig_campaign import fig_campaign_envelope, fig_identified_vs_condition
    from pipeline.report.style import MIN_PRINT_PT, PRINT_MM, PRINTED_AS

    ident = [replace(p, identified={"K_q": (1.0, 0.9, 1.1, 0.2)}) for p in POINTS]
    for kind, f in (("campaign_margins", fig), ("campaign_envelope", fig_campaign_envelope(POINTS)),
                    ("campaign_identified", fig_identified_vs_condition(ident))):
        f.canvas.draw()
        scale = PRINT_MM[PRINTED_AS[kind]] / (f.get_figwidth() * 25.4)
        texts = [t for t in f.findobj(Text) if t.get_visible() and t.get_text().strip()]
        assert texts and min(t.get_fontsize() for t in texts) * scale >= MIN_PRINT_PT - 1e-9, kind
        r = f.canvas.get_renderer()
        ticks = {lab for ax in f.axes for a in (ax.xaxis, ax.yaxis) for t in a.get_major_ticks()
                 for lab in (t.label1, t.label2)}
        for t in (t for t in texts if t not in ticks):  # whole on the figure (tick labels: placed by matplotlib)
            b = t.get_window_extent(r)
            assert b.x0 >= -1 and b.y0 >= -1 and b.x1 <= f.bbox.x1 + 1 and b.y1 <= f.bbox.y1 + 1, (kind, t.get_text())
