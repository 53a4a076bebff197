"""What a rendered PDF holds, read without decoding it: the report tests' PDF helpers.

pypdf's ``page.images`` decodes every image to name it (a pure-Python PNG un-predictor, about
0.25 s per figure of this report: three minutes for flight 8's PDF); the tests only need to know
which image objects the pages draw, which the resource dictionaries say.
"""


def image_ids(reader) -> set:
    """The distinct image XObjects drawn by the pages of the PDF ``reader`` (pypdf ``PdfReader``), by object
    number (pages and forms may share one resource dictionary, or one image)."""
    seen: set = set()

    def walk(resources) -> None:
        xobjects = resources.get_object().get("/XObject") if resources is not None else None
        for ref in (xobjects.get_object().values() if xobjects is not None else ()):
            obj = ref.get_object()
            if obj.get("/Subtype") == "/Image":
                seen.add(getattr(ref, "idnum", id(obj)))
            elif obj.get("/Subtype") == "/Form":
                walk(obj.get("/Resources"))

    for page in reader.pages:
        walk(page.get("/Resources"))
    return seen
