"""Segments of flight 8 changed into the cases the report must survive (no Method III, bad data,
no replay, a requirement one segment misses), built with the results model's own records."""
from pipeline.estimate.status import Issue, Status, status_text
from pipeline.estimate.clearance.verdict import HEADLINE_METHOD
from pipeline.results import fmt
from pipeline.results.build import failed_estimate, with_flight_verdict, with_verdicts
from pipeline.results.schema import FreqResponse, MarginSet, SegmentResult

#: the reason of a Method III that could not run (a realistic status detail)
REASON = "too few excited bins (q: 2, Nz: 1; need 4) above the -35/-20 dB cut-offs"
#: the reason of a segment that could not be analysed
BAD = "NaN run in q_dps from 350.000 s to 351.000 s"


def without_method_iii(seg: SegmentResult, why: str = REASON) -> SegmentResult:
    """The segment with a Method III that could not give margins (no fit, no curve, the reason)."""
    issue = Issue(Status.TOO_SHORT, why)
    none = MarginSet(gm_db=None, wpc_hz=None, gm_lower_db=None, wpc_lower_hz=None, pm_deg=None, wgc_hz=None)
    ests = []
    for e in seg.estimates:
        if e.method == "III":
            n = len(e.beta.f_hz)
            beta = FreqResponse(f_hz=e.beta.f_hz, gain_db=[None] * n, phase_deg=[None] * n)
            e = e.model_copy(update={"status": status_text([issue]), "issues": [issue], "usable": False,
                                     "margins": none, "fit": None, "beta": beta})
        ests.append(e)
    sources = [s.model_copy(update={"spectra": s.spectra.model_copy(update={"H_q_fit": None, "H_nz_fit": None})})
               for s in seg.sources]
    return seg.model_copy(update={"estimates": ests, "sources": sources})


def bad_data(seg: SegmentResult, why: str = BAD) -> SegmentResult:
    """The segment as the run keeps one that could not be analysed (bad data)."""
    issue = Issue(Status.BAD_DATA, why)
    ests = [failed_estimate(s, m, issue) for s in ("flight", "replay") for m in ("I", "II", "III")]
    return seg.model_copy(update={"failed": why, "quality": None, "sources": [], "estimates": ests})


def without_replay(seg: SegmentResult) -> SegmentResult:
    """The segment of a run with the replay off."""
    return seg.model_copy(update={"sources": [s for s in seg.sources if s.source != "replay"],
                                  "estimates": [e for e in seg.estimates if e.source != "replay"]})


def with_segments(results, segments):
    """``results`` with ``segments`` instead, and the flight's verdict made anew over them."""
    return with_flight_verdict(results.model_copy(update={"segments": list(segments)}))


def tightened(results):
    """``results`` under a requirement that the segment of the smallest phase margin misses by 0.01° beyond the
    upper end of its confidence interval (so: not cleared, not inconclusive): its verdict re-made
    (pipeline.results.build.with_verdicts), the settings recording the requirement."""
    heads = {s.segment.name: s.estimate("flight", HEADLINE_METHOD).margins for s in results.segments}
    worst = min(heads, key=lambda k: heads[k].pm_deg)
    m = heads[worst]
    req = results.settings.requirement.model_copy(update={"pm_deg_min": round(m.interval.pm_deg_hi + 0.01, 2)})
    settings = results.settings.model_copy(update={"requirement": req})
    res = with_flight_verdict(results.model_copy(update={
        "settings": settings, "segments": [with_verdicts(s, req) for s in results.segments]}))
    why = (f"phase margin {fmt.number(m.pm_deg, 'pm_deg')}°, "
           f"the requirement is ≥ {fmt.number(req.pm_deg_min, 'pm_deg')}°")
    return res, worst, why


def small(results, n: int = 2, **report):
    """The first ``n`` segments of ``results``, the ``[report]`` settings changed by ``report`` (e.g. low-resolution
    figures, ``figure_dpi=50``, for the reproducibility renders)."""
    s = results.settings
    res = with_segments(results, results.segments[:n])
    return res.model_copy(update={"settings": s.model_copy(update={"report": s.report.model_copy(update=report)})})


#: a status detail as long as the real ones get (notes, a path without a space to break at), appended to every
#: Method III and IV status by :func:`strict_long`
LONG_STATUS = ("window cut: the log's start cut the analysis window short by 2.125 s, the settling before the input; "
               "unmodelled: residual not white in Nz (Q = 58 on 12 dof, p = 5e-08), the model does not hold all "
               "of the data; read from data/flight-test/campaign_2026_12/flight_008_rerun_after_the_actuator_change"
               ".parquet")


def strict_long(results):
    """``results`` as the page-fit tests render them: every Method III and IV status lengthened by
    :data:`LONG_STATUS` and a requirement no test point meets (each verdict ``not cleared``, its reason one clause
    per margin missed), the verdicts re-made under it."""
    req = results.settings.requirement.model_copy(update={"gm_db_min": 40.0, "gm_lower_db_max": -30.0,
                                                          "pm_deg_min": 85.0})
    settings = results.settings.model_copy(update={"requirement": req})
    segs = []
    for s in results.segments:
        ests = [e.model_copy(update={"status": f"{e.status}; {LONG_STATUS}"}) if e.method in ("III", "IV") else e
                for e in s.estimates]
        segs.append(with_verdicts(s.model_copy(update={"estimates": ests}), req))
    return results.model_copy(update={"settings": settings, "segments": segs})
