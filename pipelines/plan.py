"""Plans: the motion a skill produces for a new object point (SPEC section 7, thesis chapter 6).

1. Joint RBF: the aligned joint trajectories q_i(tau) interpolated over the object point O ->
   q_rbf(tau; O); x_abs(tau) = FK(q_rbf(tau; O)).
2. Objective RBF: the object-frame paths x'_i(tau) = x_i(tau) - O_i interpolated over O;
   x_obj(tau) = x'(tau; O) + O.
3. Blend: x_final = x_abs + Upsilon (x_obj - x_abs).
4. Inverse kinematics frame by frame (pipelines.ik): the joints nearest to q_rbf whose end
   effector is at x_final, within limits, warm-started from the previous frame.

RBFs are scipy's `RBFInterpolator` (kernel 'linear' = the biharmonic r, degree 1 = the linear
trend: the thesis's saddle-point system), fitted once on load: every canonical frame and every
channel are columns of one right-hand side. Degenerate layouts are normal: the object points
are fitted in their affine span (rank by SVD), the missing directions are held constant, and a
query outside the span or far outside the hull of the demos gets a warning.
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
from scipy.interpolate import PchipInterpolator, RBFInterpolator

from pipelines.io import arrow_of, read_metadata, write_parquet_atomic
from pipelines.kinematics import RobotModel
from schemas.artifacts import PLAN, SKILL_EXEMPLARS, SKILL_OBJECTIVITY, SKILL_TIMING
from schemas.errors import EXIT_UNREACHABLE, InvalidInput, InvalidParameter, Problem, SkillError, bad_parameter

KERNELS = ("linear", "thin_plate_spline", "cubic", "gaussian")
BLENDS = ("sigma", "variance", "per_axis", "objective", "absolute")
SPAN_TOLERANCE = 1e-3  # m: singular values of the centred object points below this are no direction
FAR_OUTSIDE = 0.2  # a query beyond the hull by more than this fraction of the demos' spread is far outside


@dataclass(frozen=True)
class PlanParams:
    """kernel: the RBF kernel ('linear' is the thesis's biharmonic; 'auto' picks by leave-one-out
    error among KERNELS); blend: the weight of the objective path: 'sigma' (thesis Upsilon),
    'variance' (sigma^2 weights), 'per_axis' (a weight per axis), 'objective' (the objective
    path alone, the IK pulled toward
    the joint RBF's posture) or 'absolute' (joint RBF alone, FK of it); timing: interpolate the
    marker times over the object point (a far reach takes longer); smoothing: scipy's RBF
    smoothing (0: exemplars reproduced exactly); orientation_scale: with tracked object
    orientations the adverb is 6-D, the point [m] and this times the rotation vector from the
    demos' mean orientation [m/rad] (a tenth of a metre per radian: 6 degrees weigh a cm)."""

    kernel: str = "linear"
    blend: str = "sigma"
    timing: bool = True
    smoothing: float = 0.0
    orientation_scale: float = 0.1

    def __post_init__(self) -> None:
        if self.kernel not in (*KERNELS, "auto"):
            raise bad_parameter("plan", "kernel", self.kernel, f"one of {[*KERNELS, 'auto']}")
        if self.blend not in BLENDS:
            raise bad_parameter("plan", "blend", self.blend, f"one of {list(BLENDS)}")


@dataclass
class Span:
    """The affine span of the exemplars' object points: mean (3,), basis (3, r), rank r."""

    mean: np.ndarray
    basis: np.ndarray

    @classmethod
    def of(cls, points: np.ndarray) -> "Span":
        mean = points.mean(axis=0)
        if len(points) < 2:
            return cls(mean, np.zeros((3, 0)))
        _, s, vt = np.linalg.svd(points - mean, full_matrices=False)
        rank = int(np.sum(s > SPAN_TOLERANCE))
        return cls(mean, vt[:rank].T)

    @property
    def rank(self) -> int:
        return self.basis.shape[1]

    def coordinates(self, points: np.ndarray) -> np.ndarray:
        return (np.atleast_2d(points) - self.mean) @ self.basis

    def distance(self, point: np.ndarray) -> float:
        """How far [m] a point lies off the span."""
        d = np.asarray(point, float) - self.mean
        return float(np.linalg.norm(d - self.basis @ (self.basis.T @ d)))


class Interpolator:
    """Values (n, m) at n object points, interpolated over a query point; exact at exemplars."""

    def __init__(self, span: Span, z: np.ndarray, values: np.ndarray, kernel: str, smoothing: float):
        self.span = span
        self.values = values
        self.constant = span.rank == 0 or len(z) < span.rank + 1
        if not self.constant:
            epsilon = 1.0 / max(float(np.ptp(z, axis=0).max()), 1e-9) if kernel == "gaussian" else 1.0
            self.rbf = RBFInterpolator(z, values, kernel=kernel, degree=1, smoothing=smoothing, epsilon=epsilon)

    def __call__(self, point: np.ndarray) -> np.ndarray:
        if self.constant:
            return self.values.mean(axis=0)
        return self.rbf(self.span.coordinates(point))[0]


@dataclass
class Skill:
    """A learned skill, loaded from artifacts/<name>/skill/."""

    robot: RobotModel
    joint_names: list[str]
    demos: list[int]
    points: np.ndarray  # (n, 3) m
    tau: np.ndarray  # (T,) s
    joints: np.ndarray  # (n, T, n_joints) rad
    rel: np.ndarray  # (n, T, 3) m
    objectivity: dict[str, np.ndarray]
    knots_tau: np.ndarray  # (K,) s
    knots_t: np.ndarray  # (n, K) s, every demo's marker times
    meta: dict = field(default_factory=dict)
    orientations: np.ndarray | None = None  # (n, 4) unit quaternions (x, y, z, w), when tracked

    def adverbs(self, params: "PlanParams") -> np.ndarray:
        """(n, 3) object points [m], or (n, 6) with the scaled rotation vectors."""
        if self.orientations is None:
            return self.points
        return np.column_stack([self.points, params.orientation_scale * self.rotation_vectors(self.orientations)])

    def rotation_vectors(self, quats: np.ndarray) -> np.ndarray:
        from scipy.spatial.transform import Rotation

        mean = Rotation.from_quat(self.orientations).mean()
        return (mean.inv() * Rotation.from_quat(np.atleast_2d(quats))).as_rotvec()

    def adverb_of(self, O: np.ndarray, quat: np.ndarray | None, params: "PlanParams") -> np.ndarray:
        if self.orientations is None:
            return O
        return np.concatenate([O, params.orientation_scale * self.rotation_vectors(quat)[0]])

    @staticmethod
    def plannable(folder: Path) -> bool:
        """Whether the artifacts were learned from a robot's joints: a tracked-point dataset (a
        person's hand, no robot) has no joints to plan with, and no skill to load."""
        return read_metadata(Path(folder) / "demos.parquet").get("kind") == "joint"

    @classmethod
    def load(cls, folder: Path) -> "Skill":
        folder = Path(folder)
        if (folder / "demos.parquet").is_file() and not cls.plannable(folder):
            raise InvalidInput([Problem(str(folder / "demos.parquet"), "kind: learned from tracked points (no robot joints): there is no skill to plan with")])
        skill_dir = folder / "skill" if (folder / "skill").is_dir() else folder
        files = [skill_dir / Path(s.file).name for s in (SKILL_EXEMPLARS, SKILL_OBJECTIVITY, SKILL_TIMING)]
        missing = [f for f in files if not f.is_file()]
        if missing:
            raise InvalidInput([Problem(str(f), "missing: run make learn first (the skill's fit stage writes it)") for f in missing])
        meta = read_metadata(files[0])
        ex = pq.read_table(files[0]).to_pandas()
        obj = pq.read_table(files[1]).to_pandas()
        tim = pq.read_table(files[2]).to_pandas()
        joint_names = meta["joint_names"]
        urdf = None
        if meta.get("robot_urdf"):  # the dataset's own robot: pinocchio reads URDFs from files
            import hashlib
            import tempfile

            text = meta["robot_urdf"]
            urdf = Path(tempfile.gettempdir()) / f"skill-robot-{hashlib.sha256(text.encode()).hexdigest()[:16]}.urdf"
            if not urdf.exists():
                urdf.write_text(text)
        robot = RobotModel.load(meta["robot_type"], urdf)
        demos = sorted(int(d) for d in ex.demo.unique())
        groups = {d: g.sort_values("tau") for d, g in ex.groupby("demo")}
        tau = groups[demos[0]].tau.to_numpy()
        joints = np.stack([groups[d][joint_names].to_numpy() for d in demos])
        rel = np.stack([groups[d][["rel_x", "rel_y", "rel_z"]].to_numpy() for d in demos])
        points = np.array([meta["object_points"][str(d)] for d in demos])
        tg = {d: g.sort_values("knot") for d, g in tim.groupby("demo")}
        knots_tau = tg[demos[0]].tau.to_numpy()
        knots_t = np.stack([tg[d].t.to_numpy() for d in demos])
        objectivity = {c: obj[c].to_numpy() for c in obj.columns}
        orient = meta.get("object_orientations") or {}
        orientations = np.array([orient[str(d)] for d in demos]) if all(str(d) in orient for d in demos) else None
        return cls(robot, joint_names, demos, points, tau, joints, rel, objectivity, knots_tau, knots_t, meta, orientations)

    def interpolators(self, params: PlanParams, exclude: int | None = None) -> dict[str, Interpolator]:
        keep = np.array([d != exclude for d in self.demos])
        pts = self.adverbs(params)[keep]
        span = Span.of(pts)
        z = span.coordinates(pts)
        n = int(keep.sum())
        kernel = self.best_kernel(params) if params.kernel == "auto" else params.kernel
        return {
            "joints": Interpolator(span, z, self.joints[keep].reshape(n, -1), kernel, params.smoothing),
            "rel": Interpolator(span, z, self.rel[keep].reshape(n, -1), kernel, params.smoothing),
            "timing": Interpolator(span, z, self.knots_t[keep], "linear", 0.0),
        }

    def best_kernel(self, params: PlanParams) -> str:
        """The kernel of KERNELS with the least leave-one-out error of the object-frame path."""
        errors = {}
        for kernel in KERNELS:
            trial = replace(params, kernel=kernel)
            err = []
            adverbs = self.adverbs(trial)
            for i, d in enumerate(self.demos):
                ip = self.interpolators(trial, exclude=d)
                err.append(np.sqrt(np.mean((ip["rel"](adverbs[i]).reshape(self.rel.shape[1:]) - self.rel[i]) ** 2)))
            errors[kernel] = float(np.mean(err))
        return min(errors, key=errors.get)


@dataclass
class Plan:
    table: pa.Table
    object_point: np.ndarray
    warnings: list[str]
    unreachable_frames: int


def make_plan(skill: Skill, O, params: PlanParams = PlanParams(), ik_params=None, exclude: int | None = None, orientation=None) -> Plan:
    """The plan for object point O [m] (3,) and, for a skill learned with tracked object
    orientations, the object's orientation (unit quaternion x, y, z, w; default: the demos'
    mean, with a warning); `exclude` leaves one demo out (evaluation)."""
    O = np.asarray(O, float).reshape(3)
    if not np.all(np.isfinite(O)):
        raise InvalidParameter(f"the object point must be 3 finite numbers [m]. Got {O.tolist()} instead.")
    early_warnings = []
    quat = None
    if skill.orientations is not None:
        from scipy.spatial.transform import Rotation

        if orientation is None:
            quat = Rotation.from_quat(skill.orientations).mean().as_quat()
            early_warnings.append("no object orientation given: the demos' mean orientation is used")
        else:
            quat = np.asarray(orientation, float).reshape(4)
            if not np.all(np.isfinite(quat)) or abs(np.linalg.norm(quat) - 1.0) > 1e-3:
                raise InvalidParameter(f"the orientation must be a unit quaternion (x, y, z, w). Got {quat.tolist()} instead.")
    adverb = skill.adverb_of(O, quat, params)
    ip = skill.interpolators(params, exclude)
    T, nj = len(skill.tau), len(skill.joint_names)
    q_rbf = skill.robot.clip(ip["joints"](adverb).reshape(T, nj))
    x_abs = skill.robot.fk(q_rbf)
    rel = ip["rel"](adverb).reshape(T, 3)
    if quat is not None:
        from scipy.spatial.transform import Rotation

        rel = rel @ Rotation.from_quat(quat).as_matrix().T  # R rel: back from the object's frame
    x_obj = rel + O
    if params.blend == "per_axis":
        weights = np.stack([skill.objectivity[f"upsilon_{a}"] for a in "xyz"], axis=1)
        ups = weights.max(axis=1)  # the column reports the largest of the three
    else:
        ups = {"sigma": skill.objectivity["upsilon"], "variance": skill.objectivity["upsilon_var"], "objective": np.ones(T), "absolute": np.zeros(T)}[params.blend]
        weights = ups[:, None]
    x_final = x_abs + weights * (x_obj - x_abs)
    if params.blend == "absolute":
        q, residual, reachable = q_rbf, np.zeros(T), np.ones(T, bool)
        bound = 0.0
    else:
        from pipelines.ik import IKParams, solve_path

        ik_params = ik_params or IKParams()
        bound = ik_params.unreachable
        result = solve_path(skill.robot, x_final, q_rbf, ik_params)
        q, residual, reachable = result.q, result.residual, result.reachable
    warnings = early_warnings + query_warnings(skill, adverb, exclude, params)
    t = plan_time(skill, ip["timing"](adverb), params.timing)
    unreachable = int((~reachable).sum())
    if unreachable:
        warnings.append(f"{unreachable} of {T} frames unreachable (IK residual above {bound} m, worst {residual.max():.4f} m)")
    ee = skill.robot.fk(q)
    columns = {"tau": skill.tau, "t": t, "upsilon": ups, "ik_residual": residual}
    for j, name in enumerate(skill.joint_names):
        columns[name] = q[:, j]
        columns[f"rbf.{name}"] = q_rbf[:, j]
    for prefix, arr in (("ee", ee), ("x_abs", x_abs), ("x_obj", x_obj), ("x_final", x_final)):
        for j, a in enumerate("xyz"):
            columns[f"{prefix}_{a}"] = arr[:, j]
    schema = PLAN.arrow_schema(skill.joint_names)
    arrays = [pa.array(reachable, pa.bool_()) if f.name == "reachable" else arrow_of(columns[f.name], f.type) for f in schema]
    return Plan(pa.Table.from_arrays(arrays, schema=schema), O, warnings, unreachable)


def plan_time(skill: Skill, knots_t: np.ndarray, interpolate: bool) -> np.ndarray:
    """The plan's time [s] at each canonical frame: PCHIP through the interpolated marker times."""
    if not interpolate:
        return skill.tau.copy()
    t = np.maximum.accumulate(np.asarray(knots_t, float))
    tau = skill.knots_tau
    keep = np.concatenate([[True], (np.diff(t) > 1e-6) & (np.diff(tau) > 1e-9)])
    return PchipInterpolator(tau[keep], t[keep], extrapolate=True)(skill.tau)


def query_warnings(skill: Skill, O: np.ndarray, exclude: int | None, params: PlanParams = PlanParams()) -> list[str]:
    pts = skill.adverbs(params)[[d != exclude for d in skill.demos]]
    span = Span.of(pts)
    out = []
    off = span.distance(O)
    if off > SPAN_TOLERANCE:
        out.append(f"the object point lies {off:.4f} m off the span of the demos' object points (rank {span.rank}): the missing directions are held constant")
    if span.rank >= 1:
        z, zq = span.coordinates(pts), span.coordinates(O)[0]
        spread = float(np.max(np.linalg.norm(z - z.mean(axis=0), axis=1))) or 1.0
        if span.rank == 1 or len(pts) <= span.rank:
            lo, hi = z.min(axis=0), z.max(axis=0)
            outside = float(np.linalg.norm(np.clip(zq - hi, 0, None) + np.clip(lo - zq, 0, None)))
        else:
            from scipy.spatial import ConvexHull

            hull = ConvexHull(z)
            outside = float(max(0.0, np.max(hull.equations[:, :-1] @ zq + hull.equations[:, -1])))
        if outside > FAR_OUTSIDE * spread:
            out.append(f"the object point lies {outside:.3f} m outside the hull of the demos' object points: extrapolating far")
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m pipelines.plan", description="a plan for a new object point")
    parser.add_argument("skill", type=Path, help="artifacts/<name> (or its skill/ folder)")
    parser.add_argument("--object", nargs=3, type=float, required=True, metavar=("X", "Y", "Z"), help="object point [m], robot base frame")
    parser.add_argument("--plan", type=Path, default=None, help="output parquet (default <skill>/plan.parquet)")
    parser.add_argument("--orientation", nargs=4, type=float, default=None, metavar=("QX", "QY", "QZ", "QW"), help="object orientation, unit quaternion (skills learned with tracked orientation)")
    parser.add_argument("--blend", choices=BLENDS, default="sigma")
    parser.add_argument("--kernel", choices=(*KERNELS, "auto"), default="linear")
    args = parser.parse_args(argv)
    try:
        skill = Skill.load(args.skill)
        plan = make_plan(skill, args.object, PlanParams(kernel=args.kernel, blend=args.blend), orientation=args.orientation)
        out = args.plan or (args.skill / "plan.parquet")
        meta = {"object_point": plan.object_point.tolist(), "warnings": plan.warnings, "params": {"blend": args.blend, "kernel": args.kernel}}
        if args.orientation is not None:
            meta["object_orientation"] = list(args.orientation)
        write_parquet_atomic(plan.table, out, meta)
    except SkillError as exc:
        for line in str(exc).splitlines():
            print(f"error: {line}", file=sys.stderr)
        return exc.exit_status
    for w in plan.warnings:
        print(f"warning: {w}", file=sys.stderr)
    residual = plan.table.column("ik_residual").to_numpy()
    print(f"plan for O = {json.dumps([round(v, 4) for v in plan.object_point.tolist()])} -> {out} ({plan.table.num_rows} frames, IK residual max {residual.max():.2e} m)")
    return EXIT_UNREACHABLE if plan.unreachable_frames else 0


if __name__ == "__main__":
    sys.exit(main())
