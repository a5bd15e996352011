"""One exception base for the project. Every error carries the data needed to debug it.

Exit statuses of the command-line entry points:
- 2: bad input (a dataset or artifact that breaks its contract, a bad parameter);
- 3: a plan was produced but some of its frames are unreachable.
"""

from __future__ import annotations

from dataclasses import dataclass

EXIT_BAD_INPUT = 2
EXIT_UNREACHABLE = 3


@dataclass(frozen=True)
class Problem:
    """One violation of a contract: where it is and what is wrong.

    file: the path of the offending file (or folder), as given by the user.
    message: what was expected, what was found, and how to fix it.
    demo: the episode index of the demo, when the problem belongs to one demo.
    feature: the feature or column name, when the problem belongs to one.
    """

    file: str
    message: str
    demo: int | None = None
    feature: str | None = None

    def __str__(self) -> str:
        parts = [self.file] if self.file else []
        if self.demo is not None:
            parts.append(f"demo {self.demo}")
        if self.feature is not None:
            parts.append(f"feature '{self.feature}'")
        return ": ".join([*parts, self.message])  # no location (a parameter): the message alone


class SkillError(Exception):
    """Base class of every error this project raises on purpose."""

    exit_status = EXIT_BAD_INPUT


class InvalidInput(SkillError):
    """Input that breaks a contract. Holds every problem found, not only the first."""

    def __init__(self, problems: list[Problem] | Problem | str):
        if isinstance(problems, (Problem, str)):
            problems = [problems]
        self.problems = [p if isinstance(p, Problem) else Problem(file="", message=p) for p in problems]
        super().__init__("\n".join(str(p) for p in self.problems))


class InvalidDataset(InvalidInput):
    """A demo dataset that breaks the contract of SPEC.md section 1."""


class InvalidParameter(InvalidInput):
    """A parameter value outside its allowed set or interval."""


def bad_parameter(owner: str, name: str, value, want: str) -> InvalidParameter:
    """The one message for a parameter outside its allowed set: which parameter of which stage,
    what it must be and what it got."""
    return InvalidParameter(f"the '{name}' parameter of {owner} must be {want}. Got {value!r} instead.")


def read_text(path) -> str:
    """The text of a user's input file, or one InvalidInput naming it (never a traceback)."""
    from pathlib import Path

    try:
        return Path(path).read_text(errors="replace")
    except OSError as exc:
        raise InvalidInput(Problem(str(path), f"cannot be read ({exc.strerror or exc})")) from None


def run_cli(action, target: str = "") -> int:
    """Run a command-line entry point's `action()` (returning its exit status): an error of
    ours becomes one `error: ...` line per problem on stderr and its exit status, an OSError
    one line naming the file (or `target`) and exit status 2; never a traceback."""
    import sys

    try:
        return action()
    except SkillError as exc:
        for line in str(exc).splitlines() or [type(exc).__name__]:
            print(f"error: {line}", file=sys.stderr)
        return exc.exit_status
    except OSError as exc:
        print(f"error: {exc.filename or target}: {exc.strerror or exc} (is the output folder writable?)", file=sys.stderr)
        return EXIT_BAD_INPUT
