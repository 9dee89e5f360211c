# A shop shelf: Lea scans the shelf for the cookies (Search: random points of the
# shelf until a `seen` event names them -- her eye view is rendered at 5 Hz and
# its saliency fixations name what they land on), then picks them up looking at
# them and puts them down further along the shelf looking at the spot
# (GraspAttention, priority 3).  Meanwhile a red balloon drifting by competes for
# her eyes (Distraction): it may win during the search, never during the grasp.
version: 1
title: The shop shelf
description: a shopper searches a shelf, is distracted by a balloon, takes the cookies and puts them down
duration: 24.0
dt: 0.04
seed: 11
render: {width: 480, height: 270, fps: 25}

scene:
  background: [0.3, 0.3, 0.32]
  ambient: [0.45, 0.45, 0.45]
  objects:
    - {name: floor, type: plane, size: [10, 10], color: [0.55, 0.52, 0.48]}
    - {name: shelf, type: box, size: [2.0, 0.08, 1.9], position: [0, 0.72, 0.95], color: [0.5, 0.5, 0.55], info: {tags: [shelf]}}
    - {name: board_low, type: box, size: [2.0, 0.45, 0.04], position: [0, 0.48, 0.82], color: [0.6, 0.6, 0.65]}
    - {name: board_high, type: box, size: [2.0, 0.45, 0.04], position: [0, 0.48, 1.32], color: [0.6, 0.6, 0.65]}
    - {name: tea, type: box, size: [0.15, 0.1, 0.22], position: [-0.6, 0.45, 1.45], color: [0.2, 0.45, 0.25], info: {tags: [product]}}
    - {name: jam, type: cylinder, radius: 0.05, height: 0.12, position: [-0.3, 0.45, 1.40], color: [0.55, 0.1, 0.15], info: {tags: [product]}}
    - {name: cookies, type: box, size: [0.2, 0.07, 0.27], position: [0.22, 0.40, 1.475], color: [0.95, 0.6, 0.1],
       info: {tags: [product, cookies], graspable: true, look: {label: [0.0, -0.036, 0.0]}}}
    - {name: rice, type: box, size: [0.15, 0.1, 0.25], position: [0.6, 0.45, 1.465], color: [0.85, 0.85, 0.8], info: {tags: [product]}}
    - {name: soap, type: box, size: [0.12, 0.08, 0.18], position: [-0.45, 0.45, 0.93], color: [0.3, 0.4, 0.8], info: {tags: [product]}}
    - {name: balloon, type: sphere, radius: 0.25, position: [-2.5, 1.5, 2.3], color: [1.0, 0.12, 0.08], info: {tags: [toy, moving]}}
  lights:
    - {name: ceiling, type: directional, position: [0, -3, 4], look_at: [0, 0.6, 1.0], intensity: 3.0}

cameras:
  - {name: cam_shop, position: [1.6, -2.2, 1.7], look_at: [0.0, 0.4, 1.3], fov: 50}

actors:
  - name: lea
    position: [0.0, 0.04]
    heading: 90
    blink_rate: 17
    params: {distractibility: 0.9, self_confidence: 0.5, confidence_in_memory: 0.5, eye_rate: 5, attentive: true}

behaviours:
  - name: shop
    file: "@behaviours/perception.hpts"
    machine: Shopper
    agent: lea
    args: {shelf: shelf, sought: cookies, place: [0.0, 0.40, 1.36]}

timeline:
  # the balloon drifts across above the shelf at 1.5 s (during the search) and
  # back at 6 s (during the grasp)
  - {at: 1.5, move: balloon, path: {points: [[-2.5, 1.5, 2.3], [0.0, 1.4, 2.25], [2.5, 1.5, 2.3]], duration: 5.0}}
  - {at: 6.0, move: balloon, path: {points: [[2.5, 1.5, 2.3], [0.0, 1.4, 2.25], [-2.5, 1.5, 2.3]], duration: 5.0}}

resources:
  - {name: viewpoint, initial: cam_shop}
  - {name: vision, per: actor}
