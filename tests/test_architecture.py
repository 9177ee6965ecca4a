"""The import rules of docs/architecture.md ("Packages and who may import whom"), as import-linter
contracts in pyproject.toml, and the tree's hygiene rules."""
from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

REPOSITORY = Path(__file__).resolve().parent.parent
PRODUCTS = ("navlib", "mavlink_bridge", "sitl", "autopilot", "tools")


def test_import_contracts_are_kept():
    result = subprocess.run(
        [sys.executable, "-c", "import sys; from importlinter.cli import lint_imports_command; "
                               "sys.exit(lint_imports_command())", "--no-cache"],
        cwd=REPOSITORY, capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stdout[-4000:] + result.stderr[-2000:]
    assert "0 broken" in result.stdout


def _tracked(*patterns):
    out = subprocess.run(["git", "ls-files", *patterns], cwd=REPOSITORY, capture_output=True,
                         text=True, check=True).stdout.split()
    return [REPOSITORY / p for p in out]


def test_no_reference_to_files_outside_the_repository():
    # The paper's notes live in docs/paper-notes.md; no machine paths either.
    # The patterns are assembled from parts so that this file does not itself cite them.
    names = ("PAPER" + "_NOTES", "DES" + "IGN", "yacht" + "_model")
    roots = ("/ho" + "me", "/wo" + "rk")
    forbidden = re.compile("|".join([rf"{n}\.md" for n in names] + [rf"{r}/\w+" for r in roots]
                                    + [r"\.\./" + "shared"]))
    hits = []
    for path in _tracked("*.py", "*.md", "*.yaml", "*.toml", "Makefile"):
        if not path.exists():
            continue
        for number, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
            if forbidden.search(line):
                hits.append(f"{path.relative_to(REPOSITORY)}:{number}: {line.strip()[:100]}")
    assert not hits, "\n".join(hits[:40])


#: About 600 lines at most per source file; the generated dialect is exempt.
MAX_LINES = 650
GENERATED = {"mavlink_bridge/dialect/sailboat.py"}


def test_no_source_file_is_over_about_600_lines():
    long = {}
    for path in _tracked(*(f"{package}/*.py" for package in PRODUCTS)):
        name = str(path.relative_to(REPOSITORY))
        if name in GENERATED or not path.exists():
            continue
        count = len(path.read_text(encoding="utf-8").splitlines())
        if count > MAX_LINES:
            long[name] = count
    assert not long, long


def _anchors(markdown: str) -> set:
    """The anchors of a markdown page: explicit ``<a id="...">`` and GitHub's heading slugs."""
    ids = set(re.findall(r'<a id="([^"]+)"', markdown))
    for heading in re.findall(r"^#+\s+(.*)$", markdown, flags=re.M):
        slug = re.sub(r"[^\w\- ]", "", heading.strip().lower()).replace(" ", "-")
        ids.add(slug)
    return ids


def test_every_cited_docs_anchor_exists():
    # Code comments cite docs/<page>.md#<anchor>; a citation split across string literals or a
    # renamed heading leaves a reader nowhere.
    cite = re.compile(r"docs/([\w-]+\.md)#([\w-]*)")
    pages, missing = {}, []
    for path in _tracked("*.py", "*.md", "*.yaml"):
        if not path.exists():
            continue
        for number, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
            for page, anchor in cite.findall(line):
                target = REPOSITORY / "docs" / page
                if page not in pages:
                    pages[page] = (_anchors(target.read_text(encoding="utf-8"))
                                   if target.exists() else None)
                if pages[page] is None or anchor not in pages[page]:
                    missing.append(f"{path.relative_to(REPOSITORY)}:{number}: docs/{page}#{anchor}")
    assert not missing, "\n".join(missing[:40])
