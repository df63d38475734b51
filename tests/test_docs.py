"""The repository stands alone: the render spec ships in docs/render-spec.md, the sections the
code cites exist there, and no text points outside the repository or to a tracker."""

import re

from tests.helpers import REPO

SPEC = REPO / "docs" / "render-spec.md"
SUFFIXES = {".py", ".md", ".toml", ".txt", ".cfg", ".sh", ""}
FOLDERS = ("rastercli", "tests", "tools", "scenes", "docs", ".ci")


def project_texts():
    """(path relative to the repository, text) of every text file the project writes itself."""
    paths = [REPO / "README.md", REPO / "Makefile", REPO / "pyproject.toml"]
    for folder in FOLDERS:
        paths += [p for p in (REPO / folder).rglob("*") if p.is_file()
                  and p.suffix in SUFFIXES and "__pycache__" not in p.parts]
    for path in paths:
        yield path.relative_to(REPO).as_posix(), path.read_text(encoding="utf-8", errors="replace")


def spec_sections() -> set[str]:
    return {line.lstrip("#").strip() for line in SPEC.read_text().splitlines()
            if line.startswith("## ") or line.startswith("### ")}


def test_the_readme_links_the_spec_in_the_repository():
    readme = (REPO / "README.md").read_text()
    first_paragraph = readme.split("\n\n")[1]
    assert "](docs/render-spec.md)" in first_paragraph
    links = re.findall(r"\]\(([^)#]+)", readme)
    assert links and all((REPO / link).exists() or link.startswith("https://") for link in links)


# Written so that they do not match themselves: this file is searched too.
OUTSIDE = [
    re.compile(r"shared[/]"),
    re.compile(r"[/]work[/]"),
    re.compile(r"\b(issue|task) #?[0-9]+\b", re.IGNORECASE),
    re.compile(r"RENDER[_]SPEC"),
]


def test_nothing_points_outside_the_repository():
    found = [f"{name}:{number}: {line.strip()}"
             for name, text in project_texts()
             for number, line in enumerate(text.splitlines(), start=1)
             if any(pattern.search(line) for pattern in OUTSIDE)]
    assert found == []


def test_every_cited_spec_section_exists():
    # Code cites the spec by section: render spec, "Attributes" (or "OBJ, as read" and "Textures").
    citation = re.compile(r'render spec,? ((?:"[^"\n]+"(?:,? and |, )?)+)', re.IGNORECASE)
    sections = spec_sections()
    cited = {(name, title) for name, text in project_texts()
             for match in citation.finditer(text)
             for title in re.findall(r'"([^"]+)"', match.group(1))}
    assert cited, "no citation found: the pattern is stale"
    assert {(name, title) for name, title in cited if title not in sections} == set()
