"""The one way benchmarks print: a table of (benchmark, measured, goal or baseline) rows."""

from __future__ import annotations


def print_table(rows: list[tuple[str, str, str]], title: str | None = None) -> None:
    if title:
        print(f"\n== {title}")
    if not rows:
        print("(nothing measured)")
        return
    width = max(len(r[0]) for r in rows)
    mwidth = max(len(r[1]) for r in rows)
    print(f"{'benchmark'.ljust(width)}  {'measured'.ljust(mwidth)}  goal / baseline")
    for name, measured, goal in rows:
        print(f"{name.ljust(width)}  {measured.ljust(mwidth)}  {goal}", flush=True)
