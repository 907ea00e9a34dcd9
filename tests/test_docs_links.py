"""Every relative link and anchor in README.md and docs/*.md leads somewhere that exists.

Anchors are GitHub's heading slugs (lower case, punctuation dropped, spaces to hyphens, a
``-N`` suffix for repeated headings), so a renamed heading or a moved page fails here first.
"""
from __future__ import annotations

import pathlib
import re
import unicodedata
from typing import Dict, Iterator, List, Set, Tuple

import pytest

ROOT = pathlib.Path(__file__).resolve().parent.parent
PAGES = [ROOT / 'README.md'] + sorted((ROOT / 'docs').glob('*.md'))
LINK = re.compile(r'!?\[(?:[^\]\\]|\\.)*\]\(\s*<?([^)\s>]+)>?(?:\s+"[^"]*")?\s*\)')
HEADING = re.compile(r'^(#{1,6})\s+(.*?)\s*#*\s*$')


def _prose(text: str) -> Iterator[Tuple[int, str]]:
    """Yield (line number, line) outside fenced code blocks."""
    fence = None
    for n, line in enumerate(text.splitlines(), 1):
        m = re.match(r'^\s*(`{3,}|~{3,})', line)
        if m:
            if fence is None:
                fence = m.group(1)[0]
            elif m.group(1)[0] == fence:
                fence = None
            continue
        if fence is None:
            yield n, line


def slug(heading: str) -> str:
    """GitHub's anchor for a heading's text."""
    text = re.sub(r'!?\[([^\]]*)\]\([^)]*\)', r'\1', heading).strip().lower()
    kept = ''.join(c for c in text
                   if c in ' -_' or unicodedata.category(c)[0] in 'LMN')
    return kept.replace(' ', '-')


def anchors(path: pathlib.Path) -> Set[str]:
    """Every anchor a page offers: its heading slugs, repeated ones numbered."""
    seen: Dict[str, int] = {}
    out: Set[str] = set()
    for _, line in _prose(path.read_text(encoding='utf-8')):
        m = HEADING.match(line)
        if not m:
            continue
        base = slug(m.group(2))
        n = seen.get(base, 0)
        seen[base] = n + 1
        out.add(base if n == 0 else f'{base}-{n}')
    return out


def links(path: pathlib.Path) -> List[Tuple[int, str]]:
    """(line, target) of every relative link of a page (web and mail links are not checked)."""
    found = []
    for n, line in _prose(path.read_text(encoding='utf-8')):
        line = re.sub(r'`[^`]*`', '', line)           # inline code is not a link
        for m in LINK.finditer(line):
            target = m.group(1)
            if not re.match(r'^[a-z][a-z0-9+.-]*:', target, re.I):
                found.append((n, target))
    return found


def test_slugs_follow_github() -> None:
    """The slug rules this test relies on, on headings of the kinds the docs use."""
    assert slug('Latency and load (`bench/bench_latency.py`)') == (
        'latency-and-load-benchbench_latencypy')
    assert slug('The serial protocol (version 1.0)') == 'the-serial-protocol-version-10'
    assert slug('Vision, part 1: the yaw β_p (paper §2.1)') == 'vision-part-1-the-yaw-β_p-paper-21'


@pytest.mark.parametrize('page', PAGES, ids=lambda p: str(p.relative_to(ROOT)))
def test_every_relative_link_and_anchor_resolves(page: pathlib.Path) -> None:
    """Each link names an existing file (inside the checkout) and, with #anchor, its heading."""
    broken = []
    for line, target in links(page):
        path_part, _, anchor = target.partition('#')
        dest = (page.parent / path_part).resolve() if path_part else page
        where = f'{page.relative_to(ROOT)}:{line}: {target}'
        if ROOT not in dest.parents and dest != ROOT:
            broken.append(f'{where} (outside the checkout)')
        elif not dest.exists():
            broken.append(f'{where} (no such file)')
        elif anchor and dest.suffix == '.md' and anchor not in anchors(dest):
            broken.append(f'{where} (no heading with that anchor in {dest.name})')
    assert not broken, 'broken links:\n' + '\n'.join(broken)


def test_readme_is_short_and_every_docs_page_says_what_it_covers() -> None:
    """README within 250 lines; each page under docs/ opens with a title and what it covers."""
    assert len((ROOT / 'README.md').read_text(encoding='utf-8').splitlines()) <= 250
    for page in PAGES[1:]:
        lines = [ln for _, ln in _prose(page.read_text(encoding='utf-8')) if ln.strip()]
        assert lines and lines[0].startswith('# '), f'{page.name}: no title on its first line'
        assert len(lines) > 1 and not lines[1].startswith('#'), (
            f'{page.name}: a paragraph saying what the page covers must follow the title')
