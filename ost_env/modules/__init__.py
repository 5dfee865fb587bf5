"""The functional modules of an OST robot (search, motion, cooperation).

Each turns world facts into the D- and C- events its module set handles and carries out the
behaviour of the robot's current state through the basic capabilities. The R- events come from
the message channel, through the cooperation module.
"""

from ost_env.modules.behaviour import BY_NAME, Behaviour, behaviours_of
from ost_env.modules.cooperation import CooperationModule
from ost_env.modules.motion import MotionModule
from ost_env.modules.search import SearchModule
from ost_env.modules.services import Services

__all__ = [
    "BY_NAME",
    "Behaviour",
    "CooperationModule",
    "MotionModule",
    "SearchModule",
    "Services",
    "behaviours_of",
]
