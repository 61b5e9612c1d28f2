"""Planning a calibration: which configurations to record, safe and most informative.

``plan_calibration`` is the front door; ``read_plan`` reads a plan file back as configurations.
"""

from pinocal.plan.candidates import CollisionChecker, Setup, View, candidate_pool
from pinocal.plan.criteria import CRITERIA
from pinocal.plan.plan import Assessment, Plan, plan_calibration, plan_record
from pinocal.plan.planfile import read_plan, write_plan

__all__ = [
    "CRITERIA",
    "Assessment",
    "CollisionChecker",
    "Plan",
    "Setup",
    "View",
    "candidate_pool",
    "plan_calibration",
    "plan_record",
    "read_plan",
    "write_plan",
]
