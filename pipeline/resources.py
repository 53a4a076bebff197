"""Package data: templates, the default settings, the default campaign, the example aircraft.

They live at the top of the repository (``templates/``, ``configs/``) and are
installed inside the package as ``pipeline.templates`` and ``pipeline.configs``
(``pyproject.toml``'s ``package-dir``), so an installed package finds them with
:mod:`importlib.resources` wherever it runs.  Nothing here reads the current
directory: a configuration file is used only when the user names it, and these
packaged copies otherwise.
"""
from __future__ import annotations

from importlib.resources import files
from pathlib import Path


def _path(package: str, *parts: str) -> Path:
    # installed as a directory (wheel or editable), never zipped: the resource is a real path
    return Path(str(files(package).joinpath(*parts)))


def package_dir() -> Path:
    """The directory of the ``pipeline`` package that runs (installed or checked out), symlinks resolved."""
    return Path(__file__).resolve().parent


def templates_dir() -> Path:
    """The report templates and print stylesheet."""
    return _path("pipeline.templates")


def configs_dir() -> Path:
    """The packaged ``configs/``."""
    return _path("pipeline.configs")


def default_settings_path() -> Path:
    """The packaged run settings (``configs/methods.toml``: the paper's values)."""
    return configs_dir() / "methods.toml"


def default_aircraft_dir() -> Path:
    """The packaged aircraft definitions (``configs/aircraft/``)."""
    return configs_dir() / "aircraft"


def default_campaign_path() -> Path:
    """The packaged default synthetic campaign (``configs/campaign/default.toml``: the paper's Table 1)."""
    return configs_dir() / "campaign" / "default.toml"


def results_schema_path() -> Path:
    """The JSON Schema of ``results.json``, shipped with the package."""
    return _path("pipeline.results", "results.schema.json")


__all__ = ["package_dir", "templates_dir", "configs_dir", "default_settings_path", "default_aircraft_dir", "default_campaign_path",
           "results_schema_path"]
