"""Figures of the flight report (pipeline.report.figures and the modules behind it): every figure
draws for the flight-8 results, in memory and read back from results.json alike; a segment without
Method III, without data or without a replay gets its figures with the reason written on them
instead of an exception; drawing changes nothing in matplotlib or the warnings filters, forks
nothing, and a figure drawn again on a reused layout is the same picture as a new one."""
import base64
import os
import subprocess
import sys
import textwrap
import warnings

import matplotlib
import numpy as np
import pytest
from matplotlib.figure import Figure
from matplotlib.text import Text
from PIL import Image

from pipeline.estimate.status import Issue, Status
from pipeline.report import figures, render
from report_cases import BAD, REASON, bad_data, with_segments, without_method_iii, without_replay

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def _texts(fig: Figure) -> str:
    return " ".join(t.get_text() for t in fig.findobj(Text)).replace("\n", " ")


def _all(seg, settings) -> dict[str, Figure]:
    return {kind: figures.draw(kind, seg, settings) for kind in figures.FIGURES}


def _rc() -> dict:
    return {k: matplotlib.rcParams._get(k) for k in matplotlib.rcParams}


@pytest.fixture(params=["memory", pytest.param("json", marks=pytest.mark.slow)])
def res(request, results8, results8_json):
    return results8 if request.param == "memory" else results8_json


@pytest.mark.slow  # every figure of five segments
def test_every_figure_draws_for_every_segment(results8):
    res = results8
    assert isinstance(figures.fig_envelope(res), Figure)
    assert len(res.segments) == 5
    for seg in res.segments:
        for name, fig in _all(seg, res.settings).items():
            assert isinstance(fig, Figure), name
            fig.canvas.draw()  # drawing, not only building, must work


@pytest.mark.slow
def test_figures_from_results_json_are_those_from_memory(results8, results8_json):
    """The report drawn from results.json (an evidence pack's rerun, the campaign) is the one drawn from the run:
    the same PNG bytes, figure by figure (one segment's six, and the envelope)."""
    a, b = (with_segments(r, r.segments[3:4]) for r in (results8, results8_json))
    for kind in figures.FIGURES:
        for sa, sb in zip(a.segments, b.segments):
            assert render.png_bytes(render.draw(kind, sa, a.settings), 50) == \
                render.png_bytes(render.draw(kind, sb, b.settings), 50), (sa.segment.name, kind)
    assert render.png_bytes(figures.fig_envelope(a), 50) == render.png_bytes(figures.fig_envelope(b), 50)


def test_figure_functions_take_the_model(results8):
    seg = results8.segments[3]
    zone = results8.settings.methods.zone
    for fig in (figures.fig_input_quality(seg), figures.fig_methods_nichols(seg, zone=zone),
                figures.fig_freq_response(seg, "flight"), figures.fig_nichols(seg, "replay", zone=zone),
                figures.fig_nichols(seg, "flight", zone=zone)):
        assert isinstance(fig, Figure)
        assert seg.segment.name in _texts(fig)
        assert "not available" not in _texts(fig)
    fig = figures.fig_spectra(seg, "flight", q_cutoff_db=-30.0, nz_cutoff_db=-25.0)
    assert "cut-off -30 dB" in _texts(fig) and "cut-off -25 dB" in _texts(fig)


def test_nichols_axes_in_degrees_and_db(results8):
    seg = next(s for s in results8.segments if s.segment.name == "F8_seg4")
    ax = figures.fig_nichols(seg, "flight", zone=results8.settings.methods.zone).axes[0]
    assert ax.get_xlim() == (-360.0, 0.0)
    assert "deg" in ax.get_xlabel() and "dB" in ax.get_ylabel()
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    for want in ("Method III", "linear model", "XLB (lower bounds)", "XUB (upper bounds)", "exclusion zone",
                 "Method III crossings", "linear-model crossings", "closest approach"):
        assert want in labels


