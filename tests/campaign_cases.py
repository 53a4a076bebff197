"""campaign.json for a hand-written campaign.csv: what the campaign runner stores and build_overview reads."""
import csv

from pipeline.estimate.clearance.verdict import campaign_verdict, flight_verdict, point_verdict
from pipeline.results.campaign import CAMPAIGN_JSON, campaign_json


def store_verdict(out, states):
    """``OUT/campaign.json``: each flight's verdict over its test points (the rows' headline verdicts, by the one
    rule), the failed flights without, the campaign's over them; flights from ``states`` and the table's rows."""
    path = out / "campaign.csv"
    rows = list(csv.DictReader(open(path, encoding="utf-8"))) if path.is_file() else []
    rows = [r for r in rows if r["flight"].isdigit()]  # not the fused rows
    failed = {s.flight for s in states if s.status == "failed"}
    flights = sorted({s.flight for s in states} | {int(r["flight"]) for r in rows})
    points = {}
    for r in rows:
        points.setdefault(int(r["flight"]), {}).setdefault(r["segment"], []).append(
            (r["source"], r["method"], r["verdict"], r["verdict_reason"]))
    agg = campaign_verdict({n: None if n in failed else flight_verdict(
        (seg, point_verdict(e)[0]) for seg, e in points.get(n, {}).items()) for n in flights})
    (out / CAMPAIGN_JSON).write_bytes(campaign_json(agg, software="test"))
    return agg
