"""ViSP's IBVS tutorial counts, matched exactly (issue 3 §2), and the experiment's JSON."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import load_tool, run_tool_json

from servo.features import Points
from servo.law import AdaptiveGain, ConstantGain, Servo, VisualTask
from servo.se3 import exp_se3, from_translation_thetau

SCRIPT = "tools/experiments/visp_tutorial.py"

# Published by the issue (ViSP tutorial-ibvs-4pts conventions): iterations applied before
# the first measured ‖e‖² < 1e-4.
EXPECTED = {
    "constant": {"current": 191, "desired": 211, "mean": 203},
    "adaptive": {"current": 91, "desired": 101, "mean": 96},
}


def _count(mode, gain):
    square = np.array([[-0.1, -0.1, 0], [0.1, -0.1, 0], [0.1, 0.1, 0], [-0.1, 0.1, 0]])
    cdMo = from_translation_thetau([0, 0, 0.75], [0, 0, 0])
    cMo = from_translation_thetau([0.15, -0.1, 1.0], np.radians([10, -10, 50]))
    servo = Servo(VisualTask(Points(square), cdMo, mode, gain, margin=None), v_max=0.2, w_max=0.7)
    for it in range(1000):
        r = servo.compute(cMo)
        if r.error @ r.error < 1e-4:
            return it
        cMo = exp_se3(-r.twist, 0.04) @ cMo
    return None


@pytest.mark.parametrize("mode", ["current", "desired", "mean"])
@pytest.mark.parametrize(
    "gname,gain", [("constant", ConstantGain(0.5)), ("adaptive", AdaptiveGain(4.0, 0.4, 30.0))]
)
def test_visp_tutorial_counts(gname, gain, mode):
    assert _count(mode, gain) == EXPECTED[gname][mode]


def test_experiment_run_and_json(tmp_path):
    assert load_tool(SCRIPT).run() == EXPECTED
    assert run_tool_json(SCRIPT, "--out", str(tmp_path)) == EXPECTED
    pngs = sorted(tmp_path.glob("*.png"))
    assert [p.name for p in pngs] == ["visp_tutorial_adaptive.png", "visp_tutorial_constant.png"]
    import imageio.v3 as iio

    img = iio.imread(pngs[0])
    assert img.shape[0] > 300 and img.std() > 10  # a drawn figure, not a blank canvas
