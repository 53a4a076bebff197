"""Build step: record the git commit the package is built from (``pipeline/_commit.txt``).

An installed package has no ``.git`` to ask, so the commit is written into the wheel
at build time; :func:`pipeline.version.git_commit` reads it.  Outside a git checkout (e.g. a
source archive) nothing is recorded and the software reports ``unknown``.
"""
from __future__ import annotations

import subprocess
from pathlib import Path

from setuptools.command.build_py import build_py as _build_py


def _commit(root: Path) -> str | None:
    try:
        r = subprocess.run(["git", "rev-parse", "--short=12", "HEAD"], cwd=root, capture_output=True, text=True,
                           timeout=10, check=False)
    except (OSError, subprocess.SubprocessError):
        return None
    dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=root, capture_output=True,
                           text=True, timeout=10, check=False).stdout.strip()
    return (r.stdout.strip() + ("-dirty" if dirty else "")) if r.returncode == 0 and r.stdout.strip() else None


class build_py(_build_py):  # noqa: N801 - setuptools' command name
    def run(self):
        super().run()
        commit = _commit(Path(__file__).resolve().parents[1])
        if commit and not self.editable_mode:
            out = Path(self.build_lib) / "pipeline" / "_commit.txt"
            out.parent.mkdir(parents=True, exist_ok=True)
            out.write_text(commit + "\n", encoding="utf-8")
