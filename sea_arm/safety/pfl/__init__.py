"""ISO/TS 15066 power and force limiting (PFL) of the arm: what the SEA's spring buys.

What this folder owns, bottom up:

- :mod:`.body_model`: the ISO/TS 15066 Annex A body regions (force and pressure limits,
  effective spring constant and mass) and the formulas :math:`\\mu`, :math:`E = F^2/2K`,
  :math:`v_{rel,max} = F/\\sqrt{\\mu K}`;
- :mod:`.effective_mass`: the robot's effective mass at a contact point along a direction, from
  Pinocchio, with the springs decoupling the motor side, with the springs locked, and as the
  rigid baseline is simulated;
- :mod:`.surface`: the outer points of the arm's links, where a contact happens first;
- :mod:`.gesture`: permissible vs actual speed at every outer point and logged instant of a run,
  the minimum margin and where, the speed scale that would comply, the contact's energy and
  pressure (the ``pfl`` table of a social run's ``metrics.json``);
- :mod:`.spec`: what a scenario declares (the regions it can meet, its contact, its time scale);
- :mod:`.figure`: permissible vs actual speed over the gesture (``pfl.png``);
- :mod:`.command`: ``sea-arm pfl SCENARIO``.
"""

from .body_model import REGION_NAMES, REGIONS, BodyRegion, permissible_speed_m_s
from .effective_mass import LIMITS, ContactInertia, reflected_inertias
from .gesture import GestureSpeeds, gesture_speeds, pfl_metrics
from .spec import PflSpec

__all__ = [
    "LIMITS",
    "REGIONS",
    "REGION_NAMES",
    "BodyRegion",
    "ContactInertia",
    "GestureSpeeds",
    "PflSpec",
    "gesture_speeds",
    "permissible_speed_m_s",
    "pfl_metrics",
    "reflected_inertias",
]
