"""What a force and position sensor can see: the thresholds shared by the
simulated truth (:mod:`featuregraph.projection.labels`) and the estimators
(:mod:`featuregraph.runtime.constraint_mle`).

A contact is *in force* when it pushes; a sensor only sees a push above its
noise, so a contact whose normal force is below :data:`PUSH_SIGMAS` standard
deviations of the force noise is no evidence of contact (thesis §8.1: a
constraint is recognised by its force as much as by its motion; the unilateral
contact's normal force is positive).  The same number decides the simulated
truth's contact set and the degree-of-constraint test's admissible hypotheses,
so the truth asks of the observer only what the sensor shows.  Likewise a body
is seen to move only when its velocity is :data:`MOTION_SIGMAS` standard
deviations of the velocity noise from rest (§9.1.1's fixed/moving models).
"""

from __future__ import annotations

__all__ = ["PUSH_SIGMAS", "MOTION_SIGMAS"]

#: A push below this many force-noise standard deviations is not seen.
PUSH_SIGMAS = 3.0
#: A velocity below this many velocity-noise standard deviations is rest.
MOTION_SIGMAS = 3.0
