"""The paper's experiment on a real arm: the plan it runs, its log read back, the model error
that explains the measurements (docs/experiment.md).

* :mod:`.plan`: every trial as an executable joint trajectory on one experiment clock;
* :mod:`.files`: the plan's folder (CSV, JSON, rosbag2 MCAP, FollowJointTrajectory goals);
* :mod:`.ros`: rosbag2 files written and read with ``rosbags`` (no ROS installation);
* :mod:`.log`: the robot's recorded joint log, from a bag or a CSV;
* :mod:`.ingest`: the log's clock aligned to the plan and the measured error at G per trial;
* :mod:`.identify`: the mass error (and constant friction error) fitted to the measurements.
"""

from motorcap.experiment.files import read_plan, write_plan
from motorcap.experiment.identify import Identification, identify
from motorcap.experiment.ingest import Alignment, align, check_alignment, measure
from motorcap.experiment.log import JointLog, read_log
from motorcap.experiment.plan import Plan, PlannedTrial, Segment, build_plan

__all__ = ["Alignment", "Identification", "JointLog", "Plan", "PlannedTrial", "Segment", "align", "build_plan",
           "check_alignment", "identify", "measure", "read_log", "read_plan", "write_plan"]
