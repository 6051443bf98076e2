"""Parse gesture text into :mod:`smhw.gesture.syntax` nodes, checking every word.

The grammar (docs/gestures.md has the full reference with examples)::

    file       := { 'import' STRING | handshape | gesture | utterance }
    handshape  := 'handshape' NAME [STRING] ':' { 'like' SHAPE | FINGER STATE | 'spread' | 'together' }
    gesture    := 'gesture' NAME [STRING] ':' { setting | posture | HAND ':' {posture} | phase | sync }
    setting    := 'hands' (SIDE|'both') [TWO_HAND] | 'tempo' NUMBER
                | 'style' ('crisp'|'smooth'|'fluid')
    posture    := [HAND] ('shape' SHAPE | 'palm' DIR | 'fingers' DIR | 'at' LOCATION)
    phase      := 'prep' DUR | 'hold' ['before'] DUR | 'retract' (DUR | 'none') | 'stroke' [DUR] ':' {step}
    step       := [HAND] (MOVE {ARG} | 'repeat' INT ':' {step} | HAND ':' {step})
    sync       := 'sync' HAND '.' POINT '=' HAND '.' POINT [('+'|'-') DUR]
    utterance  := 'utterance' [NAME] ':' { NAME ['tempo' NUMBER] ['dominant' SIDE] | 'pause' DUR | 'rest' }

Words are case-insensitive except gesture names. A gesture is written for a right-handed signer
(``dominant`` and ``nondominant`` are other names for ``right`` and ``left``, as a ``hands``
setting and as a posture's or step's hand); an utterance entry ``NAME dominant left`` or the
compiler's ``dominant="left"`` mirrors it.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping
from dataclasses import replace
from typing import Literal, cast

from smhw.gesture import vocabulary as V
from smhw.gesture.errors import Source, Span, suggest
from smhw.gesture.handshapes import (
    FINGER_STATES,
    FINGERS,
    LONG_FINGERS,
    THUMB_STATES,
    Handshape,
    builtin_lexicon,
)
from smhw.gesture.lexer import Token, tokenize
from smhw.gesture.syntax import (
    Direction,
    Entry,
    Gesture,
    GestureFile,
    Hand,
    Location,
    Posture,
    Repeat,
    Size,
    Step,
    Sync,
    SyncRef,
    Utterance,
)
from smhw.textsource import closest

_TIMES = re.compile(r"^x([0-9]+)$")
_WORD_TIMES = {"once": 1, "twice": 2, "thrice": 3}
_UNITS = ("s", "ms", "m", "cm", "mm", "deg", "rad")
_TOP = ("gesture", "utterance", "handshape", "import")
_GESTURE_STATEMENTS = (
    "hands",
    "tempo",
    "style",
    "shape",
    "palm",
    "fingers",
    "at",
    "prep",
    "hold",
    "retract",
    "stroke",
    "sync",
    *V.HANDS,
)


def parse(source: Source, handshapes: Mapping[str, Handshape] | None = None) -> GestureFile:
    """Parse one gesture file; ``handshapes`` adds shapes defined elsewhere (imports)."""
    return _Parser(source, handshapes or {}).file_()


def parse_text(text: str, path: str = "<gesture>") -> GestureFile:
    return parse(Source(path, text))


def _canon_hand(word: str) -> Literal["right", "left", "both"]:
    w = V.HAND_ALIASES.get(word, word)
    if w == "dominant":
        return "right"
    if w == "nondominant":
        return "left"
    return cast(Literal["right", "left", "both"], w)


def _sub_span(tok: Token, start: int, length: int) -> Span:
    return Span(tok.span.source, tok.span.line, tok.span.col + start, length)


class _Parser:
    def __init__(self, source: Source, handshapes: Mapping[str, Handshape]) -> None:
        self.source = source
        self.toks = tokenize(source)
        self.i = 0
        self.shapes: dict[str, Handshape] = {
            **builtin_lexicon(),
            **{k.lower(): v for k, v in handshapes.items()},
        }
        self.file = GestureFile(source.path)

    # ---- token helpers ---------------------------------------------------------------------------

    def peek(self, ahead: int = 0) -> Token:
        return self.toks[min(self.i + ahead, len(self.toks) - 1)]

    def next(self) -> Token:
        tok = self.toks[self.i]
        if tok.kind != "EOF":
            self.i += 1
        return tok

    def at_end_of_line(self) -> bool:
        return self.peek().kind in ("NEWLINE", "EOF")

    def newline(self, what: str) -> None:
        tok = self.peek()
        if tok.kind == "EOF":
            return
        if tok.kind != "NEWLINE":
            raise tok.span.error(f"unexpected {tok.describe()} after {what}", "put one statement per line")
        self.next()

    def word(self, what: str, hint: str | None = None) -> Token:
        tok = self.peek()
        if tok.kind != "WORD":
            raise tok.span.error(f"expected {what}, got {tok.describe()}", hint)
        return self.next()

    def op(self, op: str, hint: str | None = None) -> Token:
        tok = self.peek()
        if not tok.is_op(op):
            raise tok.span.error(f"expected '{op}', got {tok.describe()}", hint)
        return self.next()

    def open_block(self, what: str) -> None:
        """A block header's end: ``:`` (may be left out) then an indented block."""
        if not (self.peek().kind == "NEWLINE" and self.peek(1).kind == "INDENT"):
            self.op(":", f"end the {what} line with ':' and indent the lines that belong to it below")
        self.newline(f"the ':' of the {what}")
        tok = self.peek()
        if tok.kind != "INDENT":
            raise tok.span.error(f"expected an indented block for the {what}", "indent its lines below it")
        self.next()

    def in_block(self) -> bool:
        tok = self.peek()
        if tok.kind == "DEDENT":
            self.next()
            return False
        return tok.kind != "EOF"

    def number(self, what: str) -> Token:
        tok = self.peek()
        if tok.kind != "NUMBER":
            raise tok.span.error(f"expected {what}, got {tok.describe()}")
        return self.next()

    def duration(self, what: str, tok: Token | None = None, positive: bool = False) -> float:
        tok = tok or self.number(f"{what} (seconds: 0.4, 0.4s or 400ms)")
        if tok.kind != "NUMBER":
            raise tok.span.error(f"expected {what} (seconds: 0.4, 0.4s or 400ms), got {tok.describe()}")
        if tok.unit in ("", "s"):
            value = tok.value
        elif tok.unit == "ms":
            value = tok.value / 1000.0
        else:
            raise tok.span.error(
                f"{what} needs a time unit, not '{tok.unit}'", "write seconds (0.4 or 0.4s) or ms (400ms)"
            )
        if positive and value <= 0:
            raise tok.span.error(f"{what} must be more than 0 s")
        return value

    def unitless(self, tok: Token, what: str) -> float:
        if tok.unit:
            raise tok.span.error(f"{what} is a plain number, without a unit (got '{tok.text}')")
        return tok.value

    def integer(self, what: str) -> int:
        tok = self.number(what)
        if tok.unit or tok.value != int(tok.value) or tok.value < 1:
            raise tok.span.error(f"{what} must be a whole number >= 1 (got '{tok.text}')")
        return int(tok.value)

    def choose(self, tok: Token, choices: tuple[str, ...], aliases: Mapping[str, str], what: str) -> str:
        w = tok.text.lower()
        w = aliases.get(w, w)
        if w not in choices:
            raise tok.span.error(f"unknown {what} '{tok.text}'", suggest(tok.text, choices, f"{what}s"))
        return w

    # ---- file ----------------------------------------------------------------------------------

    def file_(self) -> GestureFile:
        while True:
            tok = self.peek()
            if tok.kind == "EOF":
                return self.file
            if tok.kind == "INDENT":
                raise tok.span.error(
                    "unexpected indentation", "top-level statements start at the first column"
                )
            if tok.kind != "WORD" or tok.text.lower() not in _TOP:
                raise tok.span.error(
                    f"expected a gesture, handshape, utterance or import, got {tok.describe()}",
                    suggest(tok.text, _TOP, "top-level statements") if tok.kind == "WORD" else None,
                )
            kw = self.next().text.lower()
            if kw == "import":
                s = self.peek()
                if s.kind != "STRING":
                    raise s.span.error(
                        "expected a file name in double quotes after import", 'import "greetings.gesture"'
                    )
                self.next()
                self.file.imports.append((s.text, s.span))
                self.newline("the import")
            elif kw == "handshape":
                self.handshape()
            elif kw == "gesture":
                self.gesture()
            else:
                self.utterance()

    def name(self, what: str) -> Token:
        tok = self.word(
            f"a {what} name",
            "names are words: letters (of any alphabet), digits and _, starting with a letter or _; "
            "- joins parts",
        )
        return tok

    # ---- handshape -------------------------------------------------------------------------------

    def handshape(self) -> None:
        tok = self.name("handshape")
        key = tok.text.lower()
        if key in builtin_lexicon():
            raise tok.span.error(
                f"handshape '{tok.text}' is built in", "choose another name for your own handshape"
            )
        if key in self.file.handshapes:
            raise tok.span.error(f"handshape '{tok.text}' is defined twice in this file")
        description = self.next().text if self.peek().kind == "STRING" else ""
        self.open_block("handshape")
        fingers: dict[str, str] = {"thumb": "alongside", **{f: "extended" for f in LONG_FINGERS}}
        spread = False
        first = True
        while self.in_block():
            w = self.word("like, spread, together or a finger (thumb, index, middle, ring, little, fingers)")
            kw = w.text.lower()
            if kw == "like":
                if not first:
                    raise w.span.error(
                        "'like' must be the first line of a handshape",
                        "start from a shape, then change fingers",
                    )
                base = self.shape_word()
                fingers = dict(base.fingers)
                spread = base.spread
            elif kw in ("spread", "together"):
                spread = kw == "spread"
            elif kw in (*FINGERS, "fingers"):
                st = self.word("a finger state")
                if kw == "thumb":
                    fingers["thumb"] = self.choose(st, tuple(THUMB_STATES), {}, "thumb state")
                else:
                    state = self.choose(st, tuple(FINGER_STATES), {}, "finger state")
                    for f in LONG_FINGERS if kw == "fingers" else (kw,):
                        fingers[f] = state
            else:
                raise w.span.error(
                    f"unknown handshape statement '{w.text}'",
                    suggest(
                        w.text, ("like", "spread", "together", *FINGERS, "fingers"), "handshape statements"
                    ),
                )
            first = False
            self.newline("the handshape statement")
        shape = Handshape(tok.text, description, fingers, spread)
        self.file.handshapes[key] = shape
        self.shapes[key] = shape

    def shape_word(self) -> Handshape:
        tok = self.word("a handshape name")
        key = tok.text.lower()
        if key not in self.shapes:
            names = sorted({h.name for h in self.shapes.values()})
            raise tok.span.error(f"unknown handshape '{tok.text}'", suggest(tok.text, names, "handshapes"))
        return self.shapes[key]

    # ---- directions, locations, sizes -------------------------------------------------------------

    def direction(self, tok: Token | None = None) -> Direction:
        tok = tok or self.word(
            "a direction (up, down, left, right, forward, back, ipsi, contra, or joined: forward-down)"
        )
        words: list[str] = []
        offset = 0
        for part in tok.text.split("-"):
            w = part.lower()
            w = V.DIRECTION_ALIASES.get(w, w)
            span = _sub_span(tok, offset, len(part))
            if w not in V.DIRECTION_WORDS:
                raise span.error(
                    f"unknown direction '{part}'", suggest(part, V.DIRECTION_WORDS, "directions")
                )
            if w in words:
                raise span.error(f"direction '{part}' given twice in '{tok.text}'")
            opposite = V.OPPOSITE.get(w) or {"ipsi": "contra", "contra": "ipsi"}.get(w)
            clash = opposite in words or (w in ("ipsi", "contra") and {"left", "right"} & set(words))
            clash = clash or (w in ("left", "right") and {"ipsi", "contra"} & set(words))
            if clash:
                raise span.error(
                    f"'{tok.text}' joins opposite or sideways-conflicting directions",
                    "join at most one of each pair",
                )
            words.append(w)
            offset += len(part) + 1
        return Direction(tuple(words), tok.span)

    def is_direction(self, tok: Token) -> bool:
        if tok.kind != "WORD":
            return False
        return all(
            V.DIRECTION_ALIASES.get(p.lower(), p.lower()) in V.DIRECTION_WORDS for p in tok.text.split("-")
        )

    def location(self) -> Location:
        site_tok = self.word("a body site or height (" + ", ".join(V.SITES) + ")")
        site = self.choose(site_tok, V.SITES, V.SITE_ALIASES, "body site")
        lateral: str | None = None
        depth: str | None = None
        laterals = (*V.LATERALS, *V.SIDED_LATERALS)
        depths = tuple(V.DEPTHS)
        end = site_tok.span
        while self.peek().kind == "WORD":
            tok = self.peek()
            w = tok.text.lower()
            wl = V.LATERAL_ALIASES.get(w, w)
            wd = V.DEPTH_ALIASES.get(w, w)
            if wl in laterals:
                if lateral is not None:
                    raise tok.span.error(
                        f"two lateral positions in one location ('{lateral}' and '{tok.text}')"
                    )
                lateral = wl
            elif wd in depths:
                if depth is not None:
                    raise tok.span.error(f"two depths in one location ('{depth}' and '{tok.text}')")
                depth = wd
            else:
                break
            end = self.next().span
        span = Span(
            site_tok.span.source,
            site_tok.span.line,
            site_tok.span.col,
            end.col + end.length - site_tok.span.col,
        )
        return Location(site, lateral, depth, span)

    def location_follows(self) -> None:
        tok = self.peek()
        if tok.kind == "WORD" and not self.at_end_of_line():
            w = tok.text.lower()
            options = (*V.LATERALS, *V.SIDED_LATERALS, *V.DEPTHS)
            raise tok.span.error(
                f"'{tok.text}' is not a lateral position or depth",
                suggest(w, options, "lateral positions and depths"),
            )

    # ---- gesture -------------------------------------------------------------------------------

    def gesture(self) -> None:
        tok = self.name("gesture")
        if tok.text in self.file.gestures:
            first = self.file.gestures[tok.text].span.line
            raise tok.span.error(f"gesture '{tok.text}' is already defined at line {first}")
        description = self.next().text if self.peek().kind == "STRING" else ""
        self.open_block("gesture")
        g = Gesture(tok.text, description, tok.span)
        seen: dict[str, int] = {}
        postures: list[Posture] = []
        syncs: list[Sync] = []
        hand_uses: list[tuple[Hand, Span]] = []
        while self.in_block():
            kw_tok = self.word(
                "a gesture statement", "e.g. shape flat, palm forward, at chest right mid, stroke:"
            )
            kw = kw_tok.text.lower()
            if kw in ("hands", "tempo", "style", "prep", "retract", "stroke") or (
                kw == "hold" and self.peek().is_word("before")
            ):
                key = "hold before" if kw == "hold" else kw
                if key in seen:
                    raise kw_tok.span.error(
                        f"'{key}' is given twice in this gesture (first at line {seen[key]})"
                    )
                else:
                    seen[key] = kw_tok.span.line
            if kw == "hands":
                w = self.word("right, left, both, dominant or nondominant")
                hands = _canon_hand(
                    self.choose(w, V.HANDS, {"one": "right", **V.HAND_ALIASES}, "hands setting")
                )
                two = g.two_hand
                if not self.at_end_of_line():
                    t2 = self.word("mirrored, symmetric or alternating")
                    if hands != "both":
                        raise t2.span.error(
                            f"'{t2.text}' applies to two-handed gestures", "write hands both " + t2.text
                        )
                    two = self.choose(t2, V.TWO_HAND, {}, "two-hand relation")
                g = replace(g, hands=hands, two_hand=two)
            elif kw == "tempo":
                n = self.number("a tempo (1 = normal speed, 2 = twice as fast)")
                value = self.unitless(n, "tempo")
                if not 0.1 <= value <= 10:
                    raise n.span.error(f"tempo {value} is out of range", "use 0.1 to 10 (1 = normal speed)")
                g = replace(g, tempo=value)
            elif kw == "style":
                w = self.word("crisp, smooth or fluid")
                g = replace(g, style=self.choose(w, tuple(V.STYLES), {}, "style"))
            elif kw in ("shape", "palm", "fingers", "at"):
                postures.append(self.posture(kw_tok, None))
            elif kw in (*V.HANDS, *V.HAND_ALIASES):
                hand = _canon_hand(kw)
                hand_uses.append((hand, kw_tok.span))
                if self.peek().is_op(":"):
                    self.open_block(f"{kw_tok.text} hand")
                    while self.in_block():
                        p_tok = self.word("shape, palm, fingers or at")
                        if p_tok.text.lower() not in ("shape", "palm", "fingers", "at"):
                            raise p_tok.span.error(
                                f"'{p_tok.text}' does not belong in a hand's posture block",
                                "a hand block holds shape, palm, fingers and at; put movements under stroke:",
                            )
                        postures.append(self.posture(p_tok, hand))
                        self.newline("the posture")
                    continue
                p_tok = self.word("shape, palm, fingers or at (or ':' to open a block for this hand)")
                if p_tok.text.lower() not in ("shape", "palm", "fingers", "at"):
                    raise p_tok.span.error(
                        f"expected shape, palm, fingers or at after '{kw_tok.text}', got '{p_tok.text}'",
                        "movements of one hand go under stroke: (e.g. 'right straight up')",
                    )
                postures.append(self.posture(p_tok, hand))
            elif kw == "prep":
                g = replace(g, preparation=self.duration("a preparation time", positive=True))
            elif kw == "hold":
                if self.peek().is_word("before"):
                    self.next()
                    g = replace(g, pre_hold=self.duration("a pre-stroke hold"))
                else:
                    if "hold" in seen:
                        raise kw_tok.span.error(
                            f"'hold' is given twice in this gesture (first at line {seen['hold']})"
                        )
                    seen["hold"] = kw_tok.span.line
                    g = replace(g, post_hold=self.duration("a hold"))
            elif kw == "retract":
                if self.peek().is_word("none", "no"):
                    self.next()
                    g = replace(g, retract=False)
                else:
                    g = replace(g, retraction=self.duration("a retraction time", positive=True))
            elif kw == "stroke":
                dur = None
                if self.peek().kind == "NUMBER":
                    dur = self.duration("a stroke duration", positive=True)
                self.open_block("stroke")
                steps = []
                while self.in_block():
                    steps.append(self.step(None, hand_uses))
                if not steps:
                    raise kw_tok.span.error("empty stroke")
                g = replace(g, stroke_duration=dur, stroke_span=kw_tok.span, steps=tuple(steps))
                continue
            elif kw == "sync":
                syncs.append(self.sync(kw_tok))
            else:
                raise kw_tok.span.error(
                    f"unknown gesture statement '{kw_tok.text}'",
                    suggest(kw_tok.text, _GESTURE_STATEMENTS, "gesture statements"),
                )
            self.newline(f"the {kw_tok.text} statement")
        for hand, span in hand_uses:
            if g.hands != "both" and hand != g.hands:
                raise span.error(
                    f"this gesture uses hands {g.hands}: there is no {hand} hand to act on",
                    "add 'hands both' to the gesture",
                )
        for s in syncs:
            if g.hands != "both":
                raise s.span.error(
                    "sync ties the two hands together; this gesture uses one hand", "add 'hands both'"
                )
        self.file.gestures[g.name] = replace(g, postures=tuple(postures), syncs=tuple(syncs))

    def posture(self, kw_tok: Token, hand: Hand | None) -> Posture:
        kw = kw_tok.text.lower()
        if kw == "shape":
            return Posture(hand, "shape", shape=self.shape_word(), span=kw_tok.span)
        if kw in ("palm", "fingers"):
            return Posture(
                hand, cast(Literal["palm", "fingers"], kw), direction=self.direction(), span=kw_tok.span
            )
        loc = self.location()
        self.location_follows()
        return Posture(hand, "at", location=loc, span=kw_tok.span)

    def sync_ref(self) -> SyncRef:
        h = self.word("a hand (right, left, dominant, nondominant)")
        hand = _canon_hand(
            self.choose(h, ("right", "left", "dominant", "nondominant"), V.HAND_ALIASES, "hand")
        )
        if hand == "both":
            raise h.span.error("a sync point belongs to one hand")
        self.op(".", "write hand.point, e.g. right.stroke")
        p = self.word("a sync point")
        point = re.sub(r"([a-z])([A-Z])", r"\1_\2", p.text).lower().replace("-", "_")
        if point not in V.SYNC_POINTS:
            raise p.span.error(
                f"unknown sync point '{p.text}'", suggest(p.text, V.SYNC_POINTS, "sync points")
            )
        return SyncRef(hand, point, h.span)

    def sync(self, kw_tok: Token) -> Sync:
        target = self.sync_ref()
        self.op("=", "write sync left.stroke = right.stroke + 0.2s")
        reference = self.sync_ref()
        if reference.hand == target.hand:
            raise reference.span.error(
                "a sync ties one hand to the other", "use the other hand on the right of '='"
            )
        offset = 0.0
        if self.peek().is_op("+") or self.peek().is_op("-"):
            sign = -1.0 if self.next().text == "-" else 1.0
            offset = sign * self.duration("an offset")
        return Sync(target, reference, offset, kw_tok.span)

    # ---- steps -----------------------------------------------------------------------------------

    def step(self, hand: Hand | None, hand_uses: list[tuple[Hand, Span]]) -> Step | Repeat:
        tok = self.word("a movement (" + ", ".join(V.STEPS) + ")")
        kw = tok.text.lower()
        if kw in (*V.HANDS, *V.HAND_ALIASES):
            if hand is not None:
                raise tok.span.error("a hand is already chosen for this step")
            h = _canon_hand(kw)
            hand_uses.append((h, tok.span))
            if self.peek().is_op(":"):
                self.open_block(f"{tok.text} hand's steps")
                steps = []
                while self.in_block():
                    steps.append(self.step(h, hand_uses))
                return Repeat(h, 1, tuple(steps), tok.span)
            return self.step(h, hand_uses)
        if kw == "repeat":
            count = self.integer("a repeat count")
            self.open_block("repeat")
            steps = []
            while self.in_block():
                steps.append(self.step(hand, hand_uses))
            return Repeat(hand, count, tuple(steps), tok.span)
        if kw not in V.STEPS:
            raise tok.span.error(f"unknown movement '{tok.text}'", suggest(tok.text, V.STEPS, "movements"))
        step = self.step_args(Step(hand, kw, tok.span))
        self.newline(f"the {kw} movement")
        return step

    def step_args(self, step: Step) -> Step:
        kind = step.kind
        fields: dict[str, object] = {}
        span = step.span

        def put(name: str, value: object, tok: Token) -> None:
            if name in fields:
                raise tok.span.error(f"{kind} got two {name}s ('{tok.text}')")
            fields[name] = value

        allowed = _ALLOWED[kind]
        while not self.at_end_of_line():
            tok = self.next()
            w = tok.text.lower() if tok.kind == "WORD" else ""
            if tok.kind == "NUMBER":
                if tok.unit in ("s", "ms"):
                    self.need(allowed, "duration", tok, kind)
                    put("duration", self.duration("a duration", tok, positive=kind != "pause"), tok)
                elif tok.unit in ("m", "cm", "mm"):
                    self.need(allowed, "length", tok, kind)
                    scale = {"m": 1.0, "cm": 0.01, "mm": 0.001}[tok.unit]
                    if tok.value <= 0:
                        raise tok.span.error("a size must be more than 0")
                    put("size", Size(None, tok.value * scale, tok.span), tok)
                elif tok.unit in ("deg", "rad"):
                    self.need(allowed, "angle", tok, kind)
                    value = math.radians(tok.value) if tok.unit == "deg" else tok.value
                    put("size", Size(None, value, tok.span), tok)
                elif tok.unit == "":
                    if kind == "pause":
                        put("duration", self.duration("a duration", tok), tok)
                        continue
                    after = self.peek()
                    spaced = after.kind == "WORD" and after.text.lower() in _UNITS
                    raise tok.span.error(
                        f"a number in a movement needs a unit ('{tok.text}')",
                        (
                            f"write the unit right after the number, without a space: {tok.text}{after.text}"
                            if spaced
                            else "durations: 0.4s or 400ms; lengths: 5cm; angles: 20deg"
                        ),
                    )
                else:
                    raise tok.span.error(f"unknown unit '{tok.unit}'", "use s, ms, m, cm, mm, deg or rad")
            elif tok.kind == "WORD" and (_TIMES.match(w) or w in _WORD_TIMES):
                self.need(allowed, "times", tok, kind)
                m = _TIMES.match(w)
                n = int(m.group(1)) if m else _WORD_TIMES[w]
                if n < 1:
                    raise tok.span.error("a repetition count must be at least 1")
                put("times", n, tok)
            elif w in V.SIZES:
                self.need(allowed, "size", tok, kind)
                put("size", Size(w, None, tok.span), tok)
            elif kind == "circle" and (w in V.PLANES or w in V.PLANE_ALIASES):
                put("plane", V.PLANE_ALIASES.get(w, w), tok)
            elif kind == "circle" and (w in V.SENSES or w in V.SENSE_ALIASES):
                put("sense", V.SENSE_ALIASES.get(w, w), tok)
            elif kind == "arc" and w == "bulge":
                put("bulge", self.direction(), tok)
            elif kind == "point" and w == "at":
                put("location", self.location(), tok)
            elif kind == "to" and tok.kind == "WORD" and "location" not in fields:
                self.i -= 1
                put("location", self.location(), tok)
            elif kind == "shape" and tok.kind == "WORD" and "shape" not in fields:
                self.i -= 1
                put("shape", self.shape_word(), tok)
            elif (
                "direction" in allowed
                and tok.kind == "WORD"
                and "direction" not in fields
                and (self.is_direction(tok) or not _is_other_arg(w))
            ):
                put("direction", self.direction(tok), tok)
            else:
                close = closest(w, _words_of(kind, allowed)) if w else []
                did = "did you mean " + " or ".join(f"'{c}'" for c in close) + "? " if close else ""
                raise tok.span.error(f"'{tok.text}' does not fit a {kind} movement", did + _HINTS[kind])
        for need in _REQUIRED.get(kind, ()):
            if need not in fields and not (kind == "point" and "location" in fields):
                raise span.error(f"{kind} needs {_NEED_TEXT[need]}", _HINTS[kind])
        return replace(step, **fields)  # type: ignore[arg-type]

    def need(self, allowed: tuple[str, ...], what: str, tok: Token, kind: str) -> None:
        if what not in allowed:
            raise tok.span.error(f"a {kind} movement takes no {what} ('{tok.text}')", _HINTS[kind])

    # ---- utterance -----------------------------------------------------------------------------

    def utterance(self) -> None:
        name = self.next().text if self.peek().kind == "WORD" else f"utterance{len(self.file.utterances) + 1}"
        span = self.peek().span
        self.open_block("utterance")
        entries: list[Entry] = []
        while self.in_block():
            tok = self.word("a gesture name, pause or rest")
            kw = tok.text.lower()
            if kw == "pause":
                entries.append(Entry("pause", tok.span, pause=self.duration("a pause")))
            elif kw == "rest":
                entries.append(Entry("rest", tok.span))
            else:
                tempo, dominant = 1.0, None
                while not self.at_end_of_line():
                    m = self.word("tempo or dominant")
                    if m.is_word("tempo"):
                        n = self.number("a tempo")
                        tempo = self.unitless(n, "tempo")
                        if not 0.1 <= tempo <= 10:
                            raise n.span.error(
                                f"tempo {tempo} is out of range", "use 0.1 to 10 (1 = normal speed)"
                            )
                    elif m.is_word("dominant"):
                        side = self.word("right or left")
                        dominant = cast(
                            Literal["right", "left"], self.choose(side, ("right", "left"), {}, "side")
                        )
                    else:
                        raise m.span.error(
                            f"unknown option '{m.text}' for a gesture in an utterance",
                            "options: tempo N, dominant left|right",
                        )
                entries.append(Entry("gesture", tok.span, name=tok.text, tempo=tempo, dominant=dominant))
            self.newline("the utterance entry")
        self.file.utterances.append(Utterance(name, tuple(entries), span))


