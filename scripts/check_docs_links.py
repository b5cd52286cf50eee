#!/usr/bin/env python3
"""Check the links of README.md and docs/*.md (run by tests/structure; exit 1 and one line per problem).

Rules:
1. Every relative link ``[text](path)`` or ``![alt](path)`` names a file or folder of the repository,
   resolved from the folder of the page that holds it.
2. Every ``#anchor`` (``path#anchor`` or ``#anchor`` alone) names a heading of that Markdown file, by
   GitHub's slug rules: the heading's text lower-cased, punctuation dropped, spaces turned into
   ``-``, a repeated slug numbered ``-1``, ``-2``, …
3. No link leaves the repository: no absolute path, nothing above the root (a user's clone has no
   ``../shared``), no ``file:`` URL; and no page names a ``/work/`` path in its text.
Links in fenced code blocks and inline code are not links. ``http(s):`` and ``mailto:`` are not checked.
Usage: ``python scripts/check_docs_links.py [ROOT]``.
"""
from __future__ import annotations

import re
import sys
import unicodedata
from pathlib import Path

LINK = re.compile(r"!?\[[^\]]*\]\(\s*<?([^)\s>]*)>?(?:\s+\"[^\"]*\")?\s*\)")
FENCE = re.compile(r"^\s*(```|~~~)")
CODE_SPAN = re.compile(r"(`+)(?:(?!\1).)+?\1")
HEADING = re.compile(r"^\s{0,3}(#{1,6})\s+(.*?)\s*#*\s*$")
EXTERNAL = ("http://", "https://", "mailto:")


def pages(root: Path) -> list[Path]:
    """README.md and every docs/*.md (flat: docs/ has no sub-folders of pages)."""
    found = [root / "README.md"] if (root / "README.md").exists() else []
    return found + sorted((root / "docs").glob("*.md"))


def _prose_lines(text: str):
    """(line number, line with inline code blanked) of every line outside fenced code blocks."""
    fenced = False
    for no, line in enumerate(text.splitlines(), 1):
        if FENCE.match(line):
            fenced = not fenced
            continue
        if not fenced:
            yield no, CODE_SPAN.sub(lambda m: " " * len(m.group(0)), line)


def slug(heading: str) -> str:
    """GitHub's anchor of a heading's text: markup removed, lower case, punctuation dropped
    (letters, digits, ``_``, ``-`` and spaces kept), spaces to ``-``."""
    text = re.sub(r"!?\[([^\]]*)\]\([^)]*\)", r"\1", heading)        # [text](url) -> text
    text = re.sub(r"<[^>]+>", "", text).replace("`", "").replace("*", "")
    kept = "".join(c for c in text.lower() if c in " -_" or unicodedata.category(c)[0] in "LNM")
    return kept.replace(" ", "-")


def anchors(path: Path) -> set[str]:
    """The anchors of every heading of a Markdown file, repeats numbered as GitHub numbers them."""
    seen: dict[str, int] = {}
    out = set()
    for _, line in _prose_lines(path.read_text(encoding="utf-8")):
        m = HEADING.match(line)
        if not m:
            continue
        base = slug(m.group(2))
        n = seen.get(base, 0)
        seen[base] = n + 1
        out.add(base if n == 0 else f"{base}-{n}")
    return out


def _check_target(root: Path, page: Path, target: str, cache: dict) -> str | None:
    if target.startswith("file:") or target.startswith("/"):
        return f"absolute link {target!r}"
    path_part, _, anchor = target.partition("#")
    dest = (page.parent / path_part).resolve() if path_part else page.resolve()
    if not dest.is_relative_to(root.resolve()):
        return f"link {target!r} leaves the repository"
    if not dest.exists():
        return f"link {target!r}: no file {dest.relative_to(root.resolve())}"
    if anchor:
        if dest.suffix != ".md" or dest.is_dir():
            return f"link {target!r}: an anchor into a file that is not Markdown"
        if dest not in cache:
            cache[dest] = anchors(dest)
        if anchor not in cache[dest]:
            return f"link {target!r}: no heading with anchor #{anchor} in {dest.relative_to(root.resolve())}"
    return None


def check(root: Path) -> list[str]:
    """One line per problem, as ``page:line: what``; empty when every link resolves."""
    root = Path(root)
    problems, cache = [], {}
    for page in pages(root):
        rel = page.relative_to(root)
        text = page.read_text(encoding="utf-8")
        for no, line in enumerate(text.splitlines(), 1):
            if "/work/" in line:
                problems.append(f"{rel}:{no}: names a /work/ path, which a user's clone does not have")
        for no, line in _prose_lines(text):
            for m in LINK.finditer(line):
                target = m.group(1)
                if not target or target.startswith(EXTERNAL):
                    continue
                why = _check_target(root, page, target, cache)
                if why:
                    problems.append(f"{rel}:{no}: {why}")
    return problems


def main(argv: list[str]) -> int:
    root = Path(argv[1]) if len(argv) > 1 else Path(__file__).resolve().parents[1]
    problems = check(root)
    for p in problems:
        print(p)
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
