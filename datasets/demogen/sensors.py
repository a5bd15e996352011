"""The robot that follows the suit, and the sensors that watch it.

- `follow`: Leonardo's PD-controlled joints follow the suit's command with a first-order lag
  and a velocity limit; a button stops the hand while the command keeps pushing (thesis 4.2).
- `quantize`: potentiometers resolve 0.125 degrees (thesis 2.2).
- `sample_and_hold`: a slower sensor (tactile ~60 Hz, vision ~10 Hz) sampled at jittered times
  and held between updates in the 120 Hz frames.
"""

from __future__ import annotations

import numpy as np

from pipelines.kinematics import RobotModel

POT_RESOLUTION = np.deg2rad(0.125)  # rad
TACTILE_MAX = 1023  # 10-bit A/D counts
CONTACT_SLACK = 0.001  # m: a hand this close above the button still touches it (friction holds)


def quantize(q: np.ndarray, step: float = POT_RESOLUTION) -> np.ndarray:
    return np.round(q / step) * step


def tremor(rng: np.random.Generator, shape: tuple[int, int], sigma: float, smooth: int) -> np.ndarray:
    """Low-pass Gaussian noise (moving average over `smooth` samples), std about `sigma`."""
    white = rng.standard_normal((shape[0] + smooth, shape[1]))
    kernel = np.ones(smooth) / np.sqrt(smooth)
    out = np.stack([np.convolve(white[:, j], kernel, mode="valid")[: shape[0]] for j in range(shape[1])], axis=1)
    return sigma * out


def follow(
    robot: RobotModel,
    q_cmd: np.ndarray,
    dt: float,
    lag: float,
    velocity_limit: float,
    surface: tuple[np.ndarray, float] | None,
    contact_window: tuple[float, float] | None,
) -> np.ndarray:
    """Measured joints (T, n) [rad] of a robot following q_cmd with time constant `lag` [s].

    velocity_limit [rad/s] caps each joint's speed. `surface` = (point O [m], radius [m]): while
    t is inside `contact_window` [s] and the hand is within `radius` of O horizontally, the hand
    cannot go below O's height, and friction holds it where it touched: its joints are projected
    (minimum norm) onto that point.
    """
    q = np.empty_like(q_cmd)
    q[0] = q_cmd[0]
    gain = min(1.0, dt / lag)
    step = velocity_limit * dt
    pinned = None  # (x, y) [m] where the hand touched the button; friction holds it there
    for k in range(1, len(q_cmd)):
        qk = q[k - 1] + np.clip((q_cmd[k] - q[k - 1]) * gain, -step, step)
        if surface is not None and contact_window is not None and contact_window[0] <= k * dt <= contact_window[1]:
            point, radius = surface
            for _ in range(3):
                p, J = robot.fk_and_jacobian(qk)
                gap = point[2] - p[2]
                if gap < -CONTACT_SLACK or np.linalg.norm(p[:2] - point[:2]) > radius:
                    pinned = None  # lifted off (or never on the button)
                    break
                if pinned is None:
                    pinned = p[:2].copy()
                target = np.array([pinned[0], pinned[1], max(p[2], point[2])])
                if np.linalg.norm(target - p) < 1e-7:
                    break
                qk = qk + J.T @ np.linalg.solve(J @ J.T + 1e-10 * np.eye(3), target - p)
        q[k] = robot.clip(qk)
    return q


def jittered_times(rng: np.random.Generator, rate: float, jitter: float, duration: float) -> np.ndarray:
    """Sample times [s] of a sensor at about `rate` [Hz], each period varied by +-jitter (fraction)."""
    n = int(duration * rate * 1.5) + 2
    periods = (1.0 + rng.uniform(-jitter, jitter, n)) / rate
    start = rng.uniform(0.0, 1.0 / rate)
    times = start + np.concatenate([[0.0], np.cumsum(periods[:-1])])
    return np.concatenate([[0.0], times[times < duration]])


def sample_and_hold(frame_times: np.ndarray, sample_times: np.ndarray, values: np.ndarray) -> np.ndarray:
    """Values (len(sample_times), w) as seen at frame_times: the latest sample at or before each."""
    idx = np.searchsorted(sample_times, frame_times, side="right") - 1
    return values[np.clip(idx, 0, len(values) - 1)]
