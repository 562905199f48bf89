"""Text from a match file made safe to show, on a terminal or in a page.

A match file is written by a student's program: its prints, error messages, file and program
names can hold anything. On a terminal a control character is a command (ESC starts a sequence
that can set the window title, the clipboard, clear the screen...), so `terminal_safe` shows every
control character as an escape (`\\x1b`, `\\x9b`), keeping tabs. In a terminal and in a page alike,
Unicode's bidirectional overrides and isolates (U+202A-U+202E, U+2066-U+2069) and the direction
marks reorder what follows them ("evil\\u202egnp.py" shows as "evilyp.png"), so both functions
show those as escapes (`\\u202e`) too. Lone surrogates (output that was not valid text) cannot be
written to a UTF-8 terminal; they are shown as escapes. The file itself keeps the exact text.
"""

from __future__ import annotations

import html
import re

# Direction marks (ALM, LRM, RLM), embeddings and overrides (LRE, RLE, PDF, LRO, RLO), isolates
# (LRI, RLI, FSI, PDI).
_BIDI = "\u061c\u200e\u200f\u202a-\u202e\u2066-\u2069"
# C0 controls but the tab, DEL, C1 controls, the bidi controls and lone surrogates.
_TERMINAL_UNSAFE = re.compile(f"[\x00-\x08\x0a-\x1f\x7f-\x9f{_BIDI}\ud800-\udfff]")
_PAGE_UNSAFE = re.compile(f"[{_BIDI}]")


def _escape(match: re.Match) -> str:
    code = ord(match.group())
    return f"\\x{code:02x}" if code < 0x100 else f"\\u{code:04x}"


def terminal_safe(text: object) -> str:
    """str(text) with every character a terminal would act on shown as an escape: control
    characters but the tab as \\xNN, bidirectional controls and lone surrogates as \\uNNNN."""
    return _TERMINAL_UNSAFE.sub(_escape, str(text))


def bidi_safe(text: object) -> str:
    """str(text) with the bidirectional controls shown as \\uNNNN (for a page: markup is escaped
    separately, control characters do nothing there)."""
    return _PAGE_UNSAFE.sub(_escape, str(text))


def html_text(text: object) -> str:
    """Text from a match file as HTML: markup escaped, bidirectional controls neutralised."""
    return html.escape(bidi_safe(text))


def escape(text: str, quote: bool = True) -> str:
    """html.escape that also neutralises bidirectional controls: the viewer's modules import
    this module as `html`, so every html.escape in them is this one."""
    return html.escape(bidi_safe(text), quote)
