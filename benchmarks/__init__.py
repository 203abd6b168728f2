"""tsctl's benchmarks (a source checkout only, not in the wheel): ``python -m benchmarks``."""
