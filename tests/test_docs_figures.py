"""The documentation's inline commands and its headline figures, read from the pages alone
(no run): each ``--set`` in an inline command takes one ``KEY=VALUE`` (``cosim run`` refuses
``--set a=1 b=2``), and every page that quotes the default mission's completion time quotes
the same one."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
# the changelog keeps the measurements of their day
PAGES = [ROOT / "README.md", *sorted(p for p in (ROOT / "docs").glob("*.md")
                                     if p.name != "changelog.md")]


def _inline_code(text: str) -> list[str]:
    """The inline code spans of a page (a span may wrap a line), fenced blocks left out."""
    text = re.sub(r"```.*?```", "", text, flags=re.S)
    return re.findall(r"`([^`]+)`", text)


def test_every_inline_set_takes_one_key_value() -> None:
    """A span such as ``--set a=1 b=2`` is an error when copied to the command line."""
    bad = []
    for page in PAGES:
        for span in _inline_code(page.read_text(encoding="utf-8")):
            words = span.split()
            if "--set" not in words:
                continue
            for before, word in zip(words, words[1:], strict=False):
                if re.fullmatch(r"'?[a-z_]+(\.[A-Za-z0-9_]+)+=\S+", word) and before != "--set":
                    bad.append(f"{page.name}: `{' '.join(words)}`")
                    break
    assert not bad, "write --set before each KEY=VALUE:\n" + "\n".join(bad)


def test_the_default_missions_completion_time_is_the_same_on_every_page() -> None:
    """'the default, with the head servo, completes in 56.54 s', 'the default mission
    56.54 / 56.54 s' (at 10 / 5 ms) and the like: one figure (the first of a pair)."""
    quoted: dict[str, list[str]] = {}
    pattern = (r"default(?: mission)?[^.;()]{0,40}?(?:completes? (?:in|at)|completed in"
               r"|mission) (5\d\.\d\d)(?: / 5\d\.\d\d)? s")
    for page in PAGES:
        text = " ".join(page.read_text(encoding="utf-8").split())
        for value in re.findall(pattern, text):
            quoted.setdefault(value, []).append(page.name)
    assert len(quoted) == 1, quoted
