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

# Every ASCII punctuation character may be backslash-escaped in (GitHub-flavoured) markdown. These
# start emphasis, code, links, strike-through, tables and escapes anywhere in a line ('<' and '&'
# are left to html.escape: a backslash before an entity would show).
_INLINE_SPECIALS = re.compile(r"([\\`*_\[\]|~])")
# These only mean something at the start of a line: headings, lists, rules ('>' is html-escaped).
_LEADING_MARK = re.compile(r"^(\s*)([#+=-])")
_LEADING_NUMBER = re.compile(r"^(\s*\d+)([.)])")
# Bare URLs and e-mail addresses, which GFM turns into links: broken by escaping a character of them.
_AUTOLINKS = re.compile(r"(?<=[A-Za-z])(:)(?=//)|(?i:(?<=\bwww))(\.)|(@)")
_LINE_BREAKS = re.compile(r"[\r\n\u2028\u2029]+")


def escape_markdown(text: object) -> str:
    """`text` as markdown that shows exactly these characters, on one line, and never as HTML."""
    escaped = _INLINE_SPECIALS.sub(r"\\\1", _LINE_BREAKS.sub(" ", str(text)))
    escaped = _AUTOLINKS.sub(lambda m: "\\" + m.group(0), escaped)
    escaped = _LEADING_NUMBER.sub(r"\1\\\2", _LEADING_MARK.sub(r"\1\\\2", escaped))
    # With '<' and '&' escaped no tag or entity can form, so quotes may stay as they are.
    return html.escape(escaped, quote=False)
