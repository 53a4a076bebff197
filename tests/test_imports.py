"""Light imports: the settings, the command line and a campaign's planning import no numerics.

A no-change rerun of ``margins campaign`` (plan, hash every input, print "up to date") must cost
a small fraction of a full run, and its time would otherwise be imports (scipy, pandas, pyarrow
... about 2 s).  The settings tables therefore live in light modules
(:mod:`pipeline.estimate.config`, :mod:`pipeline.io.plausibility_config`), re-exported by the
numerical modules; each check runs in a fresh interpreter, since this one has imported everything.
"""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

#: imported only by the stages that compute, plot or write reports / parquet
HEAVY = ("numpy", "scipy", "pandas", "pyarrow", "matplotlib", "weasyprint", "jinja2", "control")

LIGHT = ("pipeline.settings", "pipeline.cli", "pipeline.batch.campaign", "pipeline.batch.records",
         "pipeline.estimate.config", "pipeline.io.plausibility_config")


def test_light_modules_import_no_numerics():
    # one fresh interpreter: after each import, the heavy packages it brought in (none expected)
    code = ("import importlib, json, sys\n"
            f"heavy, out = set({list(HEAVY)!r}), {{}}\n"
            f"for m in {list(LIGHT)!r}:\n"
            "    importlib.import_module(m)\n"
            "    out[m] = sorted({k.split('.')[0] for k in sys.modules} & heavy)\n"
            "print(json.dumps(out))\n")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60, cwd=ROOT)
    assert res.returncode == 0, res.stderr
    pulled = json.loads(res.stdout.strip().splitlines()[-1])
    assert pulled == {m: [] for m in LIGHT}, f"heavy packages imported (cumulative, in this order): {pulled}"


def test_settings_tables_still_importable_from_their_modules():
    # the classes are re-exported where they were defined before (one class, not a copy)
    from pipeline.estimate import config
    from pipeline.estimate.margins import classical as margins
    from pipeline.estimate.methods import paper as methods
    from pipeline.estimate.quality import grade as quality
    from pipeline.estimate.segments import label as segments
    from pipeline.estimate.spectra import transform as spectra
    from pipeline.estimate.clearance import verdict
    from pipeline.io import plausibility, plausibility_config

    assert methods.MethodConfig is config.MethodConfig
    assert quality.QualityConfig is config.QualityConfig
    assert segments.SegmentConfig is config.SegmentConfig
    assert verdict.RequirementConfig is config.RequirementConfig
    assert spectra.SpectrumConfig is config.SpectrumConfig
    assert margins.ExclusionZone is config.ExclusionZone
    assert plausibility.PlausibilityConfig is plausibility_config.PlausibilityConfig


def test_the_command_lines_help_imports_no_numerics():
    """``margins --help`` and a subcommand's help build the whole parser: no numerics for that either."""
    code = ("import json, sys\nfrom pipeline.cli import parser\np = parser()\n"
            "for argv in (['--help'], ['aircraft', 'from-jsbsim', '--help'], ['simulate', '--help']):\n"
            "    try:\n        p.parse_args(argv)\n    except SystemExit:\n        pass\n"
            f"print(json.dumps(sorted({{k.split('.')[0] for k in sys.modules}} & set({list(HEAVY)!r}))))\n")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60, cwd=ROOT)
    assert res.returncode == 0, res.stderr
    assert json.loads(res.stdout.strip().splitlines()[-1]) == []
