"""The thesis's trial file, `.sky` (section 3.2: "Jointname / Data Points / Data"): reader and writer.

One file is one trial. It lists channels one after another; each channel is

    <channel name>            one line: a joint name of the robot, or `tactile`
    <count>                   one line: how many data points follow
    (<time>, <value>)         `count` lines, time [s] strictly increasing, value [rad]
                              (joints) or raw sensor counts (tactile)

Blank lines between channels are allowed. The thesis's files hold every joint of Leonardo's
arm subsystem and the tactile sensor as an extra "joint"; channels may have their own
sampling times (the suit at 120 Hz, the tactile sensor at about 60 Hz). Numbers are written
with Python's shortest round-trip representation, so writing and reading a trial is exact.

Malformed files (a count that is not a whole number, fewer data points than the count says, a
line that is not a `(time, value)` pair, times that do not increase, a channel named twice)
stop with one `InvalidInput` naming the file and line.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pipelines.io import write_text_atomic
from schemas.errors import InvalidInput, Problem, read_text

TACTILE_CHANNEL = "tactile"
_PAIR = re.compile(r"^\(\s*([^,\s]+)\s*,\s*([^,\s)]+)\s*\)$")


@dataclass
class SkyChannel:
    """One channel: sample times (n,) [s] and values (n,); line: where its name stands."""

    name: str
    t: np.ndarray
    values: np.ndarray
    line: int = 0


@dataclass
class SkyTrial:
    channels: list[SkyChannel]
    source: str = "<memory>"

    def channel(self, name: str) -> SkyChannel | None:
        return next((c for c in self.channels if c.name == name), None)

    @property
    def names(self) -> list[str]:
        return [c.name for c in self.channels]


def format_sky(trial: SkyTrial) -> str:
    lines: list[str] = []
    for c in trial.channels:
        if not c.name or c.name != c.name.strip() or "\n" in c.name or c.name.startswith("("):
            raise ValueError(f"channel name {c.name!r} cannot be written to a .sky file")
        lines += [c.name, str(len(c.t))]
        lines += [f"({float(t)!r}, {float(v)!r})" for t, v in zip(c.t, c.values)]
    return "\n".join(lines) + "\n"


def write_sky(path: Path, trial: SkyTrial) -> None:
    """Write `trial` (atomically: a temporary file, then a rename)."""
    write_text_atomic(format_sky(trial), path)


def read_sky(path: Path) -> SkyTrial:
    return parse_sky(read_text(path), str(path))


def parse_sky(text: str, source: str = "<text>") -> SkyTrial:
    lines = text.splitlines()
    n = 0
    channels: list[SkyChannel] = []

    def error(line_index: int, message: str) -> InvalidInput:
        return InvalidInput(Problem(f"{source}:{line_index + 1}", message))

    while True:
        while n < len(lines) and not lines[n].strip():
            n += 1
        if n >= len(lines):
            break
        name, name_at = lines[n].strip(), n
        if _PAIR.match(name):
            raise error(n, f"expected a channel name, found a data point {name!r} (more data points than the count says?)")
        if any(c.name == name for c in channels):
            raise error(n, f"channel '{name}' appears twice")
        n += 1
        if n >= len(lines):
            raise error(name_at, f"channel '{name}' has no count of data points (truncated file?)")
        count_text = lines[n].strip()
        if not count_text.isdigit():
            raise error(n, f"channel '{name}': the count of data points must be a whole number, found {count_text!r}")
        count = int(count_text)
        n += 1
        t, v = np.empty(count), np.empty(count)
        for k in range(count):
            if n >= len(lines) or not lines[n].strip():
                at = min(n, len(lines) - 1)
                raise error(at, f"channel '{name}' declares {count} data points, the data stops after {k} (truncated file?)")
            m = _PAIR.match(lines[n].strip())
            if m is None:
                raise error(n, f"channel '{name}', data point {k}: expected '(time, value)', found {lines[n].strip()[:60]!r}")
            try:
                t[k], v[k] = float(m.group(1)), float(m.group(2))
            except ValueError:
                raise error(n, f"channel '{name}', data point {k}: {lines[n].strip()!r} is not a pair of numbers") from None
            if not (math.isfinite(t[k]) and math.isfinite(v[k])):
                raise error(n, f"channel '{name}', data point {k}: time and value must be finite numbers")
            if k and t[k] <= t[k - 1]:
                raise error(n, f"channel '{name}', data point {k}: time {t[k]!r} s does not increase (previous {t[k - 1]!r} s)")
            n += 1
        channels.append(SkyChannel(name, t, v, name_at + 1))
    if not channels:
        raise InvalidInput(Problem(source, "holds no channel"))
    return SkyTrial(channels, source)
