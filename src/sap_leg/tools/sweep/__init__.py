"""Many reference runs: sweeps on Dask and their maps; the robustness table."""

__all__: list[str] = []
