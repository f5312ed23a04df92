"""The entrapment model fitted on simulated data: the paper's four scenarios recorded from PyBullet.

Produced by ``rover-rescue detect fit`` with its defaults (seeds 0-3 of
``flat``, ``rocky``, ``high_centered`` and ``jiggling`` for fitting; see
:mod:`rescue_env.fitting` for the labelling and the held-out evaluation),
with the authors' weight R = diag(1, 0.05). The values are the command's
"preset literal" output, copied verbatim; rerun it after changing the rover,
its sensors or the scenarios.

Against the paper's AutoKrawler model (variances):

* ``Q | diverged`` centres on the nominal speed (0.24, not 0.43): the
  simulated drive holds the commanded wheel speed when the wheels lose their
  load, so a stuck rover's odometry still reads about 0.25 m/s. The paper's
  larger value suggests the AutoKrawler's wheels spun up when unloaded; with
  its model a simulated entrapment (Q about 0.24) stays below the Q at which
  "diverged" becomes the likelier class (0.28), and is never flagged.
* ``Q | consistent`` is twenty times narrower (the simulated tracker and
  encoders are cleaner than the field data), and ``|v_m| | moving`` is a
  narrow peak at the commanded 0.25 m/s.
* ``|v_m| | stopped`` is wider (0.0005 against 0.00014): it includes the
  shuffling of a rover stuck in the sand trap.

On the held-out seeds this model flags all 8 entrapments (about 0.5 s after
the onset on the ridge, i.e. the alarm's 0.5 s hold; 3-4 s in the sand trap,
where the rover bounces off the back wall at ~0.1 m/s for a few seconds after
the criterion first holds) with no false alarm in 5.1 minutes of nominal
driving; the paper's and the authors' models flag none.
"""

from __future__ import annotations

from detector.distributions import Gaussian, HalfGaussian

# rover-rescue detect fit   (seeds 0-3 per scenario; held out 1000-1003)
DIVERGED = Gaussian(0.2408254739884879, 0.0029562501082636247)
CONSISTENT = HalfGaussian(0.0008422975149069915)
MOVING = Gaussian(0.23681685989919787, 0.002605927648903383)
STOPPED = HalfGaussian(0.0005196355996173784)
