"""Installed, not only checked out: the wheel (not an editable install) simulates and renders a full
report, and plans a test point (``margins plan``), from an empty directory, with the checkout off ``sys.path``
and nothing read from the current directory."""
import os
import subprocess
import sys
import sysconfig
import venv
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _run(cmd, cwd, env):
    r = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, f"{cmd}\nstdout:\n{r.stdout}\nstderr:\n{r.stderr}"
    return r


@pytest.mark.slow
def test_wheel_runs_simulate_and_run_in_an_empty_directory(tmp_path):
    wheels = tmp_path / "wheels"
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "MARGINS_DEBUG")}
    _run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "--quiet", "-w", str(wheels),
          str(ROOT)], cwd=tmp_path, env=env)
    (wheel,) = wheels.glob("stability_margins-*.whl")
    # a fresh environment that sees the installed dependencies (not the checkout, not the editable install)
    v = tmp_path / "venv"
    venv.EnvBuilder(with_pip=False).create(v)
    vpy = v / "bin" / "python"
    site = Path(_run([str(vpy), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                     cwd=tmp_path, env=env).stdout.strip())
    (site / "deps.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")  # a path entry: its .pth files unread
    _run([sys.executable, "-m", "pip", "--python", str(vpy), "install", "--no-deps", "--quiet", str(wheel)],
         cwd=tmp_path, env=env)
    empty = tmp_path / "empty"
    empty.mkdir()
    where = _run([str(vpy), "-c", "import pipeline, sys; print(pipeline.__file__); print(sys.path)"],
                 cwd=empty, env=env).stdout
    assert str(v) in where.splitlines()[0] and str(ROOT / "pipeline") not in where
    margins = str(v / "bin" / "margins")
    _run([margins, "simulate", "--out", "d"], cwd=empty, env=env)
    assert (empty / "d" / "flight_008.parquet").is_file()
    # flight 10 (one test point): the whole report, PDF included, at a fifth of flight 8's cost
    r = _run([margins, "run", "--flight", "10", "--data", "d"], cwd=empty, env=env)
    # it says which settings, aircraft and override files it used: the packaged ones, no overrides
    assert f"settings: {site}" in r.stderr and "segment overrides: none" in r.stderr
    assert "aircraft file: " + str(site) in r.stderr
    out = empty / "reports" / "flight_010"
    for f in ("margins.csv", "results.json", "report.html", "report.pdf"):
        assert (out / f).is_file() and (out / f).stat().st_size > 0, f
    assert (out / "report.pdf").read_bytes().startswith(b"%PDF")
    assert len(list((out / "figures").glob("*.png"))) == 1 + 1 * 6  # envelope + six per segment
    html = (out / "report.html").read_text()
    assert "F10_seg1" in html and "Nichols" in html
    # margins plan from the installed package: the packaged aircraft, templates and settings (issue 27)
    (empty / "points.csv").write_text("mach,alt_ft,gear_down\n0.385,2000,true\n")
    r = _run([margins, "plan", "--aircraft", "lca-like", "--points", "points.csv", "--out", "plan"], cwd=empty,
             env=env)
    assert "test point 1 (row 2)" in r.stdout and r.stdout.rstrip().endswith("plan/plan.pdf")
    for f in ("plan.csv", "plan.html", "plan.pdf"):
        assert (empty / "plan" / f).stat().st_size > 0, f
    (empty / "points.csv").unlink()
    assert sorted(p.name for p in empty.iterdir()) == ["d", "plan", "reports"]  # nothing else written or needed
