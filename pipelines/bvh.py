"""BVH (Biovision Hierarchy), the motion-capture exchange format: reader and writer.

A BVH file holds a HIERARCHY (one ROOT, nested JOINTs and End Sites, each with an OFFSET and
a CHANNELS line naming its degrees of freedom in order) and a MOTION block ("Frames: N",
"Frame Time: dt" [s], then one line of values per frame, in the channels' order). Rotation
channels are degrees; a joint's local rotation is the product of its rotation channels in the
order listed ("Zrotation Xrotation Yrotation" is R_Z R_X R_Y, any of the six orders, and
different joints may use different orders); positions are in the file's length unit.

Malformed files (a truncated motion block, a CHANNELS count that disagrees with the names that
follow, a frame line with the wrong number of values, a value that is not a number) stop with
one `InvalidInput` naming the file and line.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from pipelines.io import write_text_atomic
from pipelines.rotations import axis_rotation, matrix_to_euler
from schemas.errors import InvalidInput, Problem, read_text

ROTATION_CHANNELS = {"Xrotation": 0, "Yrotation": 1, "Zrotation": 2}
POSITION_CHANNELS = {"Xposition": 0, "Yposition": 1, "Zposition": 2}
_UNIT = np.eye(3)


@dataclass
class BvhJoint:
    """One joint of the hierarchy. parent: index of the parent joint (-1 for the root);
    offset (3,): from the parent, in the parent's frame; end_site: the End Site offset, if any;
    line: where the joint is declared."""

    name: str
    parent: int
    offset: np.ndarray
    channels: tuple[str, ...]
    line: int = 0
    end_site: np.ndarray | None = None

    @property
    def rotation_order(self) -> str:
        """The rotation channels' axes in order, e.g. 'ZXY'."""
        return "".join(c[0] for c in self.channels if c in ROTATION_CHANNELS)


@dataclass
class Bvh:
    """A parsed BVH file. motion: (frames, channels) as in the file (degrees, file units)."""

    joints: list[BvhJoint]
    frame_time: float
    motion: np.ndarray
    source: str = "<memory>"
    _start: list[int] = field(default_factory=list, repr=False)

    def __post_init__(self) -> None:
        self._start = list(np.cumsum([0] + [len(j.channels) for j in self.joints])[:-1])

    @property
    def names(self) -> list[str]:
        return [j.name for j in self.joints]

    @property
    def n_frames(self) -> int:
        return len(self.motion)

    def channel_values(self, joint: int) -> np.ndarray:
        s = self._start[joint]
        return self.motion[:, s : s + len(self.joints[joint].channels)]

    def local_rotations(self) -> dict[str, np.ndarray]:
        """Each joint's rotation relative to its parent, (frames, 3, 3)."""
        out = {}
        for i, j in enumerate(self.joints):
            values = np.radians(self.channel_values(i))
            R = np.broadcast_to(_UNIT, (self.n_frames, 3, 3)).copy()
            for c, name in enumerate(j.channels):
                if name in ROTATION_CHANNELS:
                    R = R @ axis_rotation(_UNIT[ROTATION_CHANNELS[name]], values[:, c])
            out[j.name] = R
        return out

    def global_rotations(self) -> dict[str, np.ndarray]:
        """Each joint's orientation in the file's world frame, (frames, 3, 3)."""
        local = self.local_rotations()
        out: dict[str, np.ndarray] = {}
        for j in self.joints:
            out[j.name] = local[j.name] if j.parent < 0 else out[self.joints[j.parent].name] @ local[j.name]
        return out

    def root_position(self) -> np.ndarray:
        """(frames, 3): the root's offset plus its position channels."""
        root = self.joints[0]
        p = np.tile(root.offset, (self.n_frames, 1))
        values = self.channel_values(0)
        for c, name in enumerate(root.channels):
            if name in POSITION_CHANNELS:
                p[:, POSITION_CHANNELS[name]] = root.offset[POSITION_CHANNELS[name]] + values[:, c]
        return p


def from_rotations(
    joints: list[BvhJoint], local: dict[str, np.ndarray], frame_time: float, root_position: np.ndarray | None = None
) -> Bvh:
    """A Bvh whose motion reproduces the local rotations (frames, 3, 3) per joint (identity where
    missing), each written as Euler angles in that joint's channel order, continuous in time."""
    n = len(next(iter(local.values())))
    columns = []
    for j in joints:
        order = j.rotation_order
        if len(order) != 3 or len(set(order)) != 3:
            raise ValueError(f"joint {j.name}: writing needs three distinct rotation channels, has {j.channels}")
        R = local.get(j.name, np.broadcast_to(_UNIT, (n, 3, 3)))
        euler = np.degrees(matrix_to_euler(R, order))
        values = np.zeros((n, len(j.channels)))
        k = 0
        for c, name in enumerate(j.channels):
            if name in ROTATION_CHANNELS:
                values[:, c] = euler[:, k]
                k += 1
            elif name in POSITION_CHANNELS and j.parent < 0 and root_position is not None:
                axis = POSITION_CHANNELS[name]
                values[:, c] = root_position[:, axis] - j.offset[axis]
        columns.append(values)
    return Bvh(joints, frame_time, np.concatenate(columns, axis=1))


