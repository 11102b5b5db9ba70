"""Text from files and people, made safe to show in the panels' markdown and HTML.

viser renders `add_markdown` and `add_html` content as HTML, script included, without
sanitising it. Every piece of text that did not come from the app's own code (player names, ids,
maze names, paths, error messages that quote a file) goes through `escape_markdown` before it
is put into such content, so it shows literally. Plain-text widgets (notifications, dropdown
options, checkbox and button labels, 3D labels) are rendered by React as text: they take the
text as it is.
"""

from __future__ import annotations

import html
import re

# Every ASCII punctuation character may be backslash-escaped in (GitHub-flavoured) markdown; these
# are the ones that start emphasis, code, links, headings, lists, tables, quotes or breaks.
# '&', '<', '>' and quotes are left to html.escape (a backslash before an entity would show).
_MARKDOWN_SPECIALS = re.compile(r"([\\`*_{}\[\]()#+\-.!|~:=^$])")
_LINE_BREAKS = re.compile(r"[\r\n\u2028\u2029]+")


def escape_markdown(text: object) -> str:
    """`text` as markdown that shows exactly these characters, on one line, and never as HTML."""
    one_line = _LINE_BREAKS.sub(" ", str(text))
    return html.escape(_MARKDOWN_SPECIALS.sub(r"\\\1", one_line), quote=True)
