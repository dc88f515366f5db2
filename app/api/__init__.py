"""REST routers, one module per area."""

__all__: list[str] = []  # nothing re-exported: import the modules themselves
