"""Stage `fit`: the skill, everything a plan needs, loadable on its own (skill/ folder).

The RBF of SPEC section 7 is the saddle-point system of thesis 6.3.4, whose weights do not
depend on time: one solve serves every canonical frame and every channel. Its exemplars are the
aligned demos, so the skill stores them (skill/exemplars.parquet: joints, end effector and
end effector minus object point per demo and canonical frame), the objectivity curve
(skill/objectivity.parquet) and the canonical timing with every demo's marker times
(skill/timing.parquet, for timing interpolated over the object point). The metadata of
exemplars.parquet holds the rest: robot type and joint names (and the dataset's own URDF text
when it had one), every demo's object point, the parameters. Solving the RBF system takes
milliseconds, so `pipelines.plan.Skill` solves it on load rather than storing weights.
"""

from __future__ import annotations

import numpy as np
import pyarrow as pa

from schemas.dataset import numpy_of


def skill_metadata(demos: pa.Table, demos_meta: dict) -> dict:
    """Robot reference, joint names and each demo's object point [m]."""
    demo = numpy_of(demos.column("demo"))
    points, orientations = {}, {}
    for d in np.unique(demo):
        rows = demo == d
        points[str(int(d))] = [float(numpy_of(demos.column(f"O_{a}"))[rows][0]) for a in "xyz"]
        quat = [float(numpy_of(demos.column(f"O_q{a}"))[rows][0]) for a in "xyzw"]
        if np.all(np.isfinite(quat)):
            orientations[str(int(d))] = quat
    meta = {
        "robot_type": demos_meta["robot_type"],
        "joint_names": demos_meta["joint_names"],
        "dataset": demos_meta.get("dataset"),
        "object_points": points,
        "object_orientations": orientations,  # demo -> unit quaternion (x, y, z, w), when tracked
        "object_point_source": demos_meta.get("object_point_source", {}),
    }
    if demos_meta.get("robot_urdf"):
        meta["robot_urdf"] = demos_meta["robot_urdf"]
    return meta
