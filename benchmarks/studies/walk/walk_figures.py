"""Figures of one ``BRHL/Walk-v0`` stride: a strip of stick figures, and the vertical ground reaction.

The tuned open-closed ILC walks ``--strides`` strides from the same start (the master learning too);
the last one is drawn:

- ``fig_walk_stride.png``: the robot every 10 control steps (50 ms), artificial leg blue, bionic leg
  orange, as it moves along x;
- ``fig_walk_grf.png``: each foot's vertical ground reaction over the stride in body weights (the
  weight the ground carries), beside the landmarks of human level walking from Perry and Burnfield
  (2010), *Gait Analysis*, 2nd ed., as summarized in ``data/README.md`` section 6: a first peak of
  1.1-1.2 at 12-18 % of the cycle, a trough of 0.7-0.8 near 30 %, a second peak of about 1.1 at 45-50 %,
  toe-off at 60-62 %. It also prints the artificial foot's heel-strike impact, first peak, trough and
  second peak (:func:`landmarks`).

    python benchmarks/studies/walk/walk_figures.py [--strides 20] [--out benchmarks/results/walk]
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np
import pybullet as pb

from brhl_baselines.contract import evaluate
from brhl_baselines.presets import make_ilc
from brhl_benchmarks.provenance import save_json
from brhl_benchmarks.scenarios import make_env
from brhl_gym.robot.urdf import PREFIX

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # benchmarks/studies, for common.py

HUMAN = {"first_peak": ((12, 18), (1.1, 1.2)), "trough": ((28, 32), (0.7, 0.8)),
         "second_peak": ((45, 50), (1.1, 1.1)), "toe_off": ((60, 62), (0.0, 0.0))}
"""Landmarks of the human vertical ground reaction: (% of the cycle range, body-weight range)."""


def leg_points(env) -> dict[str, list[tuple[float, float]]]:
    """World (x, z) of hip, knee, ankle, heel and toe of each leg, read back from PyBullet."""
    sim = env.unwrapped.sim
    params = env.unwrapped.params
    out = {}
    for leg in params.legs:
        p = PREFIX[leg.name]
        thigh, foot = (pb.getLinkState(sim.body, sim.link[f"{p}{name}"], computeForwardKinematics=1,
                                       physicsClientId=sim.client) for name in ("thigh", "foot"))
        (hx, _, hz), tq = thigh[4], thigh[5]
        (ax, _, az), fq = foot[4], foot[5]
        t_pitch, f_pitch = 2 * math.atan2(tq[1], tq[3]), 2 * math.atan2(fq[1], fq[3])

        def at(x0, z0, pitch, dx, dz):  # a point (dx, dz) of a link frame turned by pitch about +y
            return (x0 + math.cos(pitch) * dx + math.sin(pitch) * dz, z0 - math.sin(pitch) * dx + math.cos(pitch) * dz)

        knee = at(hx, hz, t_pitch, 0.0, -leg.thigh.length)
        heel = at(ax, az, f_pitch, -leg.heel_offset, -leg.ankle_height)
        toe = at(ax, az, f_pitch, leg.foot.length - leg.heel_offset, -leg.ankle_height)
        out[leg.name] = [(hx, hz), knee, (ax, az), heel, toe, (ax, az)]
    return out


def landmarks(grf_bw: np.ndarray, start: int) -> dict:
    """Impact, first peak, trough and second peak (body weights, % of the stride) of a stance starting at ``start``.

    Windows (% of the stride from heel strike): the heel strike's impact transient 0-15, the first peak
    15-25, the trough 25-40, the second peak 40-60.
    """
    n = len(grf_bw)
    pct = (np.arange(n) - start) % n * 100.0 / n
    windows = {"impact": (0, 15, np.argmax), "first_peak": (15, 25, np.argmax), "trough": (25, 40, np.argmin),
               "second_peak": (40, 60, np.argmax)}
    out = {}
    for name, (lo, hi, pick) in windows.items():
        idx = np.flatnonzero((pct >= lo) & (pct < hi))
        k = idx[pick(grf_bw[idx])]
        out[name] = {"bw": float(grf_bw[k]), "percent": float(pct[k])}
    return out


def heel_strike(on: np.ndarray) -> int:
    """The step where the stride's longest stance begins (cyclically: a stance may run over the stride's end).

    The longest, so that a brief touch in swing (the swing foot grazing the ground) is not taken for it.
    """
    on = np.asarray(on, dtype=bool)
    n = len(on)
    if on.all() or not on.any():
        return 0
    starts = np.flatnonzero(on & ~np.roll(on, 1))

    def length(k: int) -> int:
        m = 0
        while m < n and on[(k + m) % n]:
            m += 1
        return m

    return int(max(starts, key=length))


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description="figures of one BRHL/Walk-v0 stride")
    parser.add_argument("--strides", type=int, default=20)
    parser.add_argument("--out", type=Path, default=Path("benchmarks/results/walk"))
    args = parser.parse_args(argv)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    env = make_env("walk_nominal")
    controller = make_ilc(env, "open_closed", "tuned")
    evaluate(controller, env, args.strides - 1, seed=0)
    # the last stride, recorded step by step
    obs, _ = env.reset()
    controller.begin_trial()
    frames, grf, stance = [leg_points(env)], [], []
    while True:
        action, _ = controller.predict(obs)
        obs, _, terminated, truncated, info = env.step(action)
        frames.append(leg_points(env))
        grf.append(info["grf"][:, 0])
        stance.append(info["stance"])
        if terminated or truncated:
            break
    controller.end_trial(info["trial"])
    ground = env.unwrapped.sim.ground
    weight = ground.weight - ground.support_force
    env.close()
    grf_bw, stance = np.array(grf) / weight, np.array(stance)
    args.out.mkdir(parents=True, exist_ok=True)

    fig, ax = plt.subplots(figsize=(12, 3.2))
    colour = {"artificial": "tab:blue", "bionic": "tab:orange"}
    for k in range(0, len(frames), 10):
        for leg, pts in frames[k].items():
            x, z = zip(*pts, strict=True)
            ax.plot(x, z, "-", color=colour[leg], lw=1.5, alpha=0.9)
    ax.axhline(0.0, color="0.3", lw=1)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("z (m)")
    ax.set_title(f"BRHL/Walk-v0, stride {args.strides}: every 50 ms (artificial leg blue, bionic orange)")
    fig.tight_layout()
    stride_png = args.out / "fig_walk_stride.png"
    fig.savefig(stride_png, dpi=110)
    plt.close(fig)

    start = heel_strike(stance[:, 0])
    n = len(grf_bw)
    pct = (np.arange(n) - start) % n * 100.0 / n
    order = np.argsort(pct)
    fig, ax = plt.subplots(figsize=(7, 4))
    ax.plot(pct[order], grf_bw[order, 0], color=colour["artificial"], label="artificial foot")
    ax.plot(pct[order], grf_bw[order, 1], color=colour["bionic"], label="bionic foot", alpha=0.7)
    for name, ((p0, p1), (b0, b1)) in HUMAN.items():
        ax.add_patch(plt.Rectangle((p0, b0 - 0.02), p1 - p0, b1 - b0 + 0.04, color="0.5", alpha=0.5))
        ax.annotate(name.replace("_", " "), (p1, b1), fontsize=8, color="0.3")
    ax.set_xlabel("% of the stride from the artificial foot's heel strike")
    ax.set_ylabel("vertical ground reaction (body weights)")
    ax.set_title("Vertical ground reaction; grey: human landmarks (Perry and Burnfield 2010)")
    ax.legend()
    fig.tight_layout()
    grf_png = args.out / "fig_walk_grf.png"
    fig.savefig(grf_png, dpi=110)
    plt.close(fig)

    marks = landmarks(grf_bw[:, 0], start)
    print("artificial foot, vertical ground reaction (body weights, % of the stride): "
          + ", ".join(f"{k} {v['bw']:.2f} at {v['percent']:.0f} %" for k, v in marks.items()))
    print(f"peak over the stride {grf_bw[:, 0].max():.2f}; stance fraction {stance[:, 0].mean():.2f}; "
          f"wrote {stride_png}, {grf_png}")
    result = {"strides": args.strides, "landmarks": marks, "peak_bw": float(grf_bw[:, 0].max()),
              "stance_fraction": float(stance[:, 0].mean()), "heel_strike_step": start}
    save_json(args.out / "walk_figures.json", result)
    return result


if __name__ == "__main__":
    main()
