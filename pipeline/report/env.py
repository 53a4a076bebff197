"""The Jinja2 environment and the stylesheets of every page the product renders: the flight report, the campaign
overview, the test cards and the live page.

One environment (packaged templates, autoescape, strict undefined, whitespace trimmed) with the two number
filters: ``num`` (:func:`pipeline.results.fmt.number`, a margins.csv column as margins.csv prints it) and
``fixed`` (:func:`pipeline.results.fmt.fixed`, a derived number with a given number of decimals).  Importing it
imports no figures.
"""
from __future__ import annotations

import functools

from jinja2 import Environment, FileSystemLoader, StrictUndefined, select_autoescape

from ..resources import templates_dir
from ..results import fmt


@functools.lru_cache(maxsize=1)
def template_env() -> Environment:
    """The pages' Jinja2 environment (module docstring)."""
    env = Environment(loader=FileSystemLoader(str(templates_dir())), autoescape=select_autoescape(["html", "j2"]),
                      undefined=StrictUndefined, trim_blocks=True, lstrip_blocks=True)
    env.filters["num"] = fmt.number
    env.filters["fixed"] = fmt.fixed
    return env


def stylesheet(name: str = "report.css") -> str:
    """A packaged stylesheet: ``report.css`` (screen and print) or ``screen.css`` (screen only)."""
    return (templates_dir() / name).read_text(encoding="utf-8")


__all__ = ["template_env", "stylesheet"]
