"""Story keys of perception: actors' cognitive parameters and informed objects.

Actor keys (``actors[].params``, thesis §6.2.2 cognitive parameters; read by the
behaviours as machine parameters of the same name and by
:mod:`director.perception.eyes`):

=======================  ===========  ==========================================
key                      range        meaning
=======================  ===========  ==========================================
``attentive``            bool         render the eye view even before a behaviour
                                      asks for a saliency map
``fov``                  (0, 180)     the eye view's field of view, deg (120)
``eye_rate``             (0, 30]      eye renders per second (5)
``depth_weight``         [0, 1]       near is more salient (0.5)
``centre_sigma``         > 0          centre Gaussian width, deg (40)
``distractibility``      [0, 1]       exogenous attention's pull (0.5)
``anticipation``         [0, 1]       how far ahead the walker looks (0.5)
``self_confidence``      [0, 1]       steadier, longer gazes (0.5)
``confidence_in_memory`` [0, 1]       how long seen objects stay remembered (0.5)
``confidence``           [0, 1]       confidence in the ground (Fig 6.5) (0.5)
``shyness``              [0, 1]       conversation: more gaze away (0.5)
``interest``             a tag        objects carrying it weigh double in the map
=======================  ===========  ==========================================

Informed objects (``objects[].info``, thesis §6.4: semantic information lives in the
objects): ``tags`` (a list of words) and ``look``, the "how to look at me" hint, in
the object's own frame (metres): ``{eyes: [[x,y,z], [x,y,z]]}`` (a face),
``{label: [x,y,z]}`` (a product), ``{corners: [4 points], reading_distance: d}`` (a
sign, readable within d m).  Mistakes are ``story.yaml:line: message`` errors.
"""

from __future__ import annotations

import math

import numpy as np

from director.errors import did_you_mean as _did_you_mean

UNIT = ("distractibility", "anticipation", "self_confidence", "confidence_in_memory",
        "confidence", "shyness", "depth_weight")
#: every perception key of an actor's params (the table above)
ACTOR_KEYS = ("attentive", "fov", "eye_rate", "depth_weight", "centre_sigma",
              "distractibility", "anticipation", "self_confidence", "confidence_in_memory",
              "confidence", "shyness", "interest")


#: the JSON Schema of the perception keys (stories/story.schema.json; the same ranges
#: as :func:`check_actor_params`)
ACTOR_KEY_SCHEMA: dict = {
    **{k: {"type": "number", "minimum": 0, "maximum": 1} for k in UNIT},
    "attentive": {"type": "boolean", "description": "render the eye view even before a "
                  "behaviour asks for a saliency map"},
    "fov": {"type": "number", "exclusiveMinimum": 0, "exclusiveMaximum": 180,
            "default": 120, "description": "the eye view's field of view, deg"},
    "eye_rate": {"type": "number", "exclusiveMinimum": 0, "maximum": 30, "default": 5,
                 "description": "eye renders per second"},
    "centre_sigma": {"type": "number", "exclusiveMinimum": 0, "default": 40,
                     "description": "centre Gaussian width, deg"},
    "interest": {"type": "string", "description": "a tag: objects carrying it weigh "
                 "double in the saliency map"},
}
assert set(ACTOR_KEY_SCHEMA) == set(ACTOR_KEYS)


def _num(v) -> float | None:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        return None
    return float(v)


def check_actor_params(params: dict, err) -> None:
    """Report bad perception keys of one actor's params: ``err(key, message)``
    (the message starts with the key)."""
    for k in UNIT:
        if k in params:
            x = _num(params[k])
            if x is None or not 0.0 <= x <= 1.0:
                err(k, f"{k}: must be a number in [0, 1], got {params[k]!r}")
    if "fov" in params:
        x = _num(params["fov"])
        if x is None or not 0.0 < x < 180.0:
            err("fov", f"fov: the eye's field of view must be in (0, 180) "
                       f"degrees, got {params['fov']!r}")
    if "eye_rate" in params:
        x = _num(params["eye_rate"])
        if x is None or not 0.0 < x <= 30.0:
            err("eye_rate", f"eye_rate: eye renders per second must be in "
                            f"(0, 30], got {params['eye_rate']!r}")
    if "centre_sigma" in params:
        x = _num(params["centre_sigma"])
        if x is None or x <= 0:
            err("centre_sigma", f"centre_sigma: must be a positive angle, got "
                                f"{params['centre_sigma']!r}")
    if "attentive" in params and not isinstance(params["attentive"], bool):
        err("attentive", f"attentive: true or false, got {params['attentive']!r}")
    if "interest" in params and not isinstance(params["interest"], str):
        err("interest", f"interest: a tag (a word), got {params['interest']!r}")


def _point(v) -> bool:
    return isinstance(v, list) and len(v) == 3 and all(_num(x) is not None for x in v)


def check_info(info: dict, err) -> None:
    """Report bad informed-object keys: ``err(key, message)`` (the message starts
    with the key)."""
    if "tags" in info:
        t = info["tags"]
        if not (isinstance(t, list) and all(isinstance(x, str) and x for x in t)):
            err("tags", f"tags: expected a list of words, got {t!r}")
    if "look" not in info:
        return
    lk = info["look"]
    if not isinstance(lk, dict) or not lk:
        err("look", f"look: expected a mapping (eyes, label, or corners with "
                    f"reading_distance), got {lk!r}")
        return
    known = ("eyes", "label", "corners", "reading_distance")
    for k in lk:
        if k not in known:
            err("look", f"look: unknown hint '{k}'; one of {', '.join(known)}")
    if "eyes" in lk and not (isinstance(lk["eyes"], list) and len(lk["eyes"]) == 2 and
                             all(_point(p) for p in lk["eyes"])):
        err("look", "look.eyes: expected two points [x, y, z]")
    if "label" in lk and not _point(lk["label"]):
        err("look", "look.label: expected a point [x, y, z]")
    if "corners" in lk and not (isinstance(lk["corners"], list) and len(lk["corners"]) == 4
                                and all(_point(p) for p in lk["corners"])):
        err("look", "look.corners: expected 4 points [x, y, z]")
    if "reading_distance" in lk:
        x = _num(lk["reading_distance"])
        if x is None or x <= 0:
            err("look", f"look.reading_distance: must be a positive distance, "
                        f"got {lk['reading_distance']!r}")


def check_interest(actors, objects, err) -> None:
    """An actor's ``interest`` tag must be carried by some object: ``err(actor, msg)``."""
    tags = sorted({t for o in objects if isinstance(o.info, dict)
                   for t in (o.info.get("tags") or []) if isinstance(t, str)})
    for a in actors:
        tag = a.params.get("interest")
        if isinstance(tag, str) and tag not in tags:
            err(a, f"actor '{a.name}'.params: interest: unknown tag '{tag}'"
                   f"{_did_you_mean(tag, tags)}; the objects' tags: {', '.join(tags) or 'none'}")


def look_point(info) -> np.ndarray | None:
    """The point (object frame) an informed object asks to be looked at, or None."""
    if not isinstance(info, dict) or not isinstance(info.get("look"), dict):
        return None
    lk = info["look"]
    if "eyes" in lk:
        return np.mean(np.asarray(lk["eyes"], dtype=float), axis=0)
    if "label" in lk:
        return np.asarray(lk["label"], dtype=float)
    if "corners" in lk:
        return np.mean(np.asarray(lk["corners"], dtype=float), axis=0)
    return None
