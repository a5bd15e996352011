"""A Rerun recording (.rrd) of one learned skill: demos, segmentation, alignment, objectivity, plans.

`record(artifacts, out, name)` reads the artifacts of `pipelines.learn` and writes `out/<name>.rrd`
offline (no viewer), atomically (a temporary file, then a rename). Open it with `rerun out/<name>.rrd`.

Timelines: `demo_time` [s] (each demo's own clock) and `tau` [s] (canonical time).
Entities (units: joint angles rad, positions m, speeds m/s, MSV as in derivatives.parquet):
  demos/<d>/joints/<joint>                   Scalars on demo_time
  demos/<d>/msv, demos/<d>/msv/c, .../ck     the segmented MSV and its thresholds c, c*k
  demos/<d>/candidates/{begin,end}           candidate markers (at the MSV's value) on demo_time
  demos/<d>/markers/{begin,end}              chosen segment markers on demo_time
  unaligned/<d>/speed                        ee speed, uniformly resampled onto tau (before alignment)
  aligned/<d>/speed                          ee speed after alignment, on tau
  canonical/speed                            the canonical motion's speed, on tau
  objectivity/{sigma_abs,sigma_obj,upsilon}  on tau
  world/objects                              the demos' object points (Points3D, static)
  world/demos/<d>/ee_path                    each demo's end-effector path (LineStrips3D, static)
  world/demos/<d>/ee                         the end effector (Points3D) on demo_time
  world/canonical/ee_path                    the canonical ee path (LineStrips3D, static)
  world/plans/<k>/object                     the plan's new object point (Points3D, static)
  world/plans/<k>/ee_path                    the plan's ee path (LineStrips3D, static)
  world/plans/<k>/robot                      the robot's links (joint origins, LineStrips3D) on tau
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import numpy as np
import pandas as pd

from pipelines.io import read_metadata

DEMO_TIME = "demo_time"
TAU = "tau"
ROBOT_FRAMES = 25  # robot poses drawn per plan (evenly spaced in tau)
_PALETTE = np.array(
    [[31, 119, 180], [255, 127, 14], [44, 160, 44], [214, 39, 40], [148, 103, 189], [140, 86, 75],
     [227, 119, 194], [127, 127, 127], [188, 189, 34], [23, 190, 207]], dtype=np.uint8)


def _color(i: int) -> list[int]:
    return _PALETTE[i % len(_PALETTE)].tolist()


def _scalars(rec, rr, path: str, timeline: str, times, values) -> None:
    times = np.asarray(times, float)
    values = np.asarray(values, float)
    keep = np.isfinite(times) & np.isfinite(values)
    if keep.any():
        rec.send_columns(path, indexes=[rr.TimeColumn(timeline, duration=times[keep])],
                         columns=rr.Scalars.columns(scalars=values[keep]))


def plan_object_points(points: np.ndarray, n: int) -> np.ndarray:
    """`n` new object points: the demos' centroid, then midpoints between it and demo 0, 1, ..."""
    points = np.asarray(points, float).reshape(-1, 3)
    centroid = points.mean(axis=0)
    out = [centroid] + [centroid + 0.5 * (points[j % len(points)] - centroid) for j in range(max(n - 1, 0))]
    return np.asarray(out[:max(n, 0)]).reshape(-1, 3)


def _blueprint(demos: list[str], n_plans: int):
    import rerun.blueprint as rrb

    msv = rrb.TimeSeriesView(name="MSV and thresholds", origin="/demos",
                             contents=[f"+ /demos/{d}/msv/**" for d in demos]
                             + [f"+ /demos/{d}/candidates/**" for d in demos]
                             + [f"+ /demos/{d}/markers/**" for d in demos])
    joints = rrb.TimeSeriesView(name="joints", origin="/demos",
                                contents=[f"+ /demos/{d}/joints/**" for d in demos])
    objectivity = rrb.TimeSeriesView(name="Upsilon, sigma", origin="/objectivity")
    speeds = rrb.Tabs(rrb.TimeSeriesView(name="aligned speed", contents=["+ /aligned/**", "+ /canonical/**"]),
                      rrb.TimeSeriesView(name="before alignment", origin="/unaligned"))
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Spatial3DView(name="world", origin="/world"),
            rrb.Vertical(rrb.Tabs(msv, joints), objectivity, speeds),
            column_shares=[3, 2],
        ),
        rrb.TimePanel(timeline=TAU if n_plans else DEMO_TIME),
        collapse_panels=False,
    )


