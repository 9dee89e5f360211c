# A small gallery for the director's tests: two paintings (generated with
# numpy + Pillow: red.png is pure red, 4:3; blue.png is blue with a yellow
# cross), a pillar, a ball that rolls by, a credits panel, two cameras.
version: 1
title: Sample gallery
duration: 6.0
dt: 0.04
seed: 3
render: {width: 320, height: 180, fps: 25}

scene:
  background: [0.1, 0.1, 0.12]
  ambient: [0.35, 0.35, 0.35]
  objects:
    - {name: floor, type: plane, size: [8, 8], color: [0.55, 0.55, 0.5]}
    - name: red_painting
      type: painting
      image: paintings/red.png
      width: 1.2                  # height 0.9 from the image's 4:3 aspect
      position: [0, 3, 1.5]
      facing: [0, -1, 0]          # its picture faces the room (-y)
      info: {title: Red square}
    - name: blue_painting
      type: painting
      image: paintings/blue.png
      width: 1.0
      position: [3, 1, 1.5]
      facing: [-1, 0, 0]
    - name: pillar
      type: cylinder
      radius: 0.25
      height: 3.0
      position: [1.5, 1.5, 1.5]
      color: [0.7, 0.7, 0.7]
    - name: ball
      type: sphere
      radius: 0.2
      position: [-1, 1, 0.2]
      color: [0.1, 0.8, 0.2]
    - name: credits
      type: text
      text: "A sample story"
      width: 2.0
      position: [-3, 1, 1.5]
      facing: [1, 0, 0]
  lights:
    - {name: sun, type: directional, position: [0, -2, 4], look_at: [0, 2, 0], intensity: 3}
    - {name: lamp, type: spot, bound_to: cam_front, intensity: 5, outer_cone: 40}

cameras:
  - {name: cam_front, position: [0, 0, 1.5], look_at: [0, 3, 1.5], fov: 60}
  - {name: cam_side, position: [0, 1, 1.6], look_at: [3, 1, 1.5], fov: 50}

actors:
  - name: visitor
    position: [-1, -1]
    heading: 90
    eyelids: relaxed
    params: {shyness: 0.3, confidence: 0.8}

behaviours:
  - name: observe
    file: behaviours/observe.hpts
    machine: ObservePaintings
    agent: cam_front
    args: {paintings: [red_painting, blue_painting], distance: 2.0}
    priority: 1

resources:
  - {name: viewpoint, initial: cam_front}
  - {name: vision, per: actor}

timeline:
  - at: 1.0
    move: ball
    path: {points: [[-1, 1, 0.2], [0, 1.5, 0.2], [1, 1, 0.2]], duration: 2.0}
  - {at: 2.5, event: phone_ring}

interactive:
  - {event: phone_ring, help: the phone rings}