def _words_of(kind: str, allowed: tuple[str, ...]) -> list[str]:
    """The words a movement of ``kind`` takes (besides directions, places and shapes)."""
    words = [*V.SIZES] if "size" in allowed else []
    if "times" in allowed:
        words += [*_WORD_TIMES, "x2", "x3"]
    if kind == "circle":
        words += [*V.PLANES, *V.PLANE_ALIASES, *V.SENSES, *V.SENSE_ALIASES]
    words += {"arc": ["bulge"], "point": ["at"]}.get(kind, [])
    return words


def _is_other_arg(w: str) -> bool:
    return bool(
        _TIMES.match(w)
        or w in V.SIZES
        or w in V.PLANES
        or w in V.PLANE_ALIASES
        or w in V.SENSES
        or w in V.SENSE_ALIASES
        or w in _WORD_TIMES
        or w in ("bulge", "at")
    )


_ALLOWED: dict[str, tuple[str, ...]] = {
    "straight": ("direction", "size", "length", "duration", "times"),
    "arc": ("direction", "size", "length", "duration", "times"),
    "circle": ("size", "length", "duration", "times"),
    "zigzag": ("direction", "size", "length", "duration", "times"),
    "wave": ("direction", "size", "length", "duration", "times"),
    "point": ("direction", "size", "length", "duration", "times"),
    "to": ("duration", "times"),
    "nod": ("size", "angle", "duration", "times"),
    "swing": ("size", "angle", "duration", "times"),
    "twist": ("size", "angle", "duration", "times"),
    "shape": ("duration", "times"),
    "palm": ("direction", "duration", "times"),
    "fingers": ("direction", "duration", "times"),
    "pause": ("duration",),
}
_REQUIRED: dict[str, tuple[str, ...]] = {
    "straight": ("direction",),
    "arc": ("direction",),
    "zigzag": ("direction",),
    "wave": ("direction",),
    "point": ("direction",),
    "to": ("location",),
    "shape": ("shape",),
    "palm": ("direction",),
    "fingers": ("direction",),
    "pause": ("duration",),
}
_NEED_TEXT = {
    "direction": "a direction",
    "location": "a location",
    "shape": "a handshape",
    "duration": "a duration",
}
_HINTS = {
    "straight": "straight DIRECTION [small|medium|large|5cm] [0.4s] [x2]",
    "arc": "arc DIRECTION [SIZE] [bulge DIRECTION] [DURATION] [xN]",
    "circle": "circle [frontal|sagittal|horizontal] [cw|ccw] [SIZE] [DURATION] [xN turns]",
    "zigzag": "zigzag DIRECTION [SIZE] [DURATION] [xN]",
    "wave": "wave DIRECTION [SIZE] [DURATION] [xN]",
    "point": "point DIRECTION [SIZE] [DURATION]  or  point at LOCATION",
    "to": "to SITE [LATERAL] [DEPTH] [DURATION]",
    "nod": "nod [small|medium|large|20deg] [DURATION per half] [xN]",
    "swing": "swing [SIZE] [DURATION per half] [xN]",
    "twist": "twist [SIZE] [DURATION per half] [xN]",
    "shape": "shape HANDSHAPE [DURATION] [xN: change and back N times]",
    "palm": "palm DIRECTION [DURATION] [xN]",
    "fingers": "fingers DIRECTION [DURATION] [xN]",
    "pause": "pause DURATION",
}
