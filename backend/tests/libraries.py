"""Libraries that tests share (they live in the package, for the benchmarks too)."""

from natprog.systems.examples import EXPLOSIVE_ITEMS, explosive_library, taught_library

__all__ = ["EXPLOSIVE_ITEMS", "explosive_library", "taught_library"]
