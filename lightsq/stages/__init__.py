"""Stage nodes: thin adapters from pipeline artifacts to the geometry core."""
