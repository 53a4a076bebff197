"""Stability margins of fly-by-wire aircraft from piloted 3-2-1-1 inputs."""

__version__ = "0.1.0"
