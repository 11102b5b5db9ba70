"""The README and docs/ stay true to the project they describe.

Every relative link resolves (the file, and an #anchor as GitHub slugs headings); every `labyrinth ...`
line in a code block parses with today's CLI; every `labyrinth_core.a.b` name and every `file.py` a
page names exists; docs/architecture.md names every package of labyrinth_core and app; the README
stays a front door of at most 300 lines. Each check is a small function over a document's text, run on the real pages and on a tiny
fake page that must fail it, so that none of them can pass by finding nothing.
"""

from __future__ import annotations

import contextlib
import importlib
import io
import re
import shlex
import unicodedata
from pathlib import Path

import pytest

from labyrinth_core.cli.main import build_parser
from labyrinth_core.errors import LabyrinthError

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
DOCS = ROOT / "docs"
ARCHITECTURE = DOCS / "architecture.md"
PAGES = [README, *sorted(DOCS.glob("*.md"))]
PACKAGE_ROOTS = ("labyrinth_core", "app")
SOURCE_ROOTS = ("labyrinth_core", "app", "tools", "tests")
README_MAX_LINES = 300

_FENCE = re.compile(r"^\s*(```|~~~)")
_HEADING = re.compile(r"^(#{1,6})\s+(.*?)\s*#*\s*$")
_LINK = re.compile(r"!?\[(?:[^\[\]]|\[[^\]]*\])*\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)")
_INLINE_CODE = re.compile(r"(`+)(.+?)\1")
_INLINE_CODE_SPAN = re.compile(r"(`+)(.+?)\1", re.DOTALL)  # a code span may wrap a line
_DOTTED = re.compile(r"\blabyrinth_core(?:\.[A-Za-z_]\w*)+")
_FROM_IMPORT = re.compile(r"^\s*from\s+(labyrinth_core(?:\.\w+)*)\s+import\s+([\w\s,]+?)\s*(?:#.*)?$")
_SOURCE_FILE = re.compile(r"^[\w./-]+\.py$")
_SHELL_OPERATORS = {"|", "||", "&&", ";", ">", ">>", "<", "&", "2>", "2>&1"}


def _prose_lines(text: str) -> list[tuple[int, str]]:
    """(line number, line) outside fenced code blocks."""
    out, fenced = [], False
    for number, line in enumerate(text.splitlines(), 1):
        if _FENCE.match(line):
            fenced = not fenced
        elif not fenced:
            out.append((number, line))
    return out


def _code_lines(text: str) -> list[tuple[int, str]]:
    """(line number, line) inside fenced code blocks, a backslash-continued line joined with the next."""
    out, fenced, pending = [], False, None
    for number, line in enumerate(text.splitlines(), 1):
        if _FENCE.match(line):
            fenced, pending = not fenced, None
            continue
        if not fenced:
            continue
        if pending is not None:
            start, head = pending
            line, number = head + " " + line.strip(), start
        if line.rstrip().endswith("\\"):
            pending = (number, line.rstrip()[:-1].rstrip())
            continue
        pending = None
        out.append((number, line))
    return out


def github_slug(heading: str) -> str:
    """The anchor GitHub gives a heading: its rendered text lowercased, punctuation dropped, spaces to hyphens."""
    text = re.sub(r"!?\[([^\]]*)\]\([^)]*\)", r"\1", heading)  # a link renders as its text
    text = text.replace("`", "").replace("*", "").lower()
    kept = (ch for ch in text if ch in " -" or unicodedata.category(ch)[0] in "LNM" or unicodedata.category(ch) == "Pc")
    return "".join(kept).replace(" ", "-")


def anchors(text: str) -> set[str]:
    """Every heading's anchor, repeated headings numbered as GitHub numbers them (-1, -2, ...)."""
    seen: dict[str, int] = {}
    out = set()
    for _, line in _prose_lines(text):
        match = _HEADING.match(line)
        if not match:
            continue
        slug = github_slug(match.group(2))
        count = seen.get(slug, 0)
        seen[slug] = count + 1
        out.add(slug if count == 0 else f"{slug}-{count}")
    return out


