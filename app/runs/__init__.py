"""The run service: queue, worker processes, SQLite store, event streaming."""
