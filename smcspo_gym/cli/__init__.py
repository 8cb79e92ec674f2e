"""Command-line entry points: ``smcspo-eval``, ``smcspo-train`` and ``smcspo-bench``.

Each module here parses arguments only and calls into the package's logic.
"""
