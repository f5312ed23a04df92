"""The entrapment model fitted on simulated data: the paper's four scenarios recorded from PyBullet.

Produced by ``rover-rescue detect fit --eval-seeds 12`` (seeds 0-3 of
``flat``, ``rocky``, ``high_centered`` and ``jiggling`` for fitting, the
default; see :mod:`rescue_env.data.fitting` for the labelling and the held-out
evaluation), with the authors' weight R = diag(1, 0.05), after the recorder
settled its rovers one physics step at a time (``recording.SETTLE_CHECK_STEPS``
= 1, so a log starts 9 steps earlier than with the former 10-step chunks):
the hazards of ae85f0e/0c187d6 (ledge and sand hollow), the 0.2 m levelled
heightfield of d52a28a, and rovers reset at rest on their wheels (0a6f554)
instead of dropped in. The values are the command's "preset literal" output,
copied verbatim; rerun it after changing the rover, its sensors or the
scenarios. The fit was run on an Intel Xeon; on an AMD EPYC the same
command prints values that differ in the fourth digit (numpy's SIMD kernels
differ in their last bits by CPU, and a recording amplifies that) with the
same held-out evaluation.

Against the paper's AutoKrawler model (variances):

* ``Q | diverged`` centres on the nominal speed (0.239, not 0.426): the
  simulated drive holds the commanded wheel speed when the wheels lose their
  load, so a stuck rover's odometry still reads about 0.25 m/s. The paper's
  larger value suggests the AutoKrawler's wheels spun up when unloaded; with
  its model a simulated entrapment (Q about 0.24) stays below the Q at which
  "diverged" becomes the likelier class (0.283), and is never flagged.
* ``Q | consistent`` is 44 times narrower (0.00097 against 0.043: the
  simulated tracker and encoders are cleaner than the field data), and
  ``|v_m| | moving`` is a narrow peak at the commanded 0.25 m/s (variance
  0.0014 against 0.022).
* ``|v_m| | stopped`` is wider (0.00043 against 0.00014): it includes the
  shuffling of a rover stuck in the sand trap.

On the held-out seeds 1000-1011 of every scenario (48 recordings, 24
entrapments, 14.8 minutes of nominal driving) this model flags all 24
entrapments, median 0.50 s after the onset (95th percentile 0.55 s; 0.48 s
on the ridge, 0.53 s in the sand trap: the alarm's 0.5 s hold), with no
false alarm; AUC 0.994, Brier score 0.016 in the default (hmm) filter. The
paper's and the authors' models flag none (AUC 0.987 and 0.986).
"""

from __future__ import annotations

from detector.distributions import Gaussian, HalfGaussian

# rover-rescue detect fit --eval-seeds 12   (seeds 0-3 per scenario; held out 1000-1011)
DIVERGED = Gaussian(0.23918345738664298, 0.0016126019351809942)
CONSISTENT = HalfGaussian(0.0009653722572124538)
MOVING = Gaussian(0.2439824688226908, 0.0014264236768824787)
STOPPED = HalfGaussian(0.0004305913010736657)
