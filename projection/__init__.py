"""Monte-Carlo forward projection (thesis §4.3, §5.3.2-5.3.5, Def. 5.2-5.4).

:mod:`featuregraph.projection.damper`: planar generalized-damper rollouts in
pymunk with friction, pose uncertainty and the command cone;
:mod:`featuregraph.projection.forward`: rollouts labelled with feature nodes,
counted into action edges with Wilson intervals under a stopping rule.
"""

__all__: list = []