def _links(text: str) -> list[tuple[int, str]]:
    """(line number, target) of every link and image outside code, also those whose text wraps a line."""
    lines = dict(_prose_lines(text))
    prose = "\n".join(lines.get(n, "") for n in range(1, len(text.splitlines()) + 1))  # code blocks blanked
    prose = _INLINE_CODE_SPAN.sub(lambda m: "\n" * m.group(0).count("\n"), prose)  # code spans too, lines kept
    return [(prose.count("\n", 0, m.start()) + 1, m.group(1)) for m in _LINK.finditer(prose)]


def broken_links(page: Path) -> list[str]:
    """Each relative link on the page whose file does not exist or whose #anchor is no heading there."""
    problems = []
    for number, target in _links(page.read_text()):
        if re.match(r"^[a-z][a-z0-9+.-]*:", target, re.IGNORECASE):  # http:, https:, mailto:, ...
            continue
        path_part, _, anchor = target.partition("#")
        linked = (page.parent / path_part).resolve() if path_part else page
        where = f"{page.name}:{number}: {target}"
        if not linked.exists():
            problems.append(f"{where} (no such file)")
        elif anchor and (linked.suffix != ".md" or anchor not in anchors(linked.read_text())):
            problems.append(f"{where} (no heading #{anchor})")
    return problems


def command_words(line: str) -> list[str] | None:
    """The words after `labyrinth` of a shown command, or None if the line runs no `labyrinth` command.

    A `$ ` prompt, a trailing `# comment` and anything after a shell operator (`|`, `&&`, `>`) go; the
    square brackets of an optional part go too, so that `[--json]` is checked as `--json`.
    """
    text = line.strip()
    text = text.removeprefix("$ ")
    if not text.startswith("labyrinth "):
        return None
    lexer = shlex.shlex(text, posix=True, punctuation_chars="|&;<>")
    lexer.whitespace_split = True
    lexer.commenters = "#"
    words = []
    for word in lexer:
        if word in _SHELL_OPERATORS:
            break
        words.append(word)
    words = [w.removeprefix("[").removesuffix("]") for w in words[1:]]
    return [w for w in words if w and w != "..."]


def parse_error(words: list[str]) -> str | None:
    """What today's CLI says when it cannot parse `labyrinth <words>`, or None if it parses."""
    stderr = io.StringIO()
    try:
        with contextlib.redirect_stderr(stderr), contextlib.redirect_stdout(io.StringIO()):
            build_parser().parse_args(words)
    except SystemExit as exc:
        if exc.code == 0:  # --help, --version
            return None
        lines = stderr.getvalue().strip().splitlines()
        return lines[-1] if lines else f"exit {exc.code}"
    except LabyrinthError as exc:  # a checking type's complaint (a bad value)
        return str(exc)
    return None


def unparsable_commands(page: Path) -> list[str]:
    """Each `labyrinth ...` line in the page's code blocks that today's CLI rejects, with the CLI's words."""
    problems = []
    for number, line in _code_lines(page.read_text()):
        words = command_words(line)
        if words is None:
            continue
        error = parse_error(words)
        if error is not None:
            problems.append(f"{page.name}:{number}: {line.strip()}\n    {error}")
    return problems


def resolves(dotted: str) -> bool:
    """Whether `labyrinth_core.a.b` names a module or an attribute of one (a missing optional dependency aside)."""
    parts = dotted.split(".")
    for cut in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:cut]))
        except ModuleNotFoundError as exc:
            if exc.name and not exc.name.startswith("labyrinth_core"):
                return True  # the module exists; an optional extra (gymnasium, ray) is not installed
            continue
        for attribute in parts[cut:]:
            if not hasattr(obj, attribute):
                return False
            obj = getattr(obj, attribute)
        return True
    return False


def unresolvable_names(page: Path) -> list[str]:
    """Each `labyrinth_core....` name on the page, and each name a code block imports from it, that does not exist."""
    text = page.read_text()
    named = [(n, m.group(0)) for n, line in enumerate(text.splitlines(), 1) for m in _DOTTED.finditer(line)]
    for number, line in _code_lines(text):
        match = _FROM_IMPORT.match(line)
        if match:
            named += [
                (number, f"{match.group(1)}.{name.strip()}") for name in match.group(2).split(",") if name.strip()
            ]
    return [f"{page.name}:{number}: {name}" for number, name in named if not resolves(name.rstrip("."))]


