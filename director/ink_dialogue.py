"""Dialogue lines written in Ink (inkle's narrative language), played by ``bink``.

A story ships its ``.ink`` source and the JSON inkjs's compiler makes of it
(``tools/ink/compile.sh IN.ink OUT.json``); :class:`InkScript` loads the JSON
with bink (blade-ink's runtime, from the package registry), binds the story
parameters to the Ink globals of the same name, and plays one *knot* at a time:
:meth:`InkScript.play` returns its lines, each with the stage directions its
tags carry:

=================  ===========================================================
``#speaker: NAME`` who says it (an actor, or ``caller``: a voice on the phone)
``#look: TARGET``  where the speaker looks while saying it (an actor, an object,
                   ``floor``); default: the other actor
``#shot: KIND``    ``close`` (over the shoulder, default) or ``wide`` (two-shot)
``#wait: S``       a pause of S seconds after the line
``#ending: NAME``  the story's ending (on a line of its own, no text)
=================  ===========================================================

A line lasts :func:`speaking_time` of its text (reading speed of subtitles:
0.8 s + 1/15 s per character, at least 1.2 s), then its pause.  Unknown tags, a
line without a speaker or a malformed value are :class:`InkError` naming the knot
and the line.  Ink variables changed by a knot (``~ sara_doubts = true``) change
when the line after the assignment is said (or the knot ends) and stay changed for
the next knots: one script is one run's state; a knot cut short (the phone rings)
leaves unsaid what it did not say.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from director.errors import DirectorError, did_you_mean

TAGS = ("speaker", "look", "shot", "wait", "ending")
SHOTS = ("close", "wide")
#: reading speed of subtitles (characters per second) and the fixed part of a line
CHARS_PER_SECOND = 15.0
LINE_BASE = 0.8
LINE_MIN = 1.2


class InkError(DirectorError, ValueError):
    """A dialogue that cannot be played (clean message)."""


def speaking_time(text: str) -> float:
    """Seconds a line of ``text`` is spoken (and subtitled): 0.8 s + len / 15 s,
    at least 1.2 s (subtitle reading speed, ~15 characters per second)."""
    return max(LINE_MIN, LINE_BASE + len(text.strip()) / CHARS_PER_SECOND)


@dataclass
class Line:
    text: str
    speaker: str
    look: str | None = None
    shot: str = "close"
    wait: float = 0.0
    tags: list[str] = field(default_factory=list)
    #: the Ink variables set once this line has been said (the knot's ``~ x = ...``
    #: between this line and the next): applied when it is said, not before
    then: dict[str, Any] = field(default_factory=dict)

    @property
    def duration(self) -> float:
        return speaking_time(self.text)


@dataclass
class Knot:
    name: str
    lines: list[Line]
    ending: str | None = None
    #: the variables set before the first line: applied when the knot starts
    first: dict[str, Any] = field(default_factory=dict)

    @property
    def duration(self) -> float:
        return sum(ln.duration + ln.wait for ln in self.lines)


def parse_tags(tags, where: str) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for raw in tags:
        key, sep, value = str(raw).partition(":")
        key, value = key.strip(), value.strip()
        if not sep or key not in TAGS:
            raise InkError(f"{where}: unknown stage direction #{raw!s} (known: "
                           + ", ".join(f"#{t}: ..." for t in TAGS) + ")")
        if not value:
            raise InkError(f"{where}: #{key} needs a value")
        if key == "wait":
            try:
                v = float(value)
            except ValueError:
                raise InkError(f"{where}: #wait: {value!r} is not a number of seconds") from None
            if not 0 <= v <= 30:
                raise InkError(f"{where}: #wait: {v:g} s is out of [0, 30]")
            out[key] = v
        elif key == "shot":
            if value not in SHOTS:
                raise InkError(f"{where}: #shot: {value!r}: one of {', '.join(SHOTS)}")
            out[key] = value
        else:
            out[key] = value
    return out


def knots_of(compiled: Any) -> list[str]:
    """The knots of a compiled Ink story (its JSON, as read), sorted: the named content
    of its root container but the declarations; [] for JSON of another shape."""
    root = compiled.get("root") if isinstance(compiled, dict) else None
    named = root[-1] if isinstance(root, list) and root and isinstance(root[-1], dict) else {}
    return sorted(k for k in named if not k.startswith("#") and k != "global decl")


class InkScript:
    """One run's Ink dialogue (see the module docstring)."""

    def __init__(self, path: str | Path, variables: dict[str, Any] | None = None,
                 speakers=("jean", "sara", "caller")):
        import bink.story as bs

        self.path = Path(path)
        try:
            text = self.path.read_text(encoding="utf-8-sig")
        except OSError as exc:
            raise InkError(f"{self.path}: cannot read ({exc.strerror})") from None
        try:
            self.story = bs.Story(text)
        except Exception as exc:  # bink raises its own error type for a bad JSON
            raise InkError(f"{self.path}: not a compiled Ink story ({exc})") from None
        self.speakers = tuple(speakers)
        self.names = self.variables()  # the Ink globals (a knot's changes are read on them)
        self.bound: dict[str, Any] = {}
        for k, v in (variables or {}).items():
            if self.has_variable(k):
                self.set(k, v)
                self.bound[k] = v

    def has_variable(self, name: str) -> bool:
        try:
            return self.story.get_variable(name) is not None
        except Exception:  # bink: unknown variable
            return False

    def get(self, name: str) -> Any:
        if not self.has_variable(name):
            raise InkError(f"{self.path.name}: no Ink variable {name!r}")
        return self.story.get_variable(name)

    def set(self, name: str, value: Any) -> None:
        if not self.has_variable(name):
            raise InkError(f"{self.path.name}: no Ink variable {name!r}")
        cur = self.story.get_variable(name)
        if isinstance(cur, bool) or isinstance(value, bool):
            value = bool(value)
        elif isinstance(cur, float) and isinstance(value, int):
            value = float(value)
        self.story.set_variable(name, value)

    def variables(self) -> list[str]:
        """The Ink globals (``VAR x = ...``), from the compiled JSON's declarations."""
        import json

        root = json.loads(self.path.read_text(encoding="utf-8-sig"))["root"]
        named = root[-1] if isinstance(root[-1], dict) else {}
        decl = named.get("global decl") or []
        return [d["VAR="] for d in decl if isinstance(d, dict) and "VAR=" in d]

    def apply(self, changes: dict[str, Any]) -> None:
        """Set the variables a said line (or a said knot) changes."""
        for k, v in changes.items():
            self.story.set_variable(k, v)

    def knots(self) -> list[str]:
        import json

        return knots_of(json.loads(self.path.read_text(encoding="utf-8-sig")))

    def play(self, knot: str, deferred: bool = False) -> Knot:
        """The lines of ``knot``.  Its variable changes take effect as its lines are
        said: each line carries the changes made after it (:attr:`Line.then`, applied
        once it has been said), the knot those before its first line
        (:attr:`Knot.first`), and the script's variables are as before the knot until
        they are applied (:meth:`apply`) -- when ``deferred``, as the engine's ``say``
        plays it; otherwise the knot counts as said at once (its changes applied now)."""
        if knot not in self.knots():
            raise InkError(f"{self.path.name}: no knot {knot!r}"
                           f"{did_you_mean(knot, self.knots())}"
                           f"; knots: {', '.join(self.knots())}")
        self.story.choose_path_string(knot)
        out = Knot(knot, [])
        names = self.names
        before = {n: self.story.get_variable(n) for n in names}
        prev = dict(before)
        pending: dict[str, Any] = {}
        k = 0
        while self.story.can_continue():
            text = self.story.cont().strip()
            now = {n: self.story.get_variable(n) for n in names}
            pending.update({n: v for n, v in now.items() if prev[n] != v
                            or type(prev[n]) is not type(v)})
            prev = now
            k += 1
            where = f"{self.path.name}: knot {knot}, line {k} ({text[:30]!r})"
            tags = parse_tags(list(self.story.get_current_tags()), where)
            if "ending" in tags:
                out.ending = tags["ending"]
            if not text:
                continue
            sp = tags.get("speaker")
            if sp is None:
                raise InkError(f"{where}: no #speaker")
            if sp not in self.speakers:
                raise InkError(f"{where}: #speaker: {sp!r} is none of "
                               f"{', '.join(self.speakers)}")
            out.lines.append(Line(text, sp, tags.get("look"), tags.get("shot", "close"),
                                  float(tags.get("wait", 0.0)),
                                  [f"{a}: {b}" for a, b in tags.items()]))
            # what was set before this line: once the previous one is said
            (out.lines[-2].then if len(out.lines) > 1 else out.first).update(pending)
            pending = {}
        (out.lines[-1].then if out.lines else out.first).update(pending)
        if not deferred:
            return out
        # the knot's variable changes wait for its lines to be said (a knot cut short
        # by the phone must not have told what it did not say): back to before, the
        # player (director.scenario_prims' say) applies each line's once it is said
        for n, v in before.items():
            if self.story.get_variable(n) != v or type(self.story.get_variable(n)) is not type(v):
                self.story.set_variable(n, v)
        return out
