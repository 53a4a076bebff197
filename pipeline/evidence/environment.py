"""What ran: the software (version, commit, every installed file), its dependencies, the platform.

* :func:`source_files` -- every file of the installed ``pipeline`` package, its templates and
  packaged configs (the files :func:`pipeline.stamp.software_hash` hashes), each under
  the name it has in an installed wheel: ``pipeline/...``, ``pipeline/templates/...``,
  ``pipeline/configs/...``.
* :func:`lock_lines` -- ``name==version`` of every runtime dependency of ``stability-margins``,
  the closure over the installed distributions' requirements (extras and optional packages not
  installed left out): ``pip install -r requirements.lock`` rebuilds the environment.
* :func:`platform_info` -- the platform facts that can change the last bit of a float: the Python
  implementation and version, the operating system, the machine, the C library.  (The BLAS is
  part of the NumPy / SciPy wheels, hence of the locked versions.)
"""
from __future__ import annotations

import json
import platform
import re
import sys
from importlib import metadata
from pathlib import Path

from ..version import __version__, git_commit

DISTRIBUTION = "stability-margins"

_NAME = re.compile(r"^\s*([A-Za-z0-9][A-Za-z0-9._-]*)")


def _tree(root: Path) -> list[Path]:
    return sorted(p for p in Path(root).rglob("*") if p.is_file() and "__pycache__" not in p.parts
                  and p.suffix not in (".pyc", ".pyo") and not p.name.endswith(".tmp"))


def source_files() -> dict[str, Path]:
    """``{name in the pack under source/: installed file}`` of the software that runs, sorted."""
    from ..resources import configs_dir, package_dir, templates_dir

    pkg = package_dir()
    out: dict[str, Path] = {}
    for root, prefix in ((pkg, "pipeline"), (templates_dir().resolve(), "pipeline/templates"),
                         (configs_dir().resolve(), "pipeline/configs")):
        for p in _tree(root):
            out.setdefault(f"{prefix}/{p.relative_to(root).as_posix()}", p)
    return dict(sorted(out.items()))


def _norm(name: str) -> str:
    return re.sub(r"[-_.]+", "-", name).lower()


def _requirements(dist: metadata.Distribution) -> list[str]:
    """Names of the requirements of ``dist`` that apply here (no extra; marker true when it can be told)."""
    names = []
    for req in dist.requires or []:
        spec, _, marker = req.partition(";")
        if "extra" in marker:
            continue
        if marker.strip():
            try:
                from packaging.markers import Marker

                if not Marker(marker.strip()).evaluate():
                    continue
            except Exception:  # noqa: BLE001 - packaging missing or an odd marker: kept if installed
                pass
        m = _NAME.match(spec)
        if m:
            names.append(m.group(1))
    return names


def _checkout_requirements() -> list[str]:
    """The ``[project] dependencies`` of the checkout the package runs from (an editable install's
    metadata lags behind its ``pyproject.toml`` until it is reinstalled); none for an installed wheel."""
    import tomllib

    from ..resources import package_dir

    p = package_dir().parent / "pyproject.toml"
    try:
        proj = tomllib.loads(p.read_text(encoding="utf-8")).get("project", {})
    except (OSError, ValueError):
        return []
    if proj.get("name") != DISTRIBUTION:
        return []
    return [m.group(1) for r in proj.get("dependencies", []) if (m := _NAME.match(r.partition(";")[0]))]


def dependency_versions(root: str = DISTRIBUTION) -> dict[str, str]:
    """``{normalised name: version}`` of the installed runtime dependency closure of ``root`` (itself excluded)."""
    seen: dict[str, str] = {}
    todo = [root] + (_checkout_requirements() if root == DISTRIBUTION else [])
    while todo:
        name = todo.pop()
        try:
            dist = metadata.distribution(name)
        except metadata.PackageNotFoundError:
            continue  # an optional dependency not installed
        key = _norm(dist.metadata["Name"] or name)
        if key in seen:
            continue
        seen[key] = dist.version
        todo.extend(_requirements(dist))
    seen.pop(_norm(root), None)
    return dict(sorted(seen.items()))


def installed_versions(names) -> dict[str, str | None]:
    """``{name: installed version, or None}`` of the distributions ``names`` (a lock's)."""
    out: dict[str, str | None] = {}
    for n in names:
        try:
            out[n] = metadata.version(n)
        except metadata.PackageNotFoundError:
            out[n] = None
    return out


def lock_text(versions: dict[str, str] | None = None) -> str:
    """The lock file: a pip requirements file pinning every runtime dependency."""
    versions = dependency_versions() if versions is None else versions
    head = [f"# Runtime dependencies of {DISTRIBUTION} {__version__}, exactly as installed when the pack was made.",
            "# pip install -r requirements.lock   (then run the packed source: PYTHONPATH=source python -m pipeline)"]
    return "\n".join(head + [f"{n}=={v}" for n, v in versions.items()]) + "\n"


def parse_lock(text: str) -> dict[str, str]:
    """``{normalised name: version}`` of a lock file written by :func:`lock_text`."""
    out = {}
    for line in text.splitlines():
        line = line.split("#", 1)[0].strip()
        if "==" in line:
            n, _, v = line.partition("==")
            out[_norm(n.strip())] = v.strip()
    return out


def platform_info() -> dict[str, str]:
    """The platform facts compared by ``margins verify`` (and, for the record only, ``platform``)."""
    libc = " ".join(x for x in platform.libc_ver() if x)
    return {"python_implementation": platform.python_implementation(), "python_version": platform.python_version(),
            "system": platform.system(), "machine": platform.machine(), "libc": libc or "unknown",
            "byteorder": sys.byteorder}


#: keys of :func:`platform_info` that must match for a bit-for-bit comparison
PLATFORM_KEYS = ("python_implementation", "python_version", "system", "machine", "libc", "byteorder")


def software_info() -> dict[str, str]:
    """The software: name, version, git commit (``unknown`` when not recorded)."""
    return {"software": DISTRIBUTION, "version": __version__, "commit": git_commit()}


def json_bytes(obj) -> bytes:
    """Canonical JSON of the pack's own files: sorted keys, one-space indent, a final newline."""
    return (json.dumps(obj, indent=1, sort_keys=True, ensure_ascii=False) + "\n").encode("utf-8")


__all__ = ["source_files", "dependency_versions", "installed_versions", "lock_text", "parse_lock", "platform_info",
           "PLATFORM_KEYS", "software_info", "json_bytes", "DISTRIBUTION"]
