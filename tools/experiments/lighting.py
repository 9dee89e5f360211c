"""The "photography" problem (thesis §2.6, eq 2.24–2.29, Fig 2.23–2.25), on images
rendered with pyrender (offscreen, EGL; tools/experiments/_render.py).

1. ``sphere`` — a sphere under a directional light; the camera moves: primary task a
   sphere feature (centring + distance, 3 DoF), secondary task the luminance
   criterion (eq 2.24). Expected: the camera ends between the light and the object
   (``angle_to_light_deg`` small, the mean intensity rises).
2. ``statue`` — a generated bumpy bust, the camera still, the light moving as a
   virtual camera focused on the statue (eq 2.29): once with the luminance criterion,
   once with the contrast criterion (eq 2.25). Luminance brings the light to the
   camera's side (flat, bright); contrast keeps it to the side (grazing, shaded).
3. ``follow`` — after the luminance optimum the camera turns 60° around the statue;
   the light follows, keeping the statue lit.

The secondary-task gradients are central differences of the rendered cost along the
twist directions (``gradient="finite"`` of servo.secondary.lighting, 12 renders per
iteration); ``image_gradient`` repeats the sphere and the statue with the thesis's
image-gradient forms (eq 2.24, 2.27–2.28, carried to the light by eq 2.29), one render
per iteration.

    .venv/bin/python tools/experiments/lighting.py --out DIR [--json]
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

import trimesh  # noqa: E402
from _common import parse, pyplot, report, save_figure  # noqa: E402
from _render import TargetRenderer, bumpy_bust  # noqa: E402

from servo.features import Sphere  # noqa: E402
from servo.law import Servo, VisualTask  # noqa: E402
from servo.se3 import exp_se3, from_translation_thetau, look_at  # noqa: E402
from servo.secondary import camera_position  # noqa: E402
from servo.secondary.lighting import (  # noqa: E402
    CameraLighting,
    LightLighting,
    criterion_cost,
)

LIGHT_POS = np.array([0.0, 3.0, 2.0])  # the sphere's light: from +y, above


def _angle(a, b) -> float:
    c = float(a @ b / (np.linalg.norm(a) * np.linalg.norm(b)))
    return float(np.degrees(np.arccos(np.clip(c, -1.0, 1.0))))


def _servo(radius: float, distance: float, secondary, lam: float = 1.0) -> Servo:
    task = VisualTask(Sphere([0.0, 0.0, 0.0], radius),
                      from_translation_thetau([0, 0, distance], [0, 0, 0]), gain=lam,
                      margin=None, precision=1e-9)
    return Servo(task, secondary, v_max=1.0, w_max=1.0)


def sphere_case(n_ticks: int = 120, dt: float = 0.1, size=(48, 48), weight: float = 40.0,
                gradient: str = "finite"):
    """Camera moves around a lit sphere; returns metrics and histories."""
    rend = TargetRenderer(trimesh.creation.icosphere(3, 0.5), size=size)
    lMw = look_at(LIGHT_POS, [0.0, 0.0, 0.0])
    task = CameraLighting(rend, lMw, "luminance", gradient=gradient, weight=weight)
    servo = _servo(0.5, 3.0, [task])
    cMw = look_at([3.0, -0.5, 0.3], [0.0, 0.0, 0.0])
    lum, ang, cams = [], [], []
    for k in range(n_ticks):
        r = servo.compute(cMw, k * dt, cMw=cMw)
        cam = camera_position(cMw)
        lum.append(-criterion_cost(rend(cMw, lMw), "luminance"))
        ang.append(_angle(cam, LIGHT_POS))
        cams.append(cam)
        cMw = exp_se3(-r.twist, dt) @ cMw
    first, last = rend(look_at([3.0, -0.5, 0.3], [0, 0, 0]), lMw), rend(cMw, lMw)
    rend.close()
    return ({"angle_to_light_start_deg": round(ang[0], 2),
             "angle_to_light_deg": round(ang[-1], 2),
             "intensity_start": round(lum[0], 4), "intensity_end": round(lum[-1], 4)},
            {"lum": np.array(lum), "ang": np.array(ang), "cam": np.array(cams),
             "first": first.intensity, "last": last.intensity})


def statue_case(criterion: str, n_ticks: int = 80, dt: float = 0.1, size=(48, 48),
                weight: float | None = None, follow_ticks: int = 0, turn_deg: float = 60.0,
                gradient: str = "finite"):
    """The light moves (virtual camera focused on the statue) for a still, then moving,
    camera. Returns metrics and histories."""
    rend = TargetRenderer(bumpy_bust(), size=size, yfov=0.7)
    cam_dist, cam_h = 2.6, 0.3

    def cam_pose(t):
        a = -np.pi / 2
        if t > n_ticks * dt:
            s = min(1.0, (t - n_ticks * dt) / max(follow_ticks * dt, 1e-9))
            a += np.radians(turn_deg) * s
        return look_at([cam_dist * np.cos(a), cam_dist * np.sin(a), cam_h], [0, 0, 0.1])

    w = weight if weight is not None else (40.0 if criterion == "luminance" else 0.5)
    task = LightLighting(rend, cam_pose, criterion, gradient=gradient, weight=w)
    servo = _servo(0.6, 3.0, [task])
    lMw = look_at([2.6, -1.0, 1.2], [0.0, 0.0, 0.0])  # light from the side at first
    lum, con, ang, lights = [], [], [], []
    for k in range(n_ticks + follow_ticks):
        t = k * dt
        r = servo.compute(lMw, t, cMw=lMw)
        cMw = cam_pose(t)
        v = rend(cMw, lMw)
        lum.append(-criterion_cost(v, "luminance"))
        con.append(-criterion_cost(v, "contrast"))
        ang.append(_angle(camera_position(lMw), camera_position(cMw)))
        lights.append(camera_position(lMw))
        lMw = exp_se3(-r.twist, dt) @ lMw
    last = rend(cam_pose((n_ticks - 1) * dt), lMw).intensity
    rend.close()
    return ({"luminance": round(lum[n_ticks - 1], 4), "contrast": round(con[n_ticks - 1], 3),
             "light_camera_angle_deg": round(ang[n_ticks - 1], 2)},
            {"lum": np.array(lum), "con": np.array(con), "ang": np.array(ang),
             "light": np.array(lights), "image": last})


def run(n_sphere: int = 120, n_statue: int = 80, n_follow: int = 60, size=(48, 48),
        keep: bool = False) -> dict:
    out, hist = {}, {}
    out["sphere"], hist["sphere"] = sphere_case(n_sphere, size=size)
    out["statue"] = {}
    for crit in ("luminance", "contrast"):
        out["statue"][crit], hist[crit] = statue_case(crit, n_statue, size=size)
    m, h = statue_case("luminance", n_statue, size=size, follow_ticks=n_follow)
    lum = h["lum"]
    out["follow"] = {"luminance_before_move": round(float(lum[n_statue - 1]), 4),
                     "luminance_min_during_move": round(float(lum[n_statue:].min()), 4),
                     "luminance_end": round(float(lum[-1]), 4),
                     "light_camera_angle_end_deg": round(float(h["ang"][-1]), 2)}
    hist["follow"] = h
    # the thesis's image-gradient forms (eq 2.24, 2.27–2.29): one render per iteration
    out["image_gradient"] = {"sphere": sphere_case(n_sphere, size=size, gradient="image")[0]}
    for crit in ("luminance", "contrast"):
        out["image_gradient"][f"statue_{crit}"] = statue_case(crit, n_statue, size=size,
                                                              gradient="image")[0]
    if keep:
        out["_hist"] = hist
    return out


def plot(hist: dict, out: Path, n_statue: int) -> list[Path]:
    plt = pyplot()

    h = hist["sphere"]
    fig, axes = plt.subplots(1, 4, figsize=(16, 4))
    axes[0].imshow(h["first"], cmap="gray", vmin=0, vmax=1)
    axes[0].set_title("(a) first view")
    axes[1].imshow(h["last"], cmap="gray", vmin=0, vmax=1)
    axes[1].set_title("(a) last view")
    for a in axes[:2]:
        a.axis("off")
    axes[2].plot(h["lum"])
    axes[2].set_title("(b) mean intensity of the sphere")
    axes[2].set_xlabel("iteration")
    axes[3].plot(h["ang"])
    axes[3].set_title("(c) angle camera / light seen from the sphere (°)")
    axes[3].set_xlabel("iteration")
    for a in axes[2:]:
        a.grid(True, alpha=0.3)
    fig.suptitle("Lighting a sphere: the camera moves to the light's side (cf. Fig 2.23)")
    p1 = save_figure(fig, out / "lighting_sphere.png")

    fig, axes = plt.subplots(1, 4, figsize=(16, 4))
    axes[0].imshow(hist["luminance"]["image"], cmap="gray", vmin=0, vmax=1)
    axes[0].set_title("statue, luminance criterion")
    axes[1].imshow(hist["contrast"]["image"], cmap="gray", vmin=0, vmax=1)
    axes[1].set_title("statue, contrast criterion")
    for a in axes[:2]:
        a.axis("off")
    for crit in ("luminance", "contrast"):
        axes[2].plot(hist[crit]["ang"], label=f"{crit} criterion")
    axes[2].set_title("angle light / camera seen from the statue (°)")
    axes[2].legend(fontsize=8)
    f = hist["follow"]
    axes[3].plot(f["lum"], label="mean intensity")
    axes[3].axvline(n_statue, color="grey", ls=":", label="camera starts turning")
    axes[3].plot(f["ang"] / 180.0, label="light/camera angle / 180°")
    axes[3].set_title("the camera turns 60°, the light follows")
    axes[3].legend(fontsize=8)
    for a in axes[2:]:
        a.set_xlabel("iteration")
        a.grid(True, alpha=0.3)
    fig.suptitle("Lighting a statue by moving the light (cf. Fig 2.24, 2.25)")
    p2 = save_figure(fig, out / "lighting_statue.png")
    return [p1, p2]


def main(argv=None) -> int:
    args = parse(__doc__, __file__, argv, quick=True)
    res = (run(n_sphere=6, n_statue=4, n_follow=4, size=(32, 32), keep=True) if args.quick
           else run(keep=True))
    hist = res.pop("_hist")
    figs = plot(hist, args.out, 4 if args.quick else 80)
    s = res["sphere"]
    print(f"sphere: angle camera/light {s['angle_to_light_start_deg']:.1f}° → "
          f"{s['angle_to_light_deg']:.1f}°, intensity {s['intensity_start']:.3f} → "
          f"{s['intensity_end']:.3f}")
    for crit, m in res["statue"].items():
        print(f"statue, {crit:9s}: luminance {m['luminance']:.3f}, contrast {m['contrast']:.2f},"
              f" light/camera angle {m['light_camera_angle_deg']:.1f}°")
    f = res["follow"]
    print(f"follow: luminance {f['luminance_before_move']:.3f} before, ≥ "
          f"{f['luminance_min_during_move']:.3f} while the camera turns, {f['luminance_end']:.3f}"
          f" at the end (light/camera angle {f['light_camera_angle_end_deg']:.1f}°)")
    ig = res["image_gradient"]
    lum_a = ig["statue_luminance"]["light_camera_angle_deg"]
    con_a = ig["statue_contrast"]["light_camera_angle_deg"]
    print(f"image-gradient forms: sphere → {ig['sphere']['angle_to_light_deg']:.1f}° from the "
          f"light; statue light/camera angle {lum_a:.1f}° (luminance), {con_a:.1f}° (contrast)")
    report(res, args.json, figs)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