def missing_source_files(page: Path, root: Path = ROOT) -> list[str]:
    """Each `file.py` or `dir/file.py` in a code span on the page that is no source file of the project."""
    sources = {f.relative_to(root).as_posix() for top in SOURCE_ROOTS for f in (root / top).rglob("*.py")}
    problems = []
    for number, line in enumerate(page.read_text().splitlines(), 1):
        for match in _INLINE_CODE.finditer(line):
            name = match.group(2).strip()
            if _SOURCE_FILE.match(name) and not any(s == name or s.endswith("/" + name) for s in sources):
                problems.append(f"{page.name}:{number}: {name}")
    return problems


def packages(root: Path, tops: tuple[str, ...] = PACKAGE_ROOTS) -> list[str]:
    """Every package (a folder with an __init__.py) under the given top-level packages, as `a/b/`."""
    found = []
    for top in tops:
        for init in sorted((root / top).rglob("__init__.py")):
            found.append(init.parent.relative_to(root).as_posix() + "/")
    return found


def unnamed_packages(page_text: str, package_paths: list[str]) -> list[str]:
    """The packages the page does not name, each written as `a/b/` in a code span."""
    spans = {m.group(2).strip() for m in _INLINE_CODE.finditer(page_text)}
    return [p for p in package_paths if p not in spans]


# --- the real pages ---------------------------------------------------------------------------


def test_readme_is_the_front_door():
    lines = len(README.read_text().splitlines())
    assert lines <= README_MAX_LINES, f"README.md has {lines} lines, the front door holds {README_MAX_LINES}"


@pytest.mark.parametrize("page", PAGES, ids=lambda p: p.name)
def test_every_relative_link_resolves(page):
    problems = broken_links(page)
    assert not problems, "\n".join(problems)


@pytest.mark.parametrize("page", PAGES, ids=lambda p: p.name)
def test_every_shown_command_parses(page):
    problems = unparsable_commands(page)
    assert not problems, "\n".join(problems)


@pytest.mark.parametrize("page", PAGES, ids=lambda p: p.name)
def test_every_named_module_and_name_exists(page):
    problems = unresolvable_names(page)
    assert not problems, "\n".join(problems)


@pytest.mark.parametrize("page", PAGES, ids=lambda p: p.name)
def test_every_named_source_file_exists(page):
    problems = missing_source_files(page)
    assert not problems, "\n".join(problems)


def test_some_commands_are_shown_and_checked():
    shown = [line for page in PAGES for _, line in _code_lines(page.read_text()) if command_words(line) is not None]
    assert len(shown) >= 20  # the reference commands of every page, not a parser that finds none


def test_architecture_names_every_package():
    real = packages(ROOT)
    assert "labyrinth_core/learning/practice/" in real and "app/practice/" in real  # the walk sees subpackages
    missing = unnamed_packages(ARCHITECTURE.read_text(), real)
    assert not missing, f"docs/architecture.md does not name: {', '.join(missing)}"


# --- each check fails on a page made to fail it --------------------------------------------------


def test_slugs_are_githubs():
    assert github_slug("Learning from observation (the paper's Figures 4 and 5)") == (
        "learning-from-observation-the-papers-figures-4-and-5"
    )
    assert github_slug("Six boards designed here: `spiral`, `slalom` and `hooks`") == (
        "six-boards-designed-here-spiral-slalom-and-hooks"
    )
    assert github_slug("Before commit `ead8e8d` — 1.3 × the teacher") == "before-commit-ead8e8d--13--the-teacher"
    assert github_slug("The `max_seconds` cap") == "the-max_seconds-cap"
    assert anchors("# A\n## A\n```\n# not a heading\n```\n## B!") == {"a", "a-1", "b"}


def test_broken_links_are_found(tmp_path):
    (tmp_path / "other.md").write_text("# Other page\n## A section\n")
    (tmp_path / "pic.png").write_bytes(b"")
    page = tmp_path / "page.md"
    page.write_text(
        "# Here\n"
        "[fine](other.md) [fine](other.md#a-section) ![fine](pic.png) [fine](#here) [web](https://example.org/x)\n"
        "[gone](missing.md) and ![gone](img/none.png)\n"
        "[no anchor](other.md#no-section) [no anchor here](#nowhere)\n"
        "`[in code](missing.md)` is not a link, nor is `a span that wraps\n[a line](missing.md)`\n"
        "a link whose [text wraps\na line](gone.md)\n"
        "```\n[in a block](missing.md)\n```\n"
    )
    assert broken_links(page) == [
        "page.md:3: missing.md (no such file)",
        "page.md:3: img/none.png (no such file)",
        "page.md:4: other.md#no-section (no heading #no-section)",
        "page.md:4: #nowhere (no heading #nowhere)",
        "page.md:7: gone.md (no such file)",
    ]