def write_bvh(path: Path, bvh: Bvh, digits: int = 8) -> None:
    """Write `bvh` as a BVH file (tabs, one frame a line, `digits` decimals)."""
    lines = ["HIERARCHY"]
    children: dict[int, list[int]] = {}
    for i, j in enumerate(bvh.joints):
        children.setdefault(j.parent, []).append(i)

    def fmt(v: np.ndarray) -> str:
        return " ".join(f"{x:.{digits}f}" for x in v)

    def emit(i: int, depth: int) -> None:
        j, pad = bvh.joints[i], "\t" * depth
        lines.append(f"{pad}{'ROOT' if j.parent < 0 else 'JOINT'} {j.name}")
        lines.append(pad + "{")
        lines.append(f"{pad}\tOFFSET {fmt(j.offset)}")
        lines.append(f"{pad}\tCHANNELS {len(j.channels)} {' '.join(j.channels)}")
        for c in children.get(i, []):
            emit(c, depth + 1)
        if j.end_site is not None:
            lines.extend([f"{pad}\tEnd Site", f"{pad}\t{{", f"{pad}\t\tOFFSET {fmt(j.end_site)}", f"{pad}\t}}"])
        lines.append(pad + "}")

    if len(children.get(-1, [])) != 1:
        raise ValueError("a BVH file needs exactly one root joint")
    emit(children[-1][0], 0)
    lines += ["MOTION", f"Frames: {bvh.n_frames}", f"Frame Time: {bvh.frame_time:.10g}"]
    lines += [fmt(row) for row in bvh.motion]
    write_text_atomic("\n".join(lines) + "\n", path)


class _Tokens:
    """Whitespace-separated tokens of the hierarchy, each with its line number."""

    def __init__(self, source: str, lines: list[str]):
        self.source = source
        self.items: list[tuple[str, int]] = []
        for n, line in enumerate(lines, start=1):
            self.items += [(tok, n) for tok in line.split()]
        self.pos = 0

    def error(self, message: str, line: int | None = None) -> InvalidInput:
        if line is None:
            line = self.items[min(self.pos, len(self.items) - 1)][1] if self.items else 1
        return InvalidInput(Problem(f"{self.source}:{line}", message))

    def next(self, what: str) -> tuple[str, int]:
        if self.pos >= len(self.items):
            raise self.error(f"the file ends where {what} was expected")
        tok = self.items[self.pos]
        self.pos += 1
        return tok

    def expect(self, word: str) -> int:
        tok, line = self.next(f"'{word}'")
        if tok != word:
            raise self.error(f"expected '{word}', found '{tok}'", line)
        return line

    def number(self, what: str) -> float:
        tok, line = self.next(what)
        try:
            value = float(tok)
        except ValueError:
            raise self.error(f"{what} must be a number, found '{tok}'", line) from None
        if not math.isfinite(value):
            raise self.error(f"{what} is {tok}, not a finite number", line)
        return value

    def peek(self) -> str | None:
        return self.items[self.pos][0] if self.pos < len(self.items) else None


def read_bvh(path: Path) -> Bvh:
    """Parse a BVH file (see the module docstring for what is checked)."""
    return parse_bvh(read_text(path), str(path))


def parse_bvh(text: str, source: str = "<text>") -> Bvh:
    lines = text.splitlines()
    motion_at = next((n for n, line in enumerate(lines) if line.strip() == "MOTION"), None)
    if motion_at is None:
        line = len(lines)
        raise InvalidInput(Problem(f"{source}:{line}", "has no MOTION line: the motion block is missing (truncated file?)"))
    tokens = _Tokens(source, lines[:motion_at])
    if tokens.peek() != "HIERARCHY":
        raise tokens.error(f"a BVH file starts with HIERARCHY, found '{tokens.peek()}'", 1)
    tokens.next("HIERARCHY")
    joints: list[BvhJoint] = []
    word, line = tokens.next("ROOT")
    if word != "ROOT":
        raise tokens.error(f"expected 'ROOT', found '{word}'", line)
    _parse_joint(tokens, joints, parent=-1, line=line)
    if tokens.peek() is not None:
        tok, line = tokens.next("end of hierarchy")
        message = "only one ROOT is supported" if tok == "ROOT" else f"unexpected '{tok}' after the root joint's closing brace"
        raise tokens.error(message, line)
    n_channels = sum(len(j.channels) for j in joints)
    frames, frame_time, first = _motion_header(lines, motion_at, source)
    values = []
    for n in range(first, len(lines)):
        raw = lines[n].split()
        if not raw:
            continue
        if len(values) == frames:
            raise InvalidInput(Problem(f"{source}:{n + 1}", f"holds more frame lines than the {frames} that 'Frames:' declares"))
        if len(raw) != n_channels:
            raise InvalidInput(
                Problem(
                    f"{source}:{n + 1}",
                    f"frame {len(values)} holds {len(raw)} values, the hierarchy declares {n_channels} channels",
                )
            )
        try:
            row = [float(v) for v in raw]
        except ValueError:
            bad = next(v for v in raw if not _is_number(v))
            raise InvalidInput(Problem(f"{source}:{n + 1}", f"frame {len(values)}: '{bad}' is not a number")) from None
        if not all(math.isfinite(v) for v in row):
            raise InvalidInput(Problem(f"{source}:{n + 1}", f"frame {len(values)} holds a value that is not finite"))
        values.append(row)
    if len(values) < frames:
        raise InvalidInput(
            Problem(
                f"{source}:{len(lines)}",
                f"the motion block is truncated: 'Frames:' declares {frames} frames, the file ends after {len(values)}",
            )
        )
    return Bvh(joints, frame_time, np.array(values, dtype=float).reshape(frames, n_channels), source)


