"""STATUSTEXT reassembly (MAVLink 2 ``id``/``chunk_seq``), I/O-free.

A text longer than 50 bytes arrives in chunks sharing a non-zero ``id``; the last chunk
is shorter than 50 bytes (an empty one if the text is a multiple of 50). ``feed``
returns (severity, text) once a text is complete; ``flush`` gives up on texts whose
chunks stopped coming ``timeout_s`` ago and returns what arrived.
"""

from __future__ import annotations

from pymavlink.dialects.v20 import ardupilotmega as mavlink2

Message = mavlink2.MAVLink_message
CHUNK_LEN = 50


def _text(msg: Message) -> str:
    text = msg.text
    if isinstance(text, bytes):
        text = text.decode("utf-8", errors="replace")
    return text.split("\x00", 1)[0]


class StatusTextAssembler:
    """Joins chunked STATUSTEXTs (see module doc); times are the caller's clock, s."""

    def __init__(self, timeout_s: float = 1.0) -> None:
        self.timeout_s = timeout_s
        self._parts: dict[tuple[int, int], tuple[int, dict[int, str], float]] = {}

    def feed(self, msg: Message, now_s: float) -> tuple[int, str] | None:
        """One STATUSTEXT; (severity, whole text) when a text is complete."""
        text = _text(msg)
        chunk_id = getattr(msg, "id", 0) or 0
        raw_len = len(msg.text.encode() if isinstance(msg.text, str) else msg.text)
        if chunk_id == 0:
            return msg.severity, text
        key = (msg.get_srcSystem(), chunk_id)
        severity, parts, _t = self._parts.get(key, (msg.severity, {}, now_s))
        parts[getattr(msg, "chunk_seq", 0)] = text
        if raw_len < CHUNK_LEN or len(text) < CHUNK_LEN:
            self._parts.pop(key, None)
            return severity, "".join(parts[k] for k in sorted(parts))
        self._parts[key] = (severity, parts, now_s)
        return None

    def flush(self, now_s: float) -> list[tuple[int, str]]:
        """Texts whose last chunk never came (after ``timeout_s``)."""
        out = []
        for key, (severity, parts, t) in list(self._parts.items()):
            if now_s - t >= self.timeout_s:
                del self._parts[key]
                out.append((severity, "".join(parts[k] for k in sorted(parts))))
        return out
