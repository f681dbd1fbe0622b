"""Process-level helpers used by everything else: one-line errors, signals that keep finished points, atomic
writes, sizes before allocation, progress, timings and installed versions."""
