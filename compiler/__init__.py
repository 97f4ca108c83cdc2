"""The compiler: world -> C-space manifolds -> feature graph JSON, and the CLI."""

__all__: list = []
