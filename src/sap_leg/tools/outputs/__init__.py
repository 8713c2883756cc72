"""What a run leaves: metrics.json, figures, the HTML report, the table of several runs."""

__all__: list[str] = []
