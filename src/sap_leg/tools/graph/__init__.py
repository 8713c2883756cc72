"""Reading scripts/launch_graph.sh: its output lines and the summary of a graph run's logs."""

__all__: list[str] = []