def test_exclusion_zone_from_the_settings(results8):
    from pipeline.estimate.margins.classical import ExclusionZone

    seg = results8.segments[0]
    ax = figures.fig_nichols(seg, "flight", zone=ExclusionZone(gain_db=12.0, phase_deg=30.0)).axes[0]
    zone = next(p for p in ax.patches if p.get_label() == "exclusion zone")
    xy = zone.get_xy()
    assert np.isclose(xy[:, 1].max(), 12.0) and np.isclose(xy[:, 0].min(), -210.0)


def test_wrap_phase():
    np.testing.assert_allclose(figures.wrap_phase([-180.0, 0.0, 10.0, -370.0, 246.0]),
                               [-180.0, -360.0, -350.0, -10.0, -114.0])
    assert np.isnan(figures.wrap_phase([None])[0])


def test_method_iii_missing_shows_reason(res):
    seg = without_method_iii(res.segments[0])
    figs = _all(seg, res.settings)
    for name, fig in figs.items():
        assert isinstance(fig, Figure), name
        fig.canvas.draw()
    for name in ("nichols_flight", "nichols_replay", "freqresp"):
        assert REASON in _texts(figs[name]), name


def test_bad_data_segment_shows_reason(results8_json):
    seg = bad_data(results8_json.segments[1])
    for name, fig in _all(seg, results8_json.settings).items():
        assert isinstance(fig, Figure), name
        fig.canvas.draw()
        assert BAD in _texts(fig), name


def test_segment_without_replay_says_so(results8):
    seg = without_replay(results8.segments[2])
    fig = figures.draw("nichols_replay", seg, results8.settings)
    assert "no replay analysis" in _texts(fig)
    assert "not available" not in _texts(figures.draw("nichols_flight", seg, results8.settings))


def test_unusable_method_iii_drawn_with_its_status(results8):
    seg = results8.segments[0]
    e = seg.estimate("flight", "III")
    bad = e.model_copy(update={"status": "closed loop unstable", "usable": False,
                               "issues": [Issue(code=Status.CLOSED_LOOP_UNSTABLE)]})
    seg = seg.model_copy(update={"estimates": [bad if x is e else x for x in seg.estimates]})
    fig = figures.draw("nichols_flight", seg, results8.settings)
    assert "Method III" in [t.get_text() for t in fig.axes[0].get_legend().get_texts()]  # the curve is drawn
    assert "Method III: closed loop unstable" in _texts(fig)


def test_envelope_without_segments_says_so(results8):
    fig = figures.fig_envelope(with_segments(results8, []))
    assert "no segments labelled" in _texts(fig)
    assert fig.axes[0].get_legend() is None


@pytest.mark.slow  # every figure of flight 8 drawn: the report tests draw them too
def test_render_all_writes_png_files(results8_json, tmp_path):
    res = with_segments(results8_json, [results8_json.segments[0], bad_data(results8_json.segments[1])])
    out = figures.render_all(res, tmp_path)
    assert list(out) == figures.figure_names(res)
    assert len(out) == 1 + 2 * len(figures.FIGURES)
    for name, (path, uri) in out.items():
        assert path == tmp_path / f"{name}.png"
        data = path.read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n", name
        assert uri.startswith("data:image/png;base64,") and base64.b64decode(uri.split(",", 1)[1]) == data
    assert not list(tmp_path.glob(".*")), "temporary files left"


@pytest.mark.slow
def test_reused_layouts_draw_the_same_figures_as_new_ones(results8, tmp_path):
    """render_all lays out each kind of figure once and draws every segment on it: the PNGs must be
    those of figures drawn from scratch, whatever the previous segment drew (a bad-data segment,
    one without Method III, in between)."""
    segs = results8.segments
    res = with_segments(results8, [bad_data(segs[1]), without_method_iii(segs[2]), segs[3]])
    out = render.render_all(res, tmp_path, dpi=60)
    for seg in res.segments:
        for kind in figures.FIGURES:
            fresh = render.png_bytes(render.draw(kind, seg, res.settings), 60)
            assert out[f"{seg.segment.name}_{kind}"][0].read_bytes() == fresh, (seg.segment.name, kind)


