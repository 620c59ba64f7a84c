"""Request bodies of the viewer's POST routes: size and nesting bounds, strict JSON."""

from __future__ import annotations

import json

#: Largest refine body.
MAX_BODY = 4096
#: Deepest bracket nesting a refine body may have (``{"id": 3}`` has 1).
MAX_DEPTH = 4
#: Largest edit body: about 3,000 primitives written as the page writes them.
MAX_EDIT_BODY = 1 << 20
#: Deepest nesting of an edit body (a rotation's rows sit at 5).
MAX_EDIT_DEPTH = 5

#: What each POST route's body is, for the messages.
EXPECT = {"refine": '{"id": <primitive id>}', "edit": '{"primitives": [<primitive>, ...]}'}


class NonFinite(ValueError):
    """A NaN or infinity in a request body (Python's JSON reader accepts them)."""


def _no_constant(name: str):
    raise NonFinite(f"{name} is not a finite number (JSON has no NaN or Infinity)")


def nesting(body: bytes) -> int:
    """Deepest bracket nesting of a JSON text (brackets inside strings do not count)."""
    depth = deepest = 0
    in_string = escaped = False
    for ch in body.decode("utf-8", "replace"):
        if in_string:
            if escaped:
                escaped = False
            elif ch == "\\":
                escaped = True
            elif ch == '"':
                in_string = False
        elif ch == '"':
            in_string = True
        elif ch in "[{":
            depth += 1
            deepest = max(deepest, depth)
        elif ch in "]}":
            depth -= 1
    return deepest


def read_json(headers, rfile, action: str, limit: int, depth: int) -> tuple[object, str | None]:
    """The parsed JSON body of a POST to ``action``, or why it is refused.

    Its length (at most ``limit`` bytes), type and nesting (at most ``depth``) are
    checked before it is parsed; NaN and infinities, which Python's reader accepts, are
    refused.
    """
    expect = f"{action} expects a JSON body {EXPECT[action]}"
    try:
        length = int(headers.get("Content-Length", ""))
    except ValueError:
        return None, f"{expect}: Content-Length is missing"
    if length < 0:
        return None, f"{expect}: Content-Length {length} is invalid"
    if length > limit:
        return None, f"{expect}: body of {length} bytes is too large (at most {limit})"
    body = rfile.read(length)
    ctype = (headers.get("Content-Type") or "").split(";")[0].strip().lower()
    if ctype != "application/json":
        return None, f"{expect}: Content-Type must be application/json, not {ctype or 'missing'}"
    if nesting(body) > depth:
        return None, f"{expect}: the body is nested deeper than {depth} levels"
    try:
        return json.loads(body.decode("utf-8"), parse_constant=_no_constant), None
    except NonFinite as err:
        return None, f"{expect}: {err}"
    except ValueError:  # also UnicodeDecodeError
        return None, f"{expect}: the body is not valid JSON"
