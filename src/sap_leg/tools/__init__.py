"""Command-line tools of the SAP leg stack (``sapleg``)."""

__all__: list[str] = []
