"""``--allow-sysid``: which MAVLink system ids the vehicle hears.

A message from a system id outside the list is ignored where it arrives (``udp.UdpEndpoint``):
not handled, not answered, and its sender does not become a peer of the link. Each ignored
message is counted per (link, system id); the first one of a system id is reported once
(``on_first``: the console line and a STATUSTEXT, ``autopilot.app.cli``).
"""
from __future__ import annotations

from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field

SYSID_MIN, SYSID_MAX = 1, 255  # MAVLink system ids (0 is the broadcast target, never a sender)
FLAG = "--allow-sysid"


def parse_sysids(text: str) -> frozenset[int]:
    """The system ids of a comma-separated LIST such as ``255,245``; ValueError naming the flag
    for anything else (an empty entry, a non-integer, an id outside 1..255)."""
    ids = []
    for part in text.split(","):
        part = part.strip()
        if not part.isdigit() or not SYSID_MIN <= int(part) <= SYSID_MAX:
            raise ValueError(f"{FLAG} {text!r}: give system ids {SYSID_MIN}..{SYSID_MAX}, comma-separated "
                             f"(e.g. 255,245)")
        ids.append(int(part))
    return frozenset(ids)


def ignoring_text(sysid: int) -> str:
    """What the vehicle says (once) about a system id it ignores (fits a STATUSTEXT's 50 bytes)."""
    return f"ignoring system {sysid} (not in {FLAG})"


@dataclass
class SysidPolicy:
    """``allowed``: the system ids heard (None: any). ``on_first(sysid)`` runs at the first ignored
    message of each system id; ``ignored`` counts them per (link id, system id)."""
    allowed: frozenset[int] | None = None
    on_first: Callable[[int], None] | None = None
    ignored: Counter[tuple[int, int]] = field(default_factory=Counter)

    def admits(self, link: int, sysid: int) -> bool:
        """Whether a message from sysid on link is heard (an ignored one is counted)."""
        if self.allowed is None or sysid in self.allowed:
            return True
        first = not any(s == sysid for _, s in self.ignored)
        self.ignored[(link, sysid)] += 1
        if first and self.on_first is not None:
            self.on_first(sysid)
        return False
