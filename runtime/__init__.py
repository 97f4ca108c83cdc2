"""The runtime: graph files and the observer (thesis chapter 6, §7.1, §8.1.1, §9.1).

* :mod:`.graphio` reads graph files, :mod:`.exports` writes them for other tools;
* :mod:`.signals` conditions raw force and position samples (§7.1);
* :mod:`.kalman` square-root Kalman filters for the temporal models (App. A.2);
* :mod:`.models` the constraint, velocity and high-frequency models, one class
  per kind (their residuals, likelihoods and graph-file checks);
* :mod:`.components` the contact components of a constraint model, one class
  per ``type``;
* :mod:`.estimators` a node's estimator: one model of each kind;
* :mod:`.checks` predicates for graph files' values;
* :mod:`.changedetect` Page-Hinkley change detection (§6.3.1);
* :mod:`.observer` the beam Viterbi path search (§6.4);
* :mod:`.tracefile` the :class:`~.tracefile.Trace` and its CSV file, checked and
  read in blocks;
* :mod:`.observed` the observer's CSV output, written as the observer runs, and
  ``observe_file`` (a trace file streamed through the observer);
* :mod:`.traces` reading a whole trace and observing it in memory.

It never imports ``featuregraph.compiler`` or ``featuregraph.projection``, so an
observer ships without pymunk.
"""

__all__: list = []
