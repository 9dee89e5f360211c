# The conversational agent (thesis §7.1, digest §2.4): a head-and-shoulders avatar
# whose gaze follows a user's face.  The face boxes come from a JSON-lines stream
# (`faces/demo.jsonl`, or `--param faces=-` to read them from standard input, one
# {"t", "x", "y", "w", "h"} per line in pixels of cam_user), or from OpenCV's Haar
# face detector on a video file (`--param faces=clip.avi`) or a webcam
# (`--param faces=webcam:0`).  cam_user stands for the webcam above the screen: at
# the screen (cam_avatar), looking at the user, away from the avatar.
#
#   director run stories/conversation --out runs/conversation
#   python -m director.face_replay side-by-side runs/conversation   # avatar | input
version: 1
title: The conversational agent
description: An avatar looks at you -- its gaze follows your face.
duration: 20.0
dt: 0.04
seed: 7
render: {width: 640, height: 360, fps: 25}

parameters:
  faces: {type: text, default: faces/demo.jsonl, doc: "the face boxes: a .jsonl file, - (stdin), a video file or webcam:N"}
  shy: {type: number, default: 0.3, min: 0, max: 1, doc: how often the avatar glances away}

scene:
  background: [0.12, 0.13, 0.16]
  ambient: [0.4, 0.4, 0.4]
  objects:
    - {name: floor, type: plane, size: [6, 6], color: [0.4, 0.36, 0.32]}
    - {name: back_wall, type: box, size: [6, 0.2, 3], position: [0, 1.6, 1.5], color: [0.55, 0.62, 0.7]}
    - {name: poster, type: text, text: "hello", width: 1.0, height: 0.5, font_size: 48, text_color: [1, 1, 1],
       color: [0.2, 0.3, 0.5], position: [0.9, 1.49, 1.9], facing: [0, -1, 0]}
  lights:
    - {name: key, type: point, position: [0.8, -1.4, 2.4], intensity: 6}
    - {name: fill, type: directional, position: [0, -3, 2], look_at: [0, 0, 1.4], intensity: 2}

cameras:
  - {name: cam_avatar, position: [0, -1.0, 1.5], look_at: [0, 0, 1.42], fov: 30}
  - {name: cam_user, position: [0, -1.0, 1.5], look_at: [0, -3, 1.5], fov: 60, size: [640, 480]}

actors:
  - name: ana
    position: [0, 0]
    heading: -90
    eyelids: relaxed
    blink_rate: 18
    look: {shirt: [0.3, 0.55, 0.45], hair: [0.25, 0.12, 0.06], hair_style: long}

behaviours:
  - name: converse
    file: behaviours/conversation.hpts
    machine: Converse
    agent: ana

resources:
  - {name: viewpoint, initial: cam_avatar}
  - {name: vision, per: actor}
