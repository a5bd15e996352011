"""Benchmarks (`make bench`): each figure printed beside its goal or baseline, in one run."""
