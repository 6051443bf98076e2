"""Tokens of the motor-program language, with positions, and Python-style indentation blocks.

A line is a statement or a declaration; a line ending in ``:`` opens a block made of the following
lines indented deeper. ``#`` starts a comment. Numbers may carry a unit, glued or as the next word
(``0.4s``, ``400 ms``, ``30deg``, ``5 cm``), and an exponent (``1e-3``). The layout rules are those
of the gesture language, so one habit serves both: the tokenizer is
:func:`smhw.textsource.tokenize`.
"""

from __future__ import annotations

import re

from smhw import textsource
from smhw.motor.errors import Source, Span
from smhw.textsource import Kind

Token = textsource.Token[Span]

__all__ = ["SYNTAX", "Kind", "Token", "tokenize"]

SYNTAX = textsource.Syntax(
    word=re.compile(r"[A-Za-z_][A-Za-z0-9_]*"),
    number=re.compile(r"(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][-+]?[0-9]+)?([A-Za-z]+)?"),
    ops=":=,()+-*/",
    allowed="write words, numbers with units (0.4s, 30deg) and : = , ( ) + - * /",
    exponent=True,
)


def tokenize(source: Source) -> list[Token]:
    """All tokens of ``source``; raises :class:`~smhw.motor.errors.ProgramError` on bad text."""
    return textsource.tokenize(source, SYNTAX, Span)
