"""Benchmarks, run as ``sapleg bench NAME [ARGS]`` (scripts/bench_*.sh): each prints its figures."""

__all__: list[str] = []