def _is_number(v: str) -> bool:
    try:
        float(v)
        return True
    except ValueError:
        return False


def _parse_joint(tokens: _Tokens, joints: list[BvhJoint], parent: int, line: int) -> None:
    name, _ = tokens.next("a joint name")
    if any(j.name == name for j in joints):
        raise tokens.error(f"joint name '{name}' is used twice", line)
    tokens.expect("{")
    tokens.expect("OFFSET")
    offset = np.array([tokens.number(f"OFFSET of {name}") for _ in range(3)])
    tokens.expect("CHANNELS")
    count_tok, count_line = tokens.next("the channel count")
    if not count_tok.isdigit():
        raise tokens.error(f"CHANNELS of {name} must start with a count, found '{count_tok}'", count_line)
    count = int(count_tok)
    channels = []
    for k in range(count):
        tok, tok_line = tokens.next("a channel name")
        if tok not in ROTATION_CHANNELS and tok not in POSITION_CHANNELS:
            raise tokens.error(
                f"CHANNELS {count} of {name} names {k} channels, then '{tok}' "
                f"(channel names are {sorted(ROTATION_CHANNELS) + sorted(POSITION_CHANNELS)})",
                tok_line,
            )
        channels.append(tok)
    if tokens.peek() in ROTATION_CHANNELS or tokens.peek() in POSITION_CHANNELS:
        raise tokens.error(f"CHANNELS {count} of {name} is followed by more than {count} channel names", count_line)
    orders = [c for c in channels if c in ROTATION_CHANNELS]
    if len(set(orders)) != len(orders):
        raise tokens.error(f"joint {name} repeats a rotation channel: {channels}", count_line)
    index = len(joints)
    joints.append(BvhJoint(name, parent, offset, tuple(channels), line))
    while True:
        tok, tok_line = tokens.next(f"'}}' closing joint {name}")
        if tok == "}":
            return
        if tok == "JOINT":
            _parse_joint(tokens, joints, index, tok_line)
        elif tok == "End":
            tokens.expect("Site")
            tokens.expect("{")
            tokens.expect("OFFSET")
            joints[index].end_site = np.array([tokens.number(f"End Site OFFSET of {name}") for _ in range(3)])
            tokens.expect("}")
        else:
            raise tokens.error(f"expected JOINT, End Site or '}}' inside joint {name}, found '{tok}'", tok_line)


def _motion_header(lines: list[str], motion_at: int, source: str) -> tuple[int, float, int]:
    """(frames, frame_time, index of the first frame line)."""
    rest = [(n, lines[n].strip()) for n in range(motion_at + 1, len(lines)) if lines[n].strip()]
    if len(rest) < 2:
        raise InvalidInput(Problem(f"{source}:{len(lines)}", "the motion block is truncated: 'Frames:' and 'Frame Time:' lines are missing"))
    frames = _header_value(source, rest[0], "Frames:", int, "a whole number", "after MOTION")
    if frames < 1:
        raise InvalidInput(Problem(f"{source}:{rest[0][0] + 1}", f"declares {frames} frames; a recording needs at least one"))
    frame_time = _header_value(source, rest[1], "Frame Time:", float, "a number of seconds", "after 'Frames:'")
    if not (math.isfinite(frame_time) and frame_time > 0):
        raise InvalidInput(Problem(f"{source}:{rest[1][0] + 1}", f"'Frame Time:' must be a positive number of seconds, found {frame_time}"))
    return frames, frame_time, rest[1][0] + 1


def _header_value(source: str, numbered: tuple[int, str], label: str, parse, kind: str, where: str):
    """The value of a motion-block header line such as 'Frames: 240'."""
    n, line = numbered
    if not line.startswith(label):
        raise InvalidInput(Problem(f"{source}:{n + 1}", f"expected '{label} {kind}' {where}, found '{line[:40]}'"))
    try:
        return parse(line.split(":", 1)[1])
    except ValueError:
        raise InvalidInput(Problem(f"{source}:{n + 1}", f"'{label}' must be {kind}, found '{line}'")) from None
