"""margins plan's HTML test cards (pipeline/report/plan.py): the CSV's numbers, every card, escaped inputs."""
import csv
import io
from pathlib import Path

from pipeline.io.aircraft_file import load_aircraft
from pipeline.plan.card import Plan, plan_card
from pipeline.plan.noise import default_noise
from pipeline.plan.points import TestPoint
from pipeline.plan.table import plan_csv
from pipeline.report.plan import render_plan
from pipeline.settings import Settings

ROOT = Path(__file__).resolve().parents[2]


def _plan(name="points.csv") -> Plan:
    s = Settings()
    s = s.model_copy(update={"plan": s.plan.model_copy(update={"pulse_step_s": 0.5})})
    ac = load_aircraft("lca-like", ROOT / "configs" / "aircraft")
    cards = []
    for p in (TestPoint(2, 0.58, 14000.0, False), TestPoint(3, 0.9, 45000.0, False, 1.0, 0.5)):
        nz = default_noise(ac, mach=p.mach, alt_ft=p.alt_ft, gear_down=p.gear_down)
        cards.append(plan_card(ac, p, nz, s, dnz_max_g=1.5, dnz_source="the settings' [plan] dnz_max_g"))
    return Plan(tuple(cards), "lca-like.toml", name, "the packaged settings", None, s)


def test_the_cards_print_the_csvs_numbers_and_every_note():
    plan = _plan()
    html = render_plan(plan)
    rows = list(csv.DictReader(io.StringIO(plan_csv(plan.cards).decode())))
    for r in rows:
        assert f"<td>{r['pulse_width_s']}</td><td>{r['amplitude']}</td>" in html
        for k in ("gm_db_half", "gm_lower_db_half", "pm_deg_half"):
            assert f"<td>{r[k]}</td>" in html
        for k in ("gm_db", "gm_lower_db", "pm_deg"):
            assert f"<td>{r[k]}</td>" in html
    assert html.count('<section class="segment card"') == 2
    assert "outside the design table" in html and "outside the declared flight envelope" in html
    assert "given in the points file" in html and "The pulse widths tried" in html
    assert "the simulator&#39;s sensor noise" in html  # the noise model's words, escaped as text


def test_inputs_are_escaped():
    html = render_plan(_plan('<script>alert("x")</script>.csv'))
    assert "<script>alert" not in html and "&lt;script&gt;alert" in html
