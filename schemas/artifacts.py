"""Artifact schemas: one place that says every column, its dtype and its unit.

Robot-dependent columns (one per joint) are declared by a `per_joint` pattern; `check_table`
verifies a pyarrow table against a schema and raises one error listing every problem.
"""

from __future__ import annotations

from dataclasses import dataclass

import pyarrow as pa

from schemas.errors import InvalidInput, Problem


@dataclass(frozen=True)
class Column:
    """name, pyarrow dtype, unit (SI) and meaning of one column."""

    name: str
    dtype: pa.DataType
    unit: str
    meaning: str


@dataclass(frozen=True)
class ArtifactSchema:
    """An artifact's file name, fixed columns, and per-joint column patterns ({joint} placeholder)."""

    file: str
    columns: tuple[Column, ...]
    per_joint: tuple[Column, ...] = ()

    def column_names(self, joint_names: list[str]) -> list[str]:
        fixed = [c.name for c in self.columns]
        return fixed[:2] + [c.name.format(joint=j) for c in self.per_joint for j in joint_names] + fixed[2:]

    def arrow_schema(self, joint_names: list[str]) -> pa.Schema:
        fixed = list(self.columns)
        joints = [pa.field(c.name.format(joint=j), c.dtype) for c in self.per_joint for j in joint_names]
        fields = [pa.field(c.name, c.dtype) for c in fixed[:2]] + joints + [pa.field(c.name, c.dtype) for c in fixed[2:]]
        return pa.schema(fields)


F64, I32 = pa.float64(), pa.int32()

DEMOS = ArtifactSchema(
    file="demos.parquet",
    columns=(
        Column("demo", I32, "-", "the demo: the LeRobot episode index"),
        Column("t", F64, "s", "time since the demo's first frame"),
        Column("tactile", F64, "counts", "raw force-sensor counts (sum over taxels); NaN without a sensor"),
        Column("obj_x", F64, "m", "tracked object point, robot base frame; NaN where not tracked"),
        Column("obj_y", F64, "m", "tracked object point"),
        Column("obj_z", F64, "m", "tracked object point"),
        Column("O_x", F64, "m", "the demo's object point (robust median, SPEC section 1); NaN if none"),
        Column("O_y", F64, "m", "the demo's object point"),
        Column("O_z", F64, "m", "the demo's object point"),
        Column("O_qx", F64, "-", "the object's orientation, unit quaternion (x, y, z, w); NaN when not tracked"),
        Column("O_qy", F64, "-", "the object's orientation"),
        Column("O_qz", F64, "-", "the object's orientation"),
        Column("O_qw", F64, "-", "the object's orientation"),
        Column("ee_x", F64, "m", "end effector: FK of the measured joints, or the tracked point"),
        Column("ee_y", F64, "m", "end effector"),
        Column("ee_z", F64, "m", "end effector"),
        Column("cmd_ee_x", F64, "m", "end effector of the commanded joints (FK of action); NaN without action"),
        Column("cmd_ee_y", F64, "m", "commanded end effector"),
        Column("cmd_ee_z", F64, "m", "commanded end effector"),
    ),
    per_joint=(
        Column("{joint}", F64, "rad", "measured joint angle (observation.state)"),
        Column("action.{joint}", F64, "rad", "commanded joint angle (action)"),
    ),
)

DERIVATIVES = ArtifactSchema(
    file="derivatives.parquet",
    columns=(
        Column("demo", I32, "-", "the demo"),
        Column("t", F64, "s", "time since the demo's first frame"),
        Column("v_ee_x", F64, "m/s", "smoothed end-effector velocity"),
        Column("v_ee_y", F64, "m/s", "smoothed end-effector velocity"),
        Column("v_ee_z", F64, "m/s", "smoothed end-effector velocity"),
        Column("v_cmd_ee_x", F64, "m/s", "smoothed commanded end-effector velocity; NaN without action"),
        Column("v_cmd_ee_y", F64, "m/s", "smoothed commanded end-effector velocity"),
        Column("v_cmd_ee_z", F64, "m/s", "smoothed commanded end-effector velocity"),
        Column("tactile_rate", F64, "counts/s", "smoothed dw/dt; 0 without tactile data"),
        Column("msv_joint", F64, "rad^2/s^2", "sum of squared joint velocities; NaN without joints"),
        Column("msv_ee", F64, "m^2/s^2", "squared end-effector speed (the default MSV)"),
        Column("msv_cmd_ee", F64, "m^2/s^2", "squared commanded end-effector speed"),
        Column("msv_tactile_thesis", F64, "mixed", "msv_ee + (1/10000) dw/dt, the thesis's literal form"),
        Column("msv_tactile", F64, "m^2/s^2", "msv_ee + weight (dw/dt)^2, weight from the data"),
    ),
    per_joint=(Column("v.{joint}", F64, "rad/s", "smoothed joint velocity"),),
)

