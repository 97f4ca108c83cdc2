"""What a force and position sensor can see: the thresholds shared by the
simulated truth (:mod:`featuregraph.projection.observable`) and the estimators
(:mod:`featuregraph.runtime.constraint_mle`).

* A body is seen to move only when its velocity is :data:`MOTION_SIGMAS`
  standard deviations of the velocity noise from rest (§9.1.1's fixed and
  moving velocity models cross there, sample by sample: the simulated truth's
  fixed/moving label uses it).
* A block of samples shows a constraint only if its mean force in the
  constraint's normal space is :data:`PUSH_SIGMAS` force sigmas: a unilateral
  contact pushes (thesis §8.1), so a free-space block whose path happens to be
  planar is no unloaded contact (the §8.2 degree-of-constraint test).
"""

from __future__ import annotations

__all__ = ["PUSH_SIGMAS", "MOTION_SIGMAS"]

#: A block's mean push below this many force-noise standard deviations is no contact.
PUSH_SIGMAS = 3.0
#: A velocity below this many velocity-noise standard deviations is rest.
MOTION_SIGMAS = 3.0