def _robot_strips(robot, joint_names: list[str], q_rows: np.ndarray) -> list[np.ndarray]:
    """Joint origins (and the ee frame) in the base frame, one polyline per configuration."""
    cols = {j: k for k, j in enumerate(joint_names)}
    strips = []
    for row in q_rows:
        q = np.array([row[cols[j]] if j in cols else 0.0 for j in robot.joint_names], float)
        strips.append(np.array([*robot.joint_origins(q).values(), robot.fk(q)]))
    return strips


def record(artifacts: Path, out: Path, name: str, plan_points: int = 3) -> Path:
    """Write `out/<name>.rrd` from the artifacts directory of `pipelines.learn`; returns its path."""
    import rerun as rr

    artifacts, out = Path(artifacts), Path(out)
    out.mkdir(parents=True, exist_ok=True)
    target = out / f"{name}.rrd"

    demos = pd.read_parquet(artifacts / "demos.parquet")
    deriv = pd.read_parquet(artifacts / "derivatives.parquet")
    cands = pd.read_parquet(artifacts / "candidates.parquet")
    markers = pd.read_parquet(artifacts / "markers.parquet")
    aligned = pd.read_parquet(artifacts / "aligned.parquet")
    canonical = pd.read_parquet(artifacts / "canonical.parquet")
    objectivity = pd.read_parquet(artifacts / "objectivity.parquet")
    meta = read_metadata(artifacts / "candidates.parquet") or {}
    thresholds = meta.get("thresholds", {})
    msv_col = "msv_cmd_ee" if meta.get("source") == "cmd_ee" and "msv_cmd_ee" in deriv else "msv_ee"

    from pipelines.plan import Skill

    if not Skill.plannable(artifacts):
        plan_points = 0  # tracked points (no robot): no plans to draw
    skill = None
    if plan_points > 0:
        skill = Skill.load(artifacts)
        joint_names = list(skill.joint_names)
    else:
        joint_names = [c for c in aligned.columns if c in demos.columns and c not in
                       ("demo", "t", "tau", "ee_x", "ee_y", "ee_z", "speed") and not c.startswith("rel_")]
    demo_ids = list(pd.unique(demos["demo"]))
    labels = [str(d) for d in demo_ids]
    if "group" in canonical:
        canonical = canonical[canonical["group"] == canonical["group"].iloc[0]]
    tau = canonical["tau"].to_numpy(float)

    fd, tmp = tempfile.mkstemp(prefix=f".{name}.", suffix=".rrd.tmp", dir=out)
    os.close(fd)
    try:
        rec = rr.RecordingStream(application_id="skill_learning", recording_id=name, send_properties=False)
        rec.save(tmp, default_blueprint=_blueprint(labels, plan_points))
        rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)

        obj_pts = []
        for i, (d, label) in enumerate(zip(demo_ids, labels)):
            dm = demos[demos["demo"] == d].sort_values("t")
            t = dm["t"].to_numpy(float)
            for j in joint_names:
                if j in dm:
                    _scalars(rec, rr, f"demos/{label}/joints/{j}", DEMO_TIME, t, dm[j].to_numpy())
            ee = dm[["ee_x", "ee_y", "ee_z"]].to_numpy(float)
            rec.log(f"world/demos/{label}/ee_path", rr.LineStrips3D([ee], colors=[_color(i)], labels=[f"demo {label}"]),
                    static=True)
            rec.send_columns(f"world/demos/{label}/ee", indexes=[rr.TimeColumn(DEMO_TIME, duration=t)],
                             columns=rr.Points3D.columns(positions=ee))
            rec.log(f"world/demos/{label}/ee", rr.Points3D.from_fields(colors=[_color(i)], radii=[0.004]), static=True)
            obj_pts.append(dm[["O_x", "O_y", "O_z"]].to_numpy(float)[0])

            dv = deriv[deriv["demo"] == d].sort_values("t")
            tv, msv = dv["t"].to_numpy(float), dv[msv_col].to_numpy(float)
            rec.log(f"demos/{label}/msv", rr.SeriesLines(names=[f"{msv_col} {label}"], colors=[_color(i)]), static=True)
            _scalars(rec, rr, f"demos/{label}/msv", DEMO_TIME, tv, msv)
            th = thresholds.get(label, thresholds.get(d, {})) if isinstance(thresholds, dict) else {}
            for key in ("c", "ck"):
                if key in th and len(tv):
                    rec.log(f"demos/{label}/msv/{key}", rr.SeriesLines(names=[f"{key} {label}"], colors=[_color(i)],
                                                                       widths=[0.5]), static=True)
                    _scalars(rec, rr, f"demos/{label}/msv/{key}", DEMO_TIME, [tv[0], tv[-1]], [th[key]] * 2)
            cd = cands[cands["demo"] == d]
            mk = markers[markers["demo"] == d]
            for kind, marker in (("begin", "up"), ("end", "down")):
                ct = np.sort(cd.loc[cd["kind"] == kind, "t"].to_numpy(float))
                mt = np.sort(mk[f"{kind}_t"].to_numpy(float))
                for path, times, size in ((f"demos/{label}/candidates/{kind}", ct, 3.0),
                                          (f"demos/{label}/markers/{kind}", mt, 6.0)):
                    rec.log(path, rr.SeriesPoints(markers=[marker], colors=[_color(i)], marker_sizes=[size]),
                            static=True)
                    _scalars(rec, rr, path, DEMO_TIME, times, np.interp(times, tv, msv) if len(tv) else times)

            # before alignment: speed, linearly time-stretched onto [0, tau_max]
            speed = np.linalg.norm(dv[["v_ee_x", "v_ee_y", "v_ee_z"]].to_numpy(float), axis=1)
            if len(tv) > 1 and len(tau):
                u = (tv - tv[0]) / (tv[-1] - tv[0]) * (tau[-1] - tau[0]) + tau[0]
                _scalars(rec, rr, f"unaligned/{label}/speed", TAU, tau, np.interp(tau, u, speed))
            al = aligned[aligned["demo"] == d].sort_values("tau")
            _scalars(rec, rr, f"aligned/{label}/speed", TAU, al["tau"], al["speed"])

        obj_pts = np.asarray(obj_pts, float).reshape(-1, 3)
        rec.log("world/objects", rr.Points3D(obj_pts, labels=[f"O {s}" for s in labels],
                                             colors=[_color(i) for i in range(len(labels))], radii=[0.006]),
                static=True)

        rec.log("canonical/speed", rr.SeriesLines(names=["canonical speed"], colors=[[0, 0, 0]], widths=[2.0]),
                static=True)
        _scalars(rec, rr, "canonical/speed", TAU, tau, canonical["speed"])
        rec.log("world/canonical/ee_path", rr.LineStrips3D([canonical[["ee_x", "ee_y", "ee_z"]].to_numpy(float)],
                                                            colors=[[0, 0, 0]], labels=["canonical"]), static=True)
        for col in ("sigma_abs", "sigma_obj", "upsilon"):
            if col in objectivity:
                _scalars(rec, rr, f"objectivity/{col}", TAU, objectivity["tau"], objectivity[col])

        if skill is not None:
            from pipelines.plan import make_plan

            base = np.asarray(skill.points, float) if skill.points is not None else obj_pts
            for k, O in enumerate(plan_object_points(base, plan_points)):
                table = make_plan(skill, O).table.to_pandas()
                color = _color(len(labels) + k)
                rec.log(f"world/plans/{k}/object", rr.Points3D([O], colors=[color], labels=[f"plan {k}"], radii=[0.008]),
                        static=True)
                rec.log(f"world/plans/{k}/ee_path", rr.LineStrips3D([table[["ee_x", "ee_y", "ee_z"]].to_numpy(float)],
                                                                     colors=[color]), static=True)
                rows = np.unique(np.linspace(0, len(table) - 1, min(ROBOT_FRAMES, len(table))).astype(int))
                strips = _robot_strips(skill.robot, joint_names, table[joint_names].to_numpy(float)[rows])
                rec.send_columns(f"world/plans/{k}/robot",
                                 indexes=[rr.TimeColumn(TAU, duration=table["tau"].to_numpy(float)[rows])],
                                 columns=rr.LineStrips3D.columns(strips=strips))
                rec.log(f"world/plans/{k}/robot", rr.LineStrips3D.from_fields(colors=[color], radii=[0.003]),
                        static=True)
                _scalars(rec, rr, f"plans/{k}/upsilon", TAU, table["tau"], table["upsilon"])

        rec.flush()
        rec.disconnect()
        del rec
        os.chmod(tmp, 0o644)
        os.replace(tmp, target)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return target


def main(argv: list[str] | None = None) -> int:
    import argparse

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--artifacts", type=Path, required=True)
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--name", default="skill")
    ap.add_argument("--plan-points", type=int, default=3)
    a = ap.parse_args(argv)
    print(record(a.artifacts, a.out, a.name, a.plan_points))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
