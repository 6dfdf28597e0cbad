"""tyro's messages read: the error box of a bad command line as one line (`pinojax.cli`)."""

from __future__ import annotations

import re

_BOX = "│┃|"
_RULES = set("─━═-+╭╮╰╯ ")


def one_line(text: str) -> str:
    """tyro's error message as one line: the paragraph after the title, without the help hint.

    tyro draws a box where the terminal has box characters (the title in its top border) and
    otherwise separates title, message and hint by rules of dashes."""
    text = re.sub(r"\x1b\[[0-9;]*m", "", text)
    paragraphs, current, titled = [], [], False
    for line in text.splitlines():
        if line.lstrip().startswith("╭"):  # the box's top border holds the title
            titled = True
            continue
        inner = line.strip().strip(_BOX).strip()
        if not inner or set(inner) <= _RULES:
            if current:
                paragraphs.append(" ".join(current))
            current = []
            continue
        current.append(inner)
    if current:
        paragraphs.append(" ".join(current))
    paragraphs = [p for p in paragraphs if not p.startswith("For full helptext")]
    if not titled and len(paragraphs) > 1:
        paragraphs = paragraphs[1:]  # the first is the title
    return paragraphs[0] if paragraphs else " ".join(text.split())