STR = pa.string()

CANDIDATES = ArtifactSchema(
    file="candidates.parquet",
    columns=(
        Column("demo", I32, "-", "the demo"),
        Column("kind", STR, "-", "'begin' or 'end'"),
        Column("t", F64, "s", "the candidate marker (refined in default mode)"),
        Column("crossing_t", F64, "s", "the MSV threshold crossing it came from; NaN for a direction change"),
        Column("scale", I32, "-", "threshold: 0 = c, 1 = c/4, 2 = c/16; -1 = direction change"),
        Column("signal", STR, "-", "the MSV it was found on, and the tactile term"),
    ),
)

MARKERS = ArtifactSchema(
    file="markers.parquet",
    columns=(
        Column("demo", I32, "-", "the demo"),
        Column("segment", I32, "-", "0, 1, ... in time order"),
        Column("begin_t", F64, "s", "the chosen begin marker"),
        Column("end_t", F64, "s", "the chosen end marker"),
    ),
)

CHOICES = ArtifactSchema(
    file="choices.parquet",
    columns=(
        Column("demo", I32, "-", "the demo"),
        Column("choice", I32, "-", "index of the choice within its demo"),
        Column("n_segments", I32, "-", "how many segments the choice holds"),
        Column("markers", STR, "s", "its markers b1 e1 b2 e2 ... as text, seconds"),
        Column("score", F64, "-", "its score (the sum of its comparisons)"),
        Column("chosen", pa.bool_(), "-", "whether the demo kept it"),
    ),
)

ALIGNMENT = ArtifactSchema(
    file="alignment.parquet",
    columns=(
        Column("demo", I32, "-", "the demo"),
        Column("knot", I32, "-", "knot index: 0 is the start, then b1, e1, ..., then the demo's end"),
        Column("tau", F64, "s", "canonical time of the knot (the average over demos)"),
        Column("t", F64, "s", "the demo's time of the knot; the warp tau -> t is the PCHIP through the knots"),
    ),
)

ALIGNED = ArtifactSchema(
    file="aligned.parquet",
    columns=(
        Column("demo", I32, "-", "the demo"),
        Column("tau", F64, "s", "canonical time"),
        Column("t", F64, "s", "the demo's time at tau (the warp)"),
        Column("ee_x", F64, "m", "end effector at tau"),
        Column("ee_y", F64, "m", "end effector at tau"),
        Column("ee_z", F64, "m", "end effector at tau"),
        Column("rel_x", F64, "m", "end effector minus the demo's object point"),
        Column("rel_y", F64, "m", "end effector minus the object point"),
        Column("rel_z", F64, "m", "end effector minus the object point"),
        Column("speed", F64, "m/s", "end-effector speed at tau (0.2 s spline of the demo)"),
    ),
    per_joint=(Column("{joint}", F64, "rad", "joint angle at tau"),),
)

CANONICAL = ArtifactSchema(
    file="canonical.parquet",
    columns=(
        Column("group", STR, "-", "'all', or 'point_k' for demos at one object point"),
        Column("n_demos", I32, "-", "how many demos were averaged"),
        Column("tau", F64, "s", "canonical time"),
        Column("ee_x", F64, "m", "averaged end effector"),
        Column("ee_y", F64, "m", "averaged end effector"),
        Column("ee_z", F64, "m", "averaged end effector"),
        Column("rel_x", F64, "m", "averaged end effector minus object point"),
        Column("rel_y", F64, "m", "averaged end effector minus object point"),
        Column("rel_z", F64, "m", "averaged end effector minus object point"),
        Column("speed", F64, "m/s", "averaged end-effector speed profile"),
    ),
    per_joint=(Column("{joint}", F64, "rad", "averaged joint angle"),),
)

