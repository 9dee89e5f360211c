# A street: Ana walks along the pavement, surveying the ground ahead (thesis
# Fig 6.5, confidence in the ground 0.2: a glance about every 3 s) while what
# she sees competes for her eyes (Fig 6.13): a bright red ball rolls across
# the street at 5 s and a yellow sign stands by the shop; she looks, then
# resumes.  Ben, standing by the shop door, watches the street (exogenous
# attention only).  Both are attentive: their eye views are rendered at 5 Hz
# and their saliency maps computed, with or without the film.
version: 1
title: The street
description: a walker glances at the ground, is distracted by a rolling ball, and resumes
duration: 20.0
dt: 0.04
seed: 21
render: {width: 640, height: 360, fps: 25}

scene:
  background: [0.62, 0.72, 0.85]
  ambient: [0.4, 0.4, 0.4]
  objects:
    - {name: road, type: plane, size: [40, 8], position: [0, -4.5, 0], color: [0.25, 0.25, 0.27], info: {tags: [ground]}}
    - {name: pavement, type: box, size: [40, 3.0, 0.12], position: [0, 1.0, 0.06], color: [0.55, 0.53, 0.5], info: {tags: [ground]}}
    - {name: kerb, type: box, size: [40, 0.2, 0.16], position: [0, -0.55, 0.08], color: [0.7, 0.7, 0.68], info: {tags: [ground, kerb]}}
    - {name: shop, type: box, size: [8, 0.5, 3.5], position: [4, 2.8, 1.75], color: [0.6, 0.45, 0.35]}
    - {name: window, type: box, size: [3, 0.1, 1.6], position: [3, 2.5, 1.4], color: [0.3, 0.4, 0.5], info: {tags: [shop]}}
    - {name: lamp_post, type: cylinder, radius: 0.08, height: 4.0, position: [-2, -0.2, 2.0], color: [0.2, 0.22, 0.2]}
    - name: sign
      type: box
      size: [0.9, 0.06, 0.6]
      position: [7.5, 2.4, 2.2]
      color: [0.95, 0.85, 0.1]
      info:
        tags: [sign]
        look: {corners: [[-0.45, -0.03, 0.3], [0.45, -0.03, 0.3], [0.45, -0.03, -0.3], [-0.45, -0.03, -0.3]], reading_distance: 6.0}
    - name: ball
      type: sphere
      radius: 0.3
      position: [1, -6, 0.3]
      color: [0.95, 0.1, 0.08]
      info: {tags: [toy, moving]}
  lights:
    - {name: sun, type: directional, position: [2, -6, 10], look_at: [0, 0, 0], intensity: 3.5}

cameras:
  - {name: cam_street, position: [-6, -5.5, 2.2], look_at: [0, 1, 1.2], fov: 60}

actors:
  - name: ana
    position: [-9, 1.0]
    heading: 0
    blink_rate: 17
    params: {speed: 0.9, confidence: 0.2, distractibility: 0.7, anticipation: 0.5, confidence_in_memory: 0.6, eye_rate: 5}
  - name: ben
    position: [6, 2.1]
    heading: -90
    blink_rate: 17
    params: {distractibility: 0.9, confidence_in_memory: 0.3, eye_rate: 5, attentive: true}

behaviours:
  - name: walk
    file: "@behaviours/perception.hpts"
    machine: StreetWalk
    agent: ana
    args: {goal: [10, 1.0]}
  - name: watch
    file: "@behaviours/perception.hpts"
    machine: Distraction
    agent: ben
  - name: film
    file: behaviours/street.hpts
    machine: FilmAna
    agent: cam_street
    args: {walker: ana}

timeline:
  - {at: 5.0, move: ball, path: {points: [[1, -6, 0.3], [0.6, -2.5, 0.3], [0.2, 0.3, 0.42]], duration: 3.5}}

resources:
  - {name: viewpoint, initial: cam_street}
  - {name: vision, per: actor}
