"""Comparisons: the robot against the human (skill transfer, the robot's own Fitts' law) and
robots against one another (ranking by pI_p)."""

from motorcap.compare.ranking import RankEntry, rank_robots
from motorcap.compare.transfer import (
    CONVENTIONS,
    feasibility,
    max_speed_for_tolerance,
    robot_fitts,
    speed_band_for_tolerance,
)

__all__ = ["CONVENTIONS", "RankEntry", "feasibility", "max_speed_for_tolerance", "rank_robots", "robot_fitts",
           "speed_band_for_tolerance"]
