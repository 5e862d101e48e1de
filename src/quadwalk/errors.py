"""Errors a user can cause and is meant to read, with what they name as data.

Every error raised at the edges (files, command line, HTTP) is an
:class:`InputError` whose message is one line naming the circle, field or value
that is wrong and why. Besides its text it carries, as data, the *field* at
fault (a key such as ``("circles", 2, "radius")`` or ``("via", 1)``) and the
*objects* it names (:class:`Ref`: circles, tangents, segments, points,
obstacles), so that no edge ever reads them back out of the text.

A message is made of parts: plain text and :class:`Name` s, fields as the
message words them. Each edge words a name from its own table, keyed by the
head of the field key (:func:`word`): the command line prints
``str(error)``, the library's words (which are the command line's flags where
the library has them, ``--via #2``); the HTTP API words the same error with
``error.text(words)``, e.g. ``{"via": "points[{}]"}``, giving ``points[2]``.
Messages are composed from data, never rewritten. The command line exits with
status 2 on an InputError.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass

#: A field's key: names and 0-based list indices from the outermost in,
#: e.g. ``("circles", 2, "radius")``; ``("via", 1)`` for the first waypoint.
FieldKey = tuple[str | int, ...]
#: How an edge words fields: head of the key -> text, where ``{}`` takes the
#: key's indices in order (``"points[{}]"``), or a function of the indices.
Words = Mapping[str, str | Callable[..., str]]

#: Kinds of object a message may name (:class:`Ref`).
REF_KINDS = ("circle", "tangent", "segment", "point", "obstacle")


@dataclass(frozen=True)
class Ref:
    """One object a message names.

    Parameters
    ----------
    kind : str
        One of :data:`REF_KINDS`.
    index : int
        0-based: circle ``C3`` is 2, tangent ``tangents[1]`` is 1 (it leaves
        ``C2``), segment ``A1`` (the first of the path) is 0, obstacle 1 of a
        file is 0, point ``points[k]`` of a route is ``k``.
    label : str
        Its name in messages where it has one (``"A1"``, ``"L14"``), else "".
    """

    kind: str
    index: int
    label: str = ""

    def __post_init__(self) -> None:
        if self.kind not in REF_KINDS:
            raise ValueError(f"Ref kind must be one of {', '.join(REF_KINDS)}, got {self.kind!r}")


@dataclass(frozen=True)
class Name:
    """A field as a message names it: its key, and the library's words for it.

    Parameters
    ----------
    key : FieldKey or str
        A plain string is the key of one name, ``"speed"`` -> ``("speed",)``.
    text : str
        How the library words it (default: :func:`field_name` of the key).
    """

    key: FieldKey
    text: str = ""

    def __init__(self, key: FieldKey | str, text: str | None = None) -> None:
        k = (key,) if isinstance(key, str) else tuple(key)
        object.__setattr__(self, "key", k)
        object.__setattr__(self, "text", field_name(k) if text is None else text)

    def __str__(self) -> str:
        return self.text


def field_name(key: FieldKey) -> str:
    """``("circles", 2, "radius")`` as ``"circles[2].radius"`` (the JSON path of a field)."""
    out = ""
    for part in key:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else part)
    return out


def word(name: Name, words: Words | None = None) -> str:
    """How an edge with the table ``words`` calls ``name`` (its own text if not listed)."""
    w = (words or {}).get(str(name.key[0])) if name.key else None
    if w is None:
        return name.text
    indices = [p for p in name.key[1:] if isinstance(p, int)]
    return w(*indices) if callable(w) else w.format(*indices)


def _as_name(field: Name | FieldKey | str | None) -> Name | None:
    if field is None or isinstance(field, Name):
        return field
    return Name(field)


class QuadwalkError(Exception):
    """Base class of every error quadwalk raises on purpose."""


class InputError(QuadwalkError, ValueError):
    """Invalid user input: a file, a field, a value. The message is for people.

    Parameters
    ----------
    *parts : str or Name
        The one-line message: text and the fields it names, in order.
    field : Name, FieldKey, str or None
        The field at fault; default the first :class:`Name` among ``parts``.
    objects : iterable of Ref
        What the message names: circles, tangents, segments, points, obstacles.
    """

    def __init__(
        self,
        *parts: str | Name,
        field: Name | FieldKey | str | None = None,
        objects: Iterable[Ref] = (),
    ) -> None:
        self.parts: tuple[str | Name, ...] = parts
        named = (
            field if field is not None else next((p for p in parts if isinstance(p, Name)), None)
        )
        self.field: Name | None = _as_name(named)
        self.objects: tuple[Ref, ...] = tuple(objects)
        self.words: Words | None = None  # the wording an edge bound (see reworded)
        super().__init__(self.text())

    def text(self, words: Words | None = None) -> str:
        """The message with its names worded by ``words`` (default the bound or library's)."""
        words = self.words if words is None else words
        return "".join(p if isinstance(p, str) else word(p, words) for p in self.parts)

    def field_path(self, words: Words | None = None) -> str | None:
        """The field at fault as data: ``words``' entry for it (default the bound
        table), else its key as a JSON path (``"circles[2].radius"``); None if none."""
        if self.field is None:
            return None
        words = self.words if words is None else words
        if self.field.key and str(self.field.key[0]) in (words or {}):
            return word(self.field, words)
        return field_name(self.field.key)

    def __str__(self) -> str:
        return self.text()

    def _copy(self, parts: tuple[str | Name, ...]) -> InputError:
        new = self.__class__.__new__(self.__class__)
        new.__dict__.update(self.__dict__)
        new.parts = parts
        Exception.__init__(new, new.text())
        return new

    def prefixed(self, prefix: str) -> InputError:
        """The same error (class, field, objects) with ``prefix`` before its message,
        e.g. the file it came from."""
        return self._copy((prefix, *self.parts))

    def reworded(self, words: Words) -> InputError:
        """The same error, its names worded by ``words`` from now on (an edge's table)."""
        new = self._copy(self.parts)
        new.words = words
        Exception.__init__(new, new.text())
        return new


class WorkLimitError(InputError):
    """A request that would take more work (time, memory, disk) than the documented limit.

    The message names the limit and the value; the HTTP API answers it 422.
    """


class CancelledError(QuadwalkError):
    """Work stopped on purpose before it finished (the server is stopping, say)."""


def circle_ref(i: int) -> Ref:
    """Circle ``C(i+1)`` (0-based ``i``)."""
    return Ref("circle", i)


def tangent_ref(k: int) -> Ref:
    """``tangents[k]``: the tangent leaving circle ``k`` (0-based)."""
    return Ref("tangent", k)


def obstacle_ref(k: int) -> Ref:
    """Obstacle ``k + 1`` of a file (0-based ``k``)."""
    return Ref("obstacle", k)


__all__ = [
    "REF_KINDS",
    "CancelledError",
    "FieldKey",
    "InputError",
    "Name",
    "QuadwalkError",
    "Ref",
    "Words",
    "WorkLimitError",
    "circle_ref",
    "field_name",
    "obstacle_ref",
    "tangent_ref",
    "word",
]
