"""Write demo.jsonl: a user's face boxes at 10 Hz for 20 s, in pixels of the story's
user camera (640x480): the face drifts left and right, comes closer and backs away,
and leaves the image for 1.5 s (12 .. 13.5 s).  Run from the project root:

    .venv/bin/python stories/conversation/faces/make_demo.py
"""

import json
import math
from pathlib import Path

out = []
for k in range(200):
    t = round(0.1 * k, 2)
    if 12.0 <= t < 13.5:
        continue
    w = 95 + 35 * math.sin(2 * math.pi * t / 10.0)
    cx = 320 + 190 * math.sin(2 * math.pi * t / 8.0)
    cy = 220 + 50 * math.sin(2 * math.pi * t / 5.0)
    out.append({"t": t, "x": round(cx - w / 2, 1), "y": round(cy - w / 2, 1),
                "w": round(w, 1), "h": round(w, 1)})
path = Path(__file__).with_name("demo.jsonl")
path.write_text("".join(json.dumps(b) + "\n" for b in out), encoding="utf-8")
print("wrote", path, len(out), "boxes")
