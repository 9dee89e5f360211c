"""Thesis-style plots of a run (matplotlib, PNG), from its recording alone.

- ``image_errors.png`` -- ‖e1‖ = ‖s − s*‖ of every camera's task and of every
  actor's gaze task over time (log scale, as the thesis's convergence plots);
- ``velocities.png`` -- each camera's speed from its recorded poses: linear speed
  (m/s) and angular speed (°/s, so a turn on the spot shows), with the commanded
  twist's norms dashed;
- ``joints.png`` -- every joint of each actor that moved (range > 0.5°), grouped by
  chain (eyes, neck, torso, root yaw, arms, legs), in degrees (thesis §3.3);
- ``timeline.png`` -- the live camera, the holder of every resource and the state of
  every machine along time (one coloured band per value, labelled).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from director.recording import Recording

GAZE_JOINTS = ("middle_lumbar_Z", "middle_thoracic_Z", "middle_cervical_Z",
               "middle_cervical_X", "eye_yaw", "eye_pitch")
# joint groups of the joints plot, by name: the first group whose key a name holds
JOINT_GROUPS = (("eyes", ("eye_",)), ("neck", ("cervical",)),
                ("torso", ("lumbar", "thoracic")), ("root yaw", ("root_yaw",)),
                ("arms", ("clavicle", "shoulder", "elbow", "wrist")),
                ("legs", ("hip", "knee", "ankle")))
MOVED_DEG = 0.5


def pose_speeds(poses: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Linear speed (m/s) and angular speed (rad/s) along a (n, 4, 4) pose series,
    by backward differences (the angle of R_{k-1}^T R_k over dt; 0 at k = 0)."""
    n = len(poses)
    lin = np.zeros(n)
    ang = np.zeros(n)
    if n < 2:
        return lin, ang
    lin[1:] = np.linalg.norm(np.diff(poses[:, :3, 3], axis=0), axis=1) / dt
    rel = np.einsum("kji,kjl->kil", poses[:-1, :3, :3], poses[1:, :3, :3])
    cos = np.clip((np.trace(rel, axis1=1, axis2=2) - 1.0) / 2.0, -1.0, 1.0)
    ang[1:] = np.arccos(cos) / dt
    return lin, ang


def moved_joint_groups(names, q: np.ndarray) -> list[tuple[str, list[tuple[str, int]]]]:
    """[(group, [(joint, q column), ...]), ...] of the revolute joints whose range
    over the run exceeds :data:`MOVED_DEG` (root translations excluded)."""
    out = []
    for group, keys in JOINT_GROUPS:
        js = []
        for col, name in names:
            if any(k in name for k in keys):
                if np.degrees(np.ptp(q[:, col])) > MOVED_DEG:
                    js.append((name, col))
        if js:
            out.append((group, js))
    return out


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    plt.rcParams.update({"font.size": 9, "axes.grid": True, "grid.alpha": 0.3})
    return plt


def _segments(values: list) -> list[tuple[int, int, object]]:
    """Runs of equal values: (start index, end index exclusive, value)."""
    out = []
    start = 0
    for i in range(1, len(values) + 1):
        if i == len(values) or values[i] != values[start]:
            out.append((start, i, values[start]))
            start = i
    return out


