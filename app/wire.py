"""The ``/ws/live`` messages: built once per frame, sent as compact JSON text.

Skeletons go as flat lists of whole millimetres (45 numbers for 15 joints, ``null`` where a
joint is missing) and confidences as hundredths: about 0.6 kB per frame with the ghost,
small enough for ten clients at 30 fps on a loopback or a gym's Wi-Fi, and readable in the
browser's devtools. A source with colour images adds the camera's picture to a frame at most
ten times a second (``img``, a 320-pixel-wide JPEG in base64, ~10-20 kB). The schema is in
the README ("Live stream").
"""

from __future__ import annotations

import base64
import json
import math
from typing import Any

import numpy as np


def _flat(values: np.ndarray | None, factor: float, digits: int | None = None) -> list | None:
    if values is None:
        return None
    out = []
    for v in np.asarray(values, dtype=np.float64).ravel().tolist():
        if not math.isfinite(v):
            out.append(None)
        elif digits is None:
            out.append(round(v * factor))
        else:
            out.append(round(v * factor, digits))
    return out


def _number(value: float | None, digits: int = 1) -> float | None:
    return round(value, digits) if value is not None and math.isfinite(value) else None


def frame_message(frame: dict[str, Any]) -> str:
    """The worker's frame dict (numpy arrays) → the websocket's JSON text."""
    return json.dumps(
        {
            "type": "frame",
            "i": frame["index"],
            "t": round(frame["captured"], 4),
            "p": _flat(frame["positions"], 1000.0),
            "c": _flat(frame["confidence"], 1.0, 2),
            "g": _flat(frame.get("ghost"), 1000.0),
            "d": _flat(frame.get("deviation"), 100.0, 1),
            "a": [_number(frame.get("angle")), _number(frame.get("ghost_angle"))],
            "an": frame.get("angle_name"),
            "ph": _number(frame.get("phase"), 2),
            "ex": frame.get("exercise"),
            "n": frame["count"],
            **({"img": base64.b64encode(frame["jpeg"]).decode()} if frame.get("jpeg") else {}),
        },
        separators=(",", ":"),
    )


def event_message(event: dict[str, Any]) -> str:
    """A ``rep`` or ``status`` event (plain JSON values already) → JSON text."""
    return json.dumps(event, separators=(",", ":"))