@pytest.mark.slow
def test_figure_dpi_from_the_settings(results8, tmp_path):
    report = results8.settings.report.model_copy(update={"figure_dpi": 60})
    res = with_segments(results8.model_copy(update={"settings": results8.settings.model_copy(
        update={"report": report})}), results8.segments[:1])
    out = figures.render_all(res, tmp_path)
    assert Image.open(out["F8_envelope"][0]).size == (round(5.6 * 60), round(3.6 * 60))
    assert Image.open(out["F8_seg1_spectra"][0]).size == (round(7.2 * 60), round(5.0 * 60))


def test_drawing_warns_nothing_forks_nothing_and_restores_rc(results8, tmp_path, monkeypatch):
    """A segment without data used to draw empty legends (a warning per figure on the terminal);
    drawing must be serial (no fork behind the caller's back) and leave rcParams as it found them."""
    def no_fork():
        raise AssertionError("render_all forked")

    monkeypatch.setattr(os, "fork", no_fork)
    rc = _rc()
    res = with_segments(results8, [bad_data(results8.segments[0]), without_replay(results8.segments[1]),
                                   without_method_iii(results8.segments[2])])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        figures.render_all(res, tmp_path)
        figures.fig_envelope(with_segments(results8, [])).canvas.draw()
    assert _rc() == rc


