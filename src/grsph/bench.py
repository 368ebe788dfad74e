"""Benchmarks (written in bench.py)."""
from pathlib import Path
def main(out: Path) -> None:
    raise NotImplementedError
