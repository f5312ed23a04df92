"""The four densities of the entrapment model fitted on simulated data (:data:`detector.model.SIM_MODEL`).

The paper's four scenarios (``flat``, ``rocky``, ``high_centered`` and
``jiggling``) recorded from PyBullet and labelled by the ground-truth
criterion; see :mod:`rescue_env.data.fitting` for the labelling and the
held-out evaluation. Densities of the divergence ``Q`` (weighted with the
authors' R = diag(1, 0.05), so in m/s for a linear error) and of the measured
speed ``|v_m|`` (m/s); parameters are means and variances.

The values are the "preset literal" output of the command below, copied
verbatim: rerun it and replace them after changing the rover, its sensors or
the scenarios.
"""

from __future__ import annotations

from detector.distributions import Gaussian, HalfGaussian

# rover-rescue detect fit --eval-seeds 12   (seeds 0-3 per scenario; held out 1000-1011)
DIVERGED = Gaussian(0.23918345738664298, 0.0016126019351809942)
CONSISTENT = HalfGaussian(0.0009653722572124538)
MOVING = Gaussian(0.2439824688226908, 0.0014264236768824787)
STOPPED = HalfGaussian(0.0004305913010736657)