OBJECTIVITY = ArtifactSchema(
    file="objectivity.parquet",
    columns=(
        Column("tau", F64, "s", "canonical time"),
        Column("sigma_abs", F64, "m", "spread of the demos' end effectors in the robot base frame"),
        Column("sigma_obj", F64, "m", "spread in the object frame (end effector minus object point)"),
        Column("upsilon", F64, "-", "objectivity sigma_abs / (sigma_abs + sigma_obj), in [0, 1]"),
        Column("upsilon_var", F64, "-", "the same with variances: sigma_abs^2 / (sigma_abs^2 + sigma_obj^2)"),
        Column("upsilon_x", F64, "-", "Upsilon of the x axis alone (a weight per axis)"),
        Column("upsilon_y", F64, "-", "Upsilon of the y axis alone"),
        Column("upsilon_z", F64, "-", "Upsilon of the z axis alone"),
    ),
)

SKILL_EXEMPLARS = ArtifactSchema(
    file="skill/exemplars.parquet",
    columns=ALIGNED.columns,
    per_joint=ALIGNED.per_joint,
)
SKILL_OBJECTIVITY = ArtifactSchema(file="skill/objectivity.parquet", columns=OBJECTIVITY.columns)
SKILL_TIMING = ArtifactSchema(file="skill/timing.parquet", columns=ALIGNMENT.columns)

PLAN = ArtifactSchema(
    file="plan.parquet",
    columns=(
        Column("tau", F64, "s", "canonical time"),
        Column("t", F64, "s", "the plan's own time (marker times interpolated over the object point)"),
        Column("ee_x", F64, "m", "forward kinematics of the plan's joints"),
        Column("ee_y", F64, "m", "forward kinematics of the plan's joints"),
        Column("ee_z", F64, "m", "forward kinematics of the plan's joints"),
        Column("x_abs_x", F64, "m", "FK of the joint RBF: the absolute-frame path"),
        Column("x_abs_y", F64, "m", "absolute-frame path"),
        Column("x_abs_z", F64, "m", "absolute-frame path"),
        Column("x_obj_x", F64, "m", "the objective RBF's path plus the object point"),
        Column("x_obj_y", F64, "m", "object-frame path"),
        Column("x_obj_z", F64, "m", "object-frame path"),
        Column("x_final_x", F64, "m", "the blend x_abs + upsilon (x_obj - x_abs): the IK's target"),
        Column("x_final_y", F64, "m", "blended path"),
        Column("x_final_z", F64, "m", "blended path"),
        Column("upsilon", F64, "-", "the blend weight used"),
        Column("ik_residual", F64, "m", "|FK(joints) - x_final| per frame"),
        Column("reachable", pa.bool_(), "-", "the frame's residual is within the IK's unreachable bound"),
    ),
    per_joint=(Column("{joint}", F64, "rad", "the plan's joint angle (IK result)"), Column("rbf.{joint}", F64, "rad", "the joint RBF's angle")),
)

EVALUATION = ArtifactSchema(
    file="evaluation.parquet",
    columns=(
        Column("demo", I32, "-", "the held-out demo"),
        Column("method", STR, "-", "'joint_rbf', 'blend_skew' or 'blend_ik'"),
        Column("contact_error", F64, "m", "leave-one-out: hand to object point at the contact marker"),
    ),
)
METRICS_FILE = "metrics.json"

SCHEMAS = {s.file: s for s in (EVALUATION, DEMOS, DERIVATIVES, CANDIDATES, MARKERS, CHOICES, ALIGNMENT, ALIGNED, CANONICAL, OBJECTIVITY, SKILL_EXEMPLARS, SKILL_OBJECTIVITY, SKILL_TIMING, PLAN)}


def check_table(table: pa.Table, schema: ArtifactSchema, joint_names: list[str], file: str) -> None:
    """Raise InvalidInput listing every missing, extra or mistyped column of `table`."""
    expected = schema.arrow_schema(joint_names)
    problems = []
    for field in expected:
        if field.name not in table.column_names:
            problems.append(Problem(file, "column missing", feature=field.name))
        elif table.schema.field(field.name).type != field.type:
            problems.append(Problem(file, f"dtype {table.schema.field(field.name).type}, expected {field.type}", feature=field.name))
    for name in table.column_names:
        if name not in expected.names:
            problems.append(Problem(file, "column not in the schema", feature=name))
    if problems:
        raise InvalidInput(problems)
