"""The visible text of an HTML page, for the report tests (no tags, nothing of <style> or <script>)."""
import html.parser


class _Text(html.parser.HTMLParser):
    def __init__(self):
        super().__init__()
        self.parts, self._skip = [], 0

    def handle_starttag(self, tag, attrs):
        self._skip += tag in ("style", "script")

    def handle_endtag(self, tag):
        self._skip -= tag in ("style", "script")

    def handle_data(self, data):
        if not self._skip:
            self.parts.append(data)


def visible_parts(h: str) -> list[str]:
    """The page's text nodes outside <style> and <script>, in order."""
    p = _Text()
    p.feed(h)
    return p.parts
