# The shot gallery (thesis §5.2.1, Fig 5.4-5.6), a film: every shot size of the
# film grammar in turn on a standing actor, each from two cameras of different
# focal lengths (two distances), then the high and low angles, then a walking
# actor filmed live -- the camera servoes from one size to the next while he
# walks (eased: film.accel, film.angular_accel), from two distances too.
version: 1
title: The shot gallery
description: every shot size and angle on a standing and a walking actor
duration: 92.0
dt: 0.04
seed: 3
render: {width: 640, height: 360, fps: 25}
# an extreme close-up with a 50 deg lens stands 0.2 m from the face: the gallery
# lets its cameras come that close (clearance 0; the default is 0.5 m)
film: {clearance: 0.0, end_on: fin, end_hold: 1.0}

scene:
  background: [0.12, 0.12, 0.14]
  ambient: [0.4, 0.4, 0.4]
  objects:
    - {name: floor, type: plane, size: [50, 50], color: [0.42, 0.4, 0.36]}
    - {name: backdrop, type: box, size: [0.2, 30, 6], position: [-9, 0, 3], color: [0.55, 0.6, 0.68]}
  lights:
    - {name: key, type: directional, position: [4, -3, 5], look_at: [0, 0, 1], intensity: 3.2}
    - {name: fill, type: point, position: [3, 3, 3], intensity: 6.0}

cameras:
  - {name: cam_wide, position: [4, -1, 1.6], look_at: [0, 0, 1.2], fov: 50}
  - {name: cam_tele, position: [6, 2, 1.6], look_at: [0, 0, 1.2], fov: 28}
  - {name: cam_walk, position: [-4, 7, 1.6], look_at: [-7, 4, 1.2], fov: 45}
  - {name: cam_walk_tele, position: [-2, 9, 1.6], look_at: [-7, 4, 1.2], fov: 28}

actors:
  - {name: ana, position: [0, 0], heading: 0}
  - {name: ben, position: [-8, 4], heading: 0, params: {speed: 0.7}}

# the film: an establishing long shot, the standing actor's sizes, each on the wide
# then the tele camera (cuts between the two distances), the angles, then the walker
# (entries 21..: every size, the shots on the camera already live are servoed there,
# eased, while he walks)
behaviours:
  - name: wide
    file: behaviours/gallery.hpts
    machine: Film
    args:
      cams: [cam_tele, cam_wide, cam_tele, cam_wide, cam_tele, cam_wide, cam_tele, cam_wide, cam_tele, cam_wide, cam_tele, cam_wide, cam_tele, cam_wide, cam_tele, cam_wide, cam_tele, cam_wide, cam_tele, cam_wide, cam_tele, cam_walk, cam_walk, cam_walk, cam_walk_tele, cam_walk_tele, cam_walk, cam_walk]
      subjects: [ana, ana, ana, ana, ana, ana, ana, ana, ana, ana, ana, ana, ana, ana, ana, ana, ana, ana, ana, ana, ana, ben, ben, ben, ben, ben, ben, ben]
      sizes: [long, extreme_close, extreme_close, close, close, medium_close, medium_close, medium, medium, medium_long, medium_long, full, full, long, long, medium, medium, medium, medium, full, full, extreme_close, close, medium_close, medium, medium_long, full, long]
      angles: [eye, eye, eye, eye, eye, eye, eye, eye, eye, eye, eye, eye, eye, eye, eye, high, high, low, low, low, high, eye, eye, eye, eye, eye, eye, eye]
      sides: [auto, auto, auto, auto, auto, auto, auto, auto, auto, auto, auto, auto, auto, auto, auto, auto, auto, auto, auto, auto, auto, left, left, left, left, left, left, left]
      hold: 2.0
      walk_from: 21
  - name: stroll
    file: behaviours/gallery.hpts
    machine: StrollOnCue
    agent: ben
    args: {a: [-8, 4], b: [24, 4]}

resources:
  - {name: viewpoint, initial: cam_tele}
  - {name: vision, per: actor}