def test_command_words():
    assert command_words("labyrinth demos list --maze brio-easy   # a comment") == [
        "demos",
        "list",
        "--maze",
        "brio-easy",
    ]
    assert command_words("$ labyrinth mazes list --json | head -3") == ["mazes", "list", "--json"]
    assert command_words("labyrinth demos stats [--json] && echo done") == ["demos", "stats", "--json"]
    assert command_words("make serve   # or: labyrinth serve") is None
    assert command_words("python -m labyrinth x") is None


def test_bad_commands_are_found(tmp_path):
    page = tmp_path / "page.md"
    page.write_text(
        "Prose `labyrinth no-such-command` is not checked.\n"
        "```bash\n"
        "labyrinth mazes list --json\n"
        "labyrinth mazes list --no-such-flag\n"
        "labyrinth no-such-command\n"
        "labyrinth play --seed seven \\\n"
        "    --max-seconds 60\n"
        "labyrinth --help   # help exits 0: that parses\n"
        "labyrinth experiment observe --maze brio-easy --demos 5   # a required --out missing\n"
        "```\n"
    )
    problems = unparsable_commands(page)
    assert [p.splitlines()[0] for p in problems] == [
        "page.md:4: labyrinth mazes list --no-such-flag",
        "page.md:5: labyrinth no-such-command",
        "page.md:6: labyrinth play --seed seven --max-seconds 60",
        "page.md:9: labyrinth experiment observe --maze brio-easy --demos 5   # a required --out missing",
    ]
    assert "unrecognized arguments: --no-such-flag" in problems[0]
    assert "invalid choice" in problems[1]
    assert "required: --out" in problems[3]


def test_moved_modules_and_names_are_found(tmp_path):
    page = tmp_path / "page.md"
    page.write_text(
        "`labyrinth_core.sim.physics.BoardSim` and `labyrinth_core.PhysicsConfig` are there;\n"
        "`labyrinth_core.physics.BoardSim` moved, `labyrinth_core.sim.maze.no_such_name` never was.\n"
        "```python\n"
        "from labyrinth_core import load_maze, run_game  # both exist\n"
        "from labyrinth_core.sim.physics import BoardSim, Gone\n"
        "```\n"
    )
    assert unresolvable_names(page) == [
        "page.md:2: labyrinth_core.physics.BoardSim",
        "page.md:2: labyrinth_core.sim.maze.no_such_name",
        "page.md:5: labyrinth_core.sim.physics.Gone",
    ]


def test_moved_source_files_are_found(tmp_path):
    (tmp_path / "labyrinth_core" / "sim").mkdir(parents=True)
    (tmp_path / "labyrinth_core" / "sim" / "physics.py").write_text("")
    (tmp_path / "tools").mkdir()
    (tmp_path / "tools" / "latency.py").write_text("")
    page = tmp_path / "page.md"
    page.write_text(
        "`labyrinth_core/sim/physics.py`, `sim/physics.py`, `physics.py` and `tools/latency.py` are there;\n"
        "`labyrinth_core/physics.py` moved, `ysics.py` is no file's name, `summary.json` is no source.\n"
    )
    assert missing_source_files(page, tmp_path) == ["page.md:2: labyrinth_core/physics.py", "page.md:2: ysics.py"]


def test_a_missing_package_is_found(tmp_path):
    for folder in ("labyrinth_core", "labyrinth_core/sim", "labyrinth_core/sim/deep", "app", "app/play", "notes"):
        (tmp_path / folder).mkdir()
        if folder != "notes":
            (tmp_path / folder / "__init__.py").write_text("")
    found = packages(tmp_path)
    assert found == ["labyrinth_core/", "labyrinth_core/sim/", "labyrinth_core/sim/deep/", "app/", "app/play/"]
    page = "| `labyrinth_core/` | x |\n| `labyrinth_core/sim/` | y |\n| `app/` | z |\nsim/deep/ in prose\n"
    assert unnamed_packages(page, found) == ["labyrinth_core/sim/deep/", "app/play/"]
