"""Monte-Carlo forward projection (thesis §4.3, §5.3.2-5.3.5, Def. 5.2-5.4).

So far: :mod:`featuregraph.projection.damper`, planar generalized-damper
rollouts in pymunk with friction, pose uncertainty and the command cone.  The
action edges they will give ``featuregraph compile`` are issue 4's next step.
"""

__all__: list = []
