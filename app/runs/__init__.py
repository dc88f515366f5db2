"""The run service: queue, worker processes, SQLite store, event streaming."""

__all__: list[str] = []  # nothing re-exported: import the modules themselves
