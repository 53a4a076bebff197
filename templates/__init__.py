"""Package data: the report templates and print stylesheet (installed as ``pipeline.templates``)."""
