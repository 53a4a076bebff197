"""Fixtures of the report tests: flight 8 of the session's synthetic campaign, run once without its report
(``run8``, tests/conftest.py; the cases built from it are in ``report_cases.py``), and its whole report with
the PDF, rendered once per test run for every test that reads a PDF of it (``pdf8``); two of its segments
rendered whole and joined from parts, twice (``pdf2``); for the page-fit tests, flight 8 with long statuses under
a requirement nothing meets (``fit8``) and a 12-segment flight simulated and reported the same way (``fit12``)."""
import os
from pathlib import Path

import pytest

from pipeline.report import pdf
from pipeline.report.html import render_html, write_report
from pipeline.report.render import render_all
from pipeline.results.io import read_results
from report_cases import small, strict_long, tightened
from run_once import once

ROOT = Path(__file__).resolve().parents[2]
ADIR = ROOT / "configs" / "aircraft"


@pytest.fixture(scope="session")
def results8(run8):
    """Flight 8's results as run_flight hands them to the report."""
    return run8.results


@pytest.fixture(scope="session")
def results8_json(run8):
    """The same results read back from results.json."""
    return read_results(run8.out_dir / "results.json")


@pytest.fixture(scope="session")
def aircraft8():
    from pipeline.io.aircraft_file import load_aircraft

    return load_aircraft("lca-like", ADIR)


@pytest.fixture(scope="session")
def pdf8(results8, aircraft8, tmp_path_factory):
    """Flight 8's whole report with its PDF, as every PDF test reads it: under a requirement one segment misses
    (``report_cases.tightened``: page 1 must name it and why), written by ``write_report`` into a directory
    named relative to the current one (as an evidence pack writes it).  One render per test run, shared by the
    xdist workers (a render of flight 8 costs ~15 s of CPU).  A dict: ``dir`` (the report's directory),
    ``paths`` and ``timings`` (what ``write_report`` returned and measured), ``res``, ``worst``, ``why``
    (from ``tightened``)."""
    def build(d: Path) -> dict:
        res, worst, why = tightened(results8)
        timings, cwd = {}, os.getcwd()
        os.chdir(d)
        try:
            paths = write_report(res, Path("report"), aircraft=aircraft8, timings=timings)
        finally:
            os.chdir(cwd)
        return {"dir": d / "report", "paths": [d / p for p in paths], "timings": timings, "res": res,
                "worst": worst, "why": why}

    return once(tmp_path_factory, "pdf8", build)


@pytest.fixture(scope="session")
def pdf2(results8, aircraft8, tmp_path_factory):
    """The first two segments of flight 8 (figures at 50 dpi) as PDFs, once per test run for the workers:
    ``whole.pdf`` (one document) and ``joined_a.pdf``, ``joined_b.pdf`` (two renders laid out in parts of one
    segment each and joined, :func:`pipeline.report.pdf.write_pdf`), from the same HTML and figure files.
    A dict: ``dir``, ``res`` (the results drawn)."""
    def build(d: Path) -> dict:
        res = small(results8, 2, figure_dpi=50)
        figs = render_all(res, d / "figures")
        html = render_html(res, aircraft=aircraft8, figures={k: str(p.relative_to(d)) for k, (p, _) in figs.items()})
        pdf.write_pdf(html, d / "whole.pdf", base_url=str(d))
        for k in ("a", "b"):
            pdf.write_pdf(html, d / f"joined_{k}.pdf", base_url=str(d), per_part=1)
        return {"dir": d, "res": res}

    return once(tmp_path_factory, "pdf2", build)


@pytest.fixture(scope="session")
def fit8(results8, aircraft8, pdf8, tmp_path_factory):
    """Flight 8 under :func:`report_cases.strict_long` (every reason and status long) as HTML and PDF, drawn with
    ``pdf8``'s figure files (the figures do not show the statuses): one WeasyPrint layout, no figure drawn.  A dict:
    ``pdf`` (its path), ``html`` (the HTML the PDF was made of), ``res``."""
    def build(d: Path) -> dict:
        res = strict_long(results8)
        figs = {p.stem: str(p.relative_to(pdf8["dir"])) for p in (pdf8["dir"] / "figures").glob("*.png")}
        html = render_html(res, aircraft=aircraft8, figures=figs)
        pdf.write_pdf(html, d / "report.pdf", base_url=str(pdf8["dir"]))
        return {"pdf": d / "report.pdf", "html": html, "res": res}

    return once(tmp_path_factory, "fit8", build)


@pytest.fixture(scope="session")
def fit12(aircraft8, tmp_path_factory):
    """A 12-segment flight (flight 12: the default campaign's twelve test points flown one after the other,
    simulated), run, and its report written under :func:`report_cases.strict_long` with figures at 50 dpi (the
    page layout does not depend on their resolution).  ~5 s of simulation and estimation, ~40 s of report.  A dict:
    ``dir`` (the report's), ``pdf``, ``html`` (the HTML the PDF was made of, figures by file), ``res``."""
    from pipeline.run import run_flight
    from pipeline.sim.campaign import load_campaign, write_campaign

    def build(d: Path) -> dict:
        camp = load_campaign(ROOT / "configs" / "campaign" / "default.toml")
        camp = {**camp, "segment": [{**s, "flight": 12} for s in camp["segment"]]}
        write_campaign(d / "data", seed=0, campaign=camp, aircraft_dir=ADIR)
        run = run_flight(12, data_dir=d / "data", out_dir=d / "run", aircraft_dir=ADIR, report=False)
        res = strict_long(small(run.results, len(run.results.segments), figure_dpi=50))
        write_report(res, d / "report", aircraft=aircraft8)
        figs = {p.stem: str(p.relative_to(d / "report")) for p in (d / "report" / "figures").glob("*.png")}
        return {"dir": d / "report", "pdf": d / "report" / "report.pdf", "res": res,
                "html": render_html(res, aircraft=aircraft8, figures=figs)}

    return once(tmp_path_factory, "fit12", build)
