"""Fixtures of the report tests: flight 8 of the session's synthetic campaign, run once without its report
(``run8``, tests/conftest.py; the cases built from it are in ``report_cases.py``), and its whole report with
the PDF, rendered once per test run for every test that reads a PDF of it (``pdf8``); two of its segments
rendered whole and joined from parts, twice (``pdf2``)."""
import os
from pathlib import Path

import pytest

from pipeline.report import pdf
from pipeline.report.html import render_html, write_report
from pipeline.report.render import render_all
from pipeline.results.io import read_results
from report_cases import small, tightened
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
