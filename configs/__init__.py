"""Package data: the default settings, campaign and example aircraft (installed as ``pipeline.configs``)."""
