"""The runtime observer (issue 5; not built yet).

This subpackage will hold the per-node estimators, Page-Hinkley change
detection and the beam Viterbi search of thesis chapter 6.  It must never
import ``featuregraph.compiler`` or ``featuregraph.projection``.
"""

__all__: list = []
