"""ViSP- and Corke-compatible configurations: reproduce their IBVS examples in a few lines.

The servo's own defaults suit the engine (``VisualTask``: precision 1e-2 on ‖e‖, a 0.5
normalised margin around the image, the exact exponential pose update).  A
:class:`Convention` gathers everything that changes an example's numbers:

==================  =========================================  ==========================
                    ``VISP`` (tutorial-ibvs-4pts)              ``CORKE`` (RVC3 §15.2.2)
==================  =========================================  ==========================
gain λ              0.5 (``vpServo::setLambda``)               0.08 (``IBVS(lmbda=)``)
stopping rule       first measured ‖e‖² < 1e-4 (normalised),   ‖e‖ < 0.5 px (``eterm``),
                    that step's twist not applied              that step's twist applied
field of view       not checked (``margin=None``)              not checked
saturation          0.2 m/s, 0.7 rad/s, uniform scaling        none
                    (``vpRobot::saturateVelocities``)
time step           0.04 s (``vpSimulatorCamera``)             1 (one step = one Delta)
pose update         ``wMc ← wMc·exp(T dt)``                    ``pose ← pose·Delta(v)``,
                    (:func:`servo.se3.exp_se3`)                first order, re-normalised
                                                               (:func:`servo.se3.exp_se3_first_order`)
==================  =========================================  ==========================

Usage (ViSP's tutorial)::

    task = compat.visual_task(Points(square), cdMo, compat.VISP)
    run = compat.run(compat.servo(task, compat.VISP), cMo, compat.VISP)
    run.iterations  # 191, as ViSP

A pixel stopping rule (``precision_px``) needs the camera's intrinsics
(:class:`servo.camera.CameraParameters`); desired features in pixels convert with
``camera.features(uv)``.  ``tools/experiments/visp_camera.py`` and
``tools/experiments/corke_ibvs.py`` reproduce both examples.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

import numpy as np

from .camera import CameraParameters
from .law import Servo, VisualTask
from .se3 import move_camera

__all__ = ["Convention", "VISP", "CORKE", "visual_task", "servo", "run", "Run"]


@dataclass(frozen=True)
class Convention:
    """How a library runs image-based visual servoing (see the module table)."""

    name: str
    gain: float
    precision: float | None = None  # stop when ‖e‖ < precision (normalised units)
    precision_px: float | None = None  # … or when ‖e‖ < precision_px pixels (a camera needed)
    margin: float | None = None  # VisualTask's field-of-view margin (None: not checked)
    v_max: float | None = None
    w_max: float | None = None
    dt: float = 1.0
    update: str = "exponential"  # or "first_order"
    move_on_converged: bool = False  # apply the twist of the step that met the stopping rule

    def __post_init__(self) -> None:
        if (self.precision is None) == (self.precision_px is None):
            raise ValueError("a Convention needs exactly one of precision, precision_px")
        if self.update not in ("exponential", "first_order"):
            raise ValueError(f"update must be 'exponential' or 'first_order', got {self.update!r}")

    def replace(self, **changes) -> Convention:
        """A copy with some settings changed (``VISP.replace(gain=0.8)``)."""
        return dataclasses.replace(self, **changes)

    def stop_precision(self, camera: CameraParameters | None = None) -> float:
        """The stopping rule's threshold on ‖e‖ in normalised units."""
        if self.precision is not None:
            return float(self.precision)
        if camera is None:
            raise ValueError(
                f"the {self.name} convention stops on a pixel error ({self.precision_px} px): "
                "give the camera's CameraParameters"
            )
        return camera.to_normalized_distance(self.precision_px)


#: ViSP's tutorial-ibvs-4pts with vpSimulatorCamera (counts 191 / 211 / 203 for the
#: current / desired / mean interaction matrix)
VISP = Convention(
    "visp", gain=0.5, precision=1e-2, margin=None, v_max=0.2, w_max=0.7, dt=0.04,
    update="exponential", move_on_converged=False,
)  # fmt: skip

#: Corke's machinevision-toolbox IBVS (RVC3 §15.2.2): λ = 0.08, eterm 0.5 px, SE3.Delta
CORKE = Convention(
    "corke", gain=0.08, precision_px=0.5, margin=None, dt=1.0, update="first_order",
    move_on_converged=True,
)  # fmt: skip


def visual_task(
    features,
    desired,
    convention: Convention,
    camera: CameraParameters | None = None,
    interaction: str = "current",
    gain=None,
    **kwargs,
) -> VisualTask:
    """A :class:`VisualTask` with the convention's precision, margin and gain (``gain``
    overrides it); ``camera`` sets the image bounds and converts a pixel precision; other
    ``VisualTask`` options (``desired_interaction``, ``rcond``) pass through."""
    image: dict[str, Any] = {} if camera is None else {"image": camera.image_half_extent()}
    return VisualTask(
        features,
        desired,
        interaction=interaction,
        gain=convention.gain if gain is None else gain,
        precision=convention.stop_precision(camera),
        margin=convention.margin,
        **image,
        **kwargs,
    )


def servo(task: VisualTask, convention: Convention, **kwargs) -> Servo:
    """A :class:`Servo` with the convention's saturation (other ``Servo`` options pass)."""
    return Servo(task, v_max=convention.v_max, w_max=convention.w_max, **kwargs)


@dataclass
class Run:
    """A simulated run: ``iterations`` (twists applied before the stopping rule held;
    None if it never did within ``max_iter``), the final pose and the histories."""

    iterations: int | None
    cMo: np.ndarray
    errors: np.ndarray  # (k, m): e1 per measured step
    twists: np.ndarray  # (k', 6): the twists applied
    values: np.ndarray  # (k, m): s per measured step


def run(servo_: Servo, cMo, convention: Convention, max_iter: int = 2000) -> Run:
    """Simulate the camera: measure, stop by the convention's rule, move by its update.

    Each iteration computes the twist at the current pose; when ``‖e‖`` is below the
    task's precision the run stops — after moving once more when the convention does
    so (Corke) — and ``iterations`` counts the steps before that one (ViSP's count)."""
    cMo = np.asarray(cMo, dtype=float).copy()
    prec2 = servo_.task.precision**2
    errors, twists, values = [], [], []
    done = None
    for it in range(int(max_iter)):
        r = servo_.compute(cMo, t=it * convention.dt)
        errors.append(r.error.copy())
        values.append(r.value.copy())
        converged = float(r.error @ r.error) < prec2
        if converged and not convention.move_on_converged:
            done = it
            break
        twists.append(r.twist.copy())
        cMo = move_camera(cMo, r.twist, convention.dt, convention.update)
        if converged:
            done = it
            break
    return Run(done, cMo, np.array(errors), np.array(twists).reshape(-1, 6), np.array(values))
