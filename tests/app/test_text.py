"""escape_markdown: text from a file or a person shows literally in the panels' markdown, never as HTML.

Rendered here with markdown-it (CommonMark with GFM tables and strike-through, as viser's
react-markdown with remark-gfm); the browser test in tests/app/test_hostile.py checks the page itself.
"""

from __future__ import annotations

from html.parser import HTMLParser

import pytest
from markdown_it import MarkdownIt

from app.text import escape_markdown

HOSTILE = [
    '<iframe srcdoc="<script>parent.document.title=1</script>">',
    "<img src=x onerror=alert(1)>",
    "<script>alert(1)</script>",
    "[click](javascript:alert(1)) ![x](http://evil.example/x.png)",
    "**bold** _em_ ~~gone~~ `code` <b>b</b> &lt;b&gt; &amp;",
    "a | b | c",
    "- list item",
    "1. numbered",
    "# heading",
    "> quote",
    "---",
    "line one\nline two\r\n\n- item",
    "see http://evil.example, www.evil.example or me@evil.example",
    "back\\slash \\*not bold\\*",
    "teacher-0-000: a_b_c (3.5 s) {x} $y$ ^z^ +1 =2 !3",
]
ALLOWED_TAGS = {"p", "strong", "table", "thead", "tbody", "tr", "th", "td"}


class Page(HTMLParser):
    def __init__(self) -> None:
        super().__init__(convert_charrefs=True)
        self.tags: set[str] = set()
        self.text = ""

    def handle_starttag(self, tag: str, attrs: list) -> None:
        self.tags.add(tag)

    def handle_data(self, data: str) -> None:
        self.text += data


def render(markdown: str) -> Page:
    page = Page()
    page.feed(MarkdownIt("commonmark").enable(["table", "strikethrough"]).render(markdown))
    return page


@pytest.mark.parametrize("text", HOSTILE)
def test_text_shows_literally_in_a_message(text):
    page = render(f"**Error:** {escape_markdown(text)}")
    assert page.tags <= ALLOWED_TAGS, page.tags
    assert page.text.split() == ["Error:", *text.split()]  # every character, line breaks as spaces


@pytest.mark.parametrize("text", HOSTILE)
def test_text_shows_literally_at_the_start_of_a_line_and_in_a_table_cell(text):
    assert render(escape_markdown(text)).text.split() == text.split()
    page = render(f"| player | time |\n|---|---|\n| {escape_markdown(text)} | 1 s |")
    assert page.tags <= ALLOWED_TAGS, page.tags
    assert page.text.split() == ["player", "time", *text.split(), "1", "s"]


def test_plain_text_is_left_as_it_is():
    for text in ("teacher-0-000", "Ada Lovelace", "brio-medium", "/tmp/demos/brio-medium/x.npz"):
        assert escape_markdown(text) == text