def test_importing_the_figures_changes_nothing(tmp_path):
    """No backend selected, no rcParams changed, no warnings filter installed, pyplot not imported
    (run in a fresh interpreter, with a backend other than Agg chosen by the user)."""
    code = textwrap.dedent("""
        import sys, warnings, matplotlib
        # the rest of the pipeline first (python-control installs warnings filters of its own)
        import pipeline.results.schema, pipeline.estimate.margins.classical, pipeline.settings, pipeline.io.atomic
        rc = lambda: {k: matplotlib.rcParams._get(k) for k in matplotlib.rcParams}
        before, filters = rc(), list(warnings.filters)
        import pipeline.report.figures, pipeline.report.render, pipeline.report.style
        import pipeline.report.fig_nichols, pipeline.report.fig_signals, pipeline.report.html
        assert rc() == before, "rcParams changed"
        assert list(warnings.filters) == filters, "warnings filters changed"
        assert "matplotlib.pyplot" not in sys.modules, "pyplot imported"
        print(matplotlib.get_backend())
    """)
    env = dict(os.environ, MPLBACKEND="svg", PYTHONPATH=ROOT)
    r = subprocess.run([sys.executable, "-c", code], env=env, cwd=tmp_path, capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip().lower() == "svg"


# --------------------------------------------------------------------------- readable figures (issue 25)

def _drawn(fig: Figure) -> Figure:
    fig.canvas.draw()  # tick labels and legend positions exist once drawn
    return fig


def _segment_figures(res, seg) -> dict[str, Figure]:
    return {kind: _drawn(render.draw(kind, seg, res.settings)) for kind in figures.FIGURES}


@pytest.fixture(scope="module")
def drawn8(results8):
    """Every figure of F8_seg2 (its XUB curve leaves [-360, 0) deg), F8_seg4's Fig. 10 and Fig. 1, drawn."""
    segs = {s.segment.name: s for s in results8.segments}
    out = {f"F8_seg2_{k}": f for k, f in _segment_figures(results8, segs["F8_seg2"]).items()}
    out["F8_seg4_nichols_flight"] = _drawn(render.draw("nichols_flight", segs["F8_seg4"], results8.settings))
    out["envelope"] = _drawn(figures.fig_envelope(results8))
    return out


def _tick_labels(fig: Figure) -> set:
    """The tick labels of a figure (those outside the view are kept but not drawn)."""
    return {lab for ax in fig.axes for a in (ax.xaxis, ax.yaxis) for t in a.get_major_ticks() + a.get_minor_ticks()
            for lab in (t.label1, t.label2)}


def _kind(name: str) -> str:
    return "envelope" if name == "envelope" else name.split("_", 2)[2]


def test_legends_stand_outside_the_axes_and_inside_the_figure(drawn8):
    """The Nichols chart's legend used to cover the curves and a crossing marker: every legend is now beside
    the axes (no overlap with any axes of its figure) and whole on the figure."""
    n = 0
    for name, fig in drawn8.items():
        r = fig.canvas.get_renderer()
        for lg in [ax.get_legend() for ax in fig.axes if ax.get_legend() is not None] + list(fig.legends):
            box = lg.get_window_extent(r)
            for ax in fig.axes:
                if ax.get_visible():
                    assert not box.overlaps(ax.get_window_extent(r)), (name, "legend over the axes")
            assert box.x0 >= 0 and box.y0 >= 0 and box.x1 <= fig.bbox.x1 and box.y1 <= fig.bbox.y1, (name, box)
            n += 1
    assert n >= len(drawn8)


def test_methods_iii_and_iv_differ_in_colour_line_style_and_marker(drawn8):
    for name in ("F8_seg4_nichols_flight", "F8_seg2_nichols_replay"):
        ax = drawn8[name].axes[0]
        iii, iv = (next(ln for ln in ax.lines if ln.get_gid() == f"loop:{m}") for m in ("III", "IV"))
        assert iii.get_color() != iv.get_color()
        assert iii.get_linestyle() != iv.get_linestyle()
        assert iii.get_marker() != iv.get_marker() and "None" not in (iii.get_marker(), iv.get_marker())
        labels = [t.get_text() for t in ax.get_legend().get_texts()]
        assert "Method III" in labels and "Method IV" in labels


def test_interval_bars_drawn_above_every_marker(drawn8):
    for name in ("F8_seg4_nichols_flight", "F8_seg2_nichols_replay"):
        ax = drawn8[name].axes[0]
        bars = [ln for ln in ax.lines if ln.get_gid() == "interval"]
        marks = [ln for ln in ax.lines if ln.get_gid() != "interval" and ln.get_marker() not in (None, "None", "")]
        assert len(bars) >= 4 and marks
        assert min(b.get_zorder() for b in bars) > max(m.get_zorder() for m in marks), name


def _phase_lines(fig: Figure, kind: str):
    """(name, phase data) of each line drawn with a line style: x of the Nichols charts, y of Fig. 8's phase."""
    axes = fig.axes[2:] if kind == "freqresp" else fig.axes if kind in ("methods", "nichols_flight",
                                                                          "nichols_replay") else []
    for ax in axes:
        for ln in ax.lines:
            data = ln.get_ydata() if kind == "freqresp" else ln.get_xdata()
            if ln.get_linestyle() not in ("None", "none", "", " ") and len(data) > 2 and ln.get_gid() != "interval":
                yield ax, ln, np.asarray(data, dtype=float)


def test_phase_curves_are_one_piece(drawn8):
    """The XUB curve used to be cut where its phase wrapped at -360/0 deg: every line of phase is continuous
    (no NaN breaks, no step over 180 deg between neighbouring points) and the axis shows it whole."""
    n = 0
    for name, fig in drawn8.items():
        for ax, ln, p in _phase_lines(fig, _kind(name)):
            assert np.isfinite(p).all(), (name, ln.get_label())
            assert np.abs(np.diff(p)).max() <= 180.0, (name, ln.get_label())
            if _kind(name).startswith("nichols"):
                g = np.asarray(ln.get_ydata(), dtype=float)
                lo, hi = ax.get_xlim()
                inside = (g >= -30) & (g <= 25)
                assert (p[inside] >= lo).all() and (p[inside] <= hi).all(), (name, ln.get_label())
            n += 1
    assert n > 20
    xub = next(ln for ln in drawn8["F8_seg2_nichols_replay"].axes[0].lines if ln.get_label().startswith("XUB"))
    assert np.ptp(xub.get_xdata()) > 300.0  # the curve that used to be cut in two


def test_branch_makes_a_wrapped_curve_one_piece_around_the_critical_point():
    from pipeline.report.style import branch, on_branch

    p = np.linspace(100.0, -300.0, 81)  # wrapped into (-180, 180]: a jump of 360 deg
    wrapped = np.mod(p + 180.0, 360.0) - 180.0
    g = np.linspace(10.0, -20.0, 81)
    x = branch(wrapped, g)
    assert np.abs(np.diff(x)).max() < 10.0
    i = np.argmin(np.hypot((np.mod(x, 360.0) - 180.0) / 45.0, g / 6.0))
    assert -360.0 <= x[i] < 0.0 and np.isclose(np.mod(x[i] - p[i], 360.0), 0.0)
    assert on_branch(x[40] + 720.0, g[40], x, g) == pytest.approx(x[40])


def test_text_prints_at_7_pt_or_more(drawn8):
    """Every text of every figure (titles, labels, ticks, legends, frequency marks, notes) is at least 7 pt
    once the figure is scaled to its width in the PDF (the widths of templates/report.css), and inside it."""
    from pipeline.report.style import MIN_PRINT_PT, PRINT_MM, PRINTED_AS

    off = []
    for name, fig in drawn8.items():
        scale = PRINT_MM[PRINTED_AS[_kind(name)]] / (fig.get_figwidth() * 25.4)
        r, ticks = fig.canvas.get_renderer(), _tick_labels(fig)
        for t in fig.findobj(Text):
            if t.get_visible() and t.get_text().strip():
                assert t.get_fontsize() * scale >= MIN_PRINT_PT - 1e-9, (name, t.get_text(), t.get_fontsize() * scale)
                if t in ticks:
                    continue
                box = t.get_window_extent(r)  # and whole on the figure (larger text must not run off it)
                if not (box.x0 >= -1 and box.y0 >= -1 and box.x1 <= fig.bbox.x1 + 1 and box.y1 <= fig.bbox.y1 + 1):
                    off.append((name, t.get_text()))
    assert not off, off


def test_print_widths_are_those_of_the_stylesheet():
    """PRINT_MM restates templates/report.css: the page, its margins and each figure class's printed width.
    When the stylesheet changes a width, this fails: update PRINT_MM (and the text sizes follow)."""
    import re

    from pipeline.report.style import PRINT_MM

    css = re.sub(r"\s+", " ", open(os.path.join(ROOT, "templates", "report.css"), encoding="utf-8").read())
    assert "@page { size: A4; margin: 16mm 12mm 15mm 12mm;" in css
    text_mm = 210.0 - 12.0 - 12.0
    for cls, sel in (("wide", r"figure\.wide \{ max-width: none; width: ([\d.]+)%;"),
                     ("wide short", r"figure\.wide\.short \{ width: ([\d.]+)%; \}")):
        m = re.search(sel, css)
        assert m, sel
        assert PRINT_MM[cls] == pytest.approx(float(m.group(1)) / 100.0 * text_mm), cls
    for rule in (".pair.nichols figure.nichols img { width: 92mm; }", "figure.envelope { width: 105mm; }",
                 "figure.campaign-envelope { width: 150mm;", "figure.campaign-margins { width: 160mm;"):
        assert rule in css, rule
    assert (PRINT_MM["nichols"], PRINT_MM["envelope"]) == (92.0, 105.0)
    assert (PRINT_MM["campaign-envelope"], PRINT_MM["campaign-margins"]) == (150.0, 160.0)
