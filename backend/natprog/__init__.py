"""Natural Programming Studio: CraftLite, the DP/DS/NP systems and their planner.

The core packages (`craftlite`, `systems`, `planning`) are pure Python with no web,
database or machine-learning imports, so they can be read, tested and benchmarked alone.
"""
