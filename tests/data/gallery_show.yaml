# The shot gallery as it was before its Film machine (session 6): three Gallery
# cameras taking turns every 14 s (Show) -- longer than max_shot (12 s): the
# director's coverage cuts in (tests/test_film_coverage.py).  Run with a copy of
# stories/shots/behaviours/gallery.hpts beside it.
# The shot gallery (thesis §5.2.1, Fig 5.4-5.6): every shot size of the film
# grammar, on a standing actor filmed by two cameras of different focal lengths
# (so each size is framed from two distances), with high and low angles, and on
# a walking actor (the framing holds while the subject moves).
version: 1
title: The shot gallery
description: every shot size and angle on a standing and a walking actor
duration: 44.0
dt: 0.04
seed: 3
render: {width: 640, height: 360, fps: 25}
# an extreme close-up with a 50 deg lens stands 0.2 m from the face: the gallery
# lets its cameras come that close (clearance 0; the default is 0.5 m)
film: {clearance: 0.0}

scene:
  background: [0.12, 0.12, 0.14]
  ambient: [0.4, 0.4, 0.4]
  objects:
    - {name: floor, type: plane, size: [30, 30], color: [0.42, 0.4, 0.36]}
    - {name: backdrop, type: box, size: [0.2, 30, 6], position: [-9, 0, 3], color: [0.55, 0.6, 0.68]}
  lights:
    - {name: key, type: directional, position: [4, -3, 5], look_at: [0, 0, 1], intensity: 3.2}
    - {name: fill, type: point, position: [3, 3, 3], intensity: 6.0}

cameras:
  - {name: cam_wide, position: [4, -1, 1.6], look_at: [0, 0, 1.2], fov: 50}
  - {name: cam_tele, position: [6, 2, 1.6], look_at: [0, 0, 1.2], fov: 28}
  - {name: cam_walk, position: [-4, 7, 1.6], look_at: [-7, 4, 1.2], fov: 45}

actors:
  - {name: ana, position: [0, 0], heading: 0}
  - {name: ben, position: [-8, 4], heading: 0, params: {speed: 0.7}}

behaviours:
  - name: wide
    file: behaviours/gallery.hpts
    machine: Gallery
    agent: cam_wide
    args:
      subject: ana
      sizes: [extreme_close, close, medium_close, medium, medium_long, full, long, medium, medium, full, full]
      angles: [eye, eye, eye, eye, eye, eye, eye, high, low, high, low]
  - name: tele
    file: behaviours/gallery.hpts
    machine: Gallery
    agent: cam_tele
    args:
      subject: ana
      sizes: [extreme_close, close, medium_close, medium, medium_long, full, long]
      angles: [eye, eye, eye, eye, eye, eye, eye]
  - name: walk_shots
    file: behaviours/gallery.hpts
    machine: Gallery
    agent: cam_walk
    args:
      subject: ben
      sizes: [extreme_close, close, medium_close, medium, medium_long, full, long]
      angles: [eye, eye, eye, eye, eye, eye, eye]
      side: left
  - name: stroll
    file: behaviours/gallery.hpts
    machine: Stroll
    agent: ben
    args: {a: [-8, 4], b: [14, 4]}
  - name: show
    file: behaviours/gallery.hpts
    machine: Show
    args: {cams: [cam_wide, cam_tele, cam_walk], each: 14.0}

resources:
  - {name: viewpoint, initial: cam_wide}
  - {name: vision, per: actor}
