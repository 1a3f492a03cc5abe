"""The version of the model's dynamics: what a trial's outcome is, given its point and seed.

A stored row is only as good as the dynamics that computed it. Every change
that alters the outcome or the draws of any trial of an existing point (a
reading of MODEL.md revised, a bug fixed in a step, a rule drawing in another
order) raises :data:`DYNAMICS_VERSION` by one, in the same commit. Rows record
the version that computed them; the results store keys every point by it and
never reuses a row of another version (the point is computed again and stored
beside the old row, which stays readable).

The version is part of a row's identity in the store, never of a point's seed
material (:func:`weaverbots.rng.point_seed`): raising it changes no point's
seed, so the trials a new version shares with the old draw from the same
streams. Adding a parameter, a rule or a layout changes no existing trial
(MODEL.md section 10) and does not raise it.
"""

from __future__ import annotations

#: The current version. 1: the dynamics of MODEL.md as first frozen; every store
#: written before versions were recorded holds rows of version 1.
DYNAMICS_VERSION = 1