def write_plots(rec: Recording, out: str | Path) -> list[Path]:
    """Write the four figures into ``out``; returns their paths."""
    plt = _plt()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    t = rec.times
    paths = []
    cams = [n[: -len(".error")] for n in rec.signal_names if n.endswith(".error")]
    actors = rec.actors

    fig, ax = plt.subplots(figsize=(8, 3.5))
    for c in cams:
        ax.semilogy(t, np.maximum(rec.signal(f"{c}.error")[:, 0], 1e-5), label=f"{c}")
    for a in actors:
        ax.semilogy(t, np.maximum(rec.signal(f"{a}.gaze_error")[:, 0], 1e-5),
                    ls="--", label=f"{a} (gaze)")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("‖s − s*‖ (normalised)")
    ax.set_title("Image errors of the tasks")
    ax.legend(loc="upper right", fontsize=8)
    paths.append(_save(fig, out / "image_errors.png"))

    n = max(1, len(cams))
    fig, axes = plt.subplots(n, 2, figsize=(9, 2.2 * n), squeeze=False, sharex=True)
    pose_names = set(rec.pose_names)
    for k, c in enumerate(cams):
        if c in pose_names:
            lin, ang = pose_speeds(rec.pose(c), rec.dt)
            axes[k, 0].plot(t, lin, label="|v| from poses")
            axes[k, 1].plot(t, np.degrees(ang), label="|ω| from poses")
        if f"{c}.twist" in rec.signal_names:
            tw = rec.signal(f"{c}.twist")
            axes[k, 0].plot(t, np.linalg.norm(tw[:, :3], axis=1), ls="--", lw=0.8,
                            label="|v| commanded")
            axes[k, 1].plot(t, np.degrees(np.linalg.norm(tw[:, 3:6], axis=1)), ls="--",
                            lw=0.8, label="|ω| commanded")
        axes[k, 0].set_ylabel(f"{c}\nspeed (m/s)")
        axes[k, 1].set_ylabel("angular speed (°/s)")
        axes[k, 0].legend(fontsize=7, loc="upper right")
        axes[k, 1].legend(fontsize=7, loc="upper right")
    axes[-1, 0].set_xlabel("time (s)")
    axes[-1, 1].set_xlabel("time (s)")
    fig.suptitle("Camera speeds (world frame)")
    paths.append(_save(fig, out / "velocities.png"))

    if actors:
        from servo.humanoid.model import load_humanoid  # Pinocchio (heavy): actors only

        h = load_humanoid()
        cols = [(h.q_index(j), j) for j in h.joint_names]
        groups = {a: moved_joint_groups([(c, j) for c, j in cols], rec.joints(a))
                  for a in actors}
        nrows = max(1, sum(len(g) for g in groups.values()))
    else:
        groups, nrows = {}, 1
    fig, axes = plt.subplots(nrows, 1, figsize=(8, 2.0 * nrows + 0.6), squeeze=False,
                             sharex=True)
    r = 0
    for a, gs in groups.items():
        q = rec.joints(a)
        for group, js in gs:
            for name, col in js:
                axes[r, 0].plot(t, np.degrees(q[:, col]), label=name)
            axes[r, 0].set_ylabel(f"{a}: {group} (°)")
            axes[r, 0].legend(fontsize=7, ncol=3, loc="upper right")
            r += 1
    axes[-1, 0].set_xlabel("time (s)")
    axes[0, 0].set_title("Joint angles of every joint that moved, by chain")
    paths.append(_save(fig, out / "joints.png"))

    metas = [rec.meta_at(i) for i in range(len(rec))]
    rows: list[tuple[str, list]] = [("live camera", [m["live_camera"] for m in metas])]
    res_names = sorted({r for m in metas for r in m["resources"]})
    for r in res_names:
        rows.append((f"{r} holder", [m["resources"].get(r) for m in metas]))
    mach = []
    for m in metas:
        for k in m["machines"]:
            if k not in mach:
                mach.append(k)
    names = {}  # instance -> the story's behaviour name (recording format 1.1)
    for m in metas:
        names.update(m.get("behaviours") or {})
    for k in mach:
        label = f"{names[k]} ({k})" if k in names else k
        rows.append((label, [m["machines"].get(k) for m in metas]))
    fig, ax = plt.subplots(figsize=(10, 0.45 * len(rows) + 1.2))
    cmap = plt.get_cmap("tab20")
    colours: dict = {}
    dt = rec.dt
    for y, (_label, vals) in enumerate(reversed(rows)):
        for a, b, v in _segments(vals):
            if v is None:
                continue
            col = colours.setdefault(v, cmap(len(colours) % 20))
            ax.barh(y, (b - a) * dt, left=t[a], height=0.8, color=col, edgecolor="white")
            if (b - a) * dt > 0.06 * (t[-1] + dt):
                ax.text(t[a] + 0.1, y, str(v).split("#")[0], va="center", fontsize=7)
    ax.set_yticks(range(len(rows)), [r[0] for r in reversed(rows)])
    ax.set_xlabel("time (s)")
    ax.set_title("Timeline: live camera, resource holders, machine states")
    ax.grid(axis="y", visible=False)
    paths.append(_save(fig, out / "timeline.png"))
    return paths


def _save(fig, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    import matplotlib.pyplot as plt

    plt.close(fig)
    return path
