# Pursuit around a pillar: a red ball circles a pillar; the main camera pursues
# it at 4 m and avoids the pillar's occlusions (thesis eq 2.21-2.23); a witness
# camera runs the same pursuit without avoidance, for comparison.
version: 1
title: The pillar
description: pursuit with occlusion avoidance
duration: 24.0
dt: 0.04
seed: 5
render: {width: 640, height: 360, fps: 25}

scene:
  background: [0.55, 0.65, 0.8]
  ambient: [0.35, 0.35, 0.35]
  objects:
    - {name: ground, type: plane, size: [30, 30], color: [0.35, 0.5, 0.3]}
    - {name: pillar, type: cylinder, radius: 0.45, height: 4.0, position: [0, 0, 2.0], color: [0.75, 0.72, 0.68]}
    - name: ball
      type: sphere
      radius: 0.3
      position: [2.2, 0, 1.2]
      color: [0.9, 0.15, 0.1]
      path:
        points: [[2.2, 0, 1.2], [0, 2.2, 1.2], [-2.2, 0, 1.2], [0, -2.2, 1.2]]
        duration: 12.0
        loop: true
  lights:
    - {name: sun, type: directional, position: [3, -4, 8], look_at: [0, 0, 0], intensity: 3.5}

cameras:
  - {name: cam_main, position: [6.0, 0.5, 1.6], look_at: [2.2, 0, 1.2], fov: 55}
  - {name: cam_witness, position: [6.0, -0.5, 1.6], look_at: [2.2, 0, 1.2], fov: 55}

behaviours:
  - name: pursue
    file: behaviours/pillar.hpts
    machine: Pursue
    agent: cam_main
    args: {target: ball, distance: 4.0}
  - name: witness
    file: behaviours/pillar.hpts
    machine: Witness
    agent: cam_witness
    args: {target: ball, distance: 4.0}

resources:
  - {name: viewpoint, initial: cam_main}
