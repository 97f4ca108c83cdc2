"""Monte-Carlo forward projection and back-projection (issue 4; not built yet).

This subpackage will hold the pymunk simulation of generalized-damper control
with friction and pose uncertainty (thesis §4.3, §5.3.2, Def. 5.2-5.4).  It is
empty in this release; importing it is harmless.
"""

__all__: list = []
