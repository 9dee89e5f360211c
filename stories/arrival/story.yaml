# The arrival: the film director meta-behaviour (FilmDirector, @behaviours/director.hpts)
# on the real engine.  Jean walks into a room where Sara waits: the director has
# launched the room filming of Jean (RoomFilming: a travelling, then pursuit and wide
# shots) and the dialogue scene of the pair (DialogueScene, at a low priority); when
# Jean enters the room (a zone raising `room_enter`) the room filming's priority
# rises; when they start talking (`dialogue_start`, from the timeline) the dialogue's
# rises above it and the dialogue takes the viewpoint; a glass breaks (an event
# tagged dramatic, `dramatic.crash`): a forced close-up of Jean above everything for
# 3 s, then the dialogue resumes; when it ends (`dialogue_end`) the room filming
# resumes the shot it had left (tests/test_film_arrival.py).
version: 1
title: The arrival
description: the film director behaviour -- a room entrance, a dialogue, a dramatic event
duration: 36.0
dt: 0.04
seed: 5
render: {width: 640, height: 360, fps: 25}

scene:
  background: [0.1, 0.1, 0.12]
  ambient: [0.38, 0.36, 0.34]
  objects:
    - {name: floor, type: plane, size: [20, 14], color: [0.4, 0.33, 0.27]}
    - {name: back_wall, type: box, size: [20, 0.2, 3.2], position: [0, 4, 1.6], color: [0.72, 0.7, 0.64]}
    - {name: table, type: cylinder, radius: 0.3, height: 0.75, position: [0, 0.9, 0.375], color: [0.35, 0.22, 0.12]}
    # the room: an invisible box; Jean entering it raises room_enter
    - name: room
      type: box
      size: [7.0, 8.0, 0.1]
      position: [0.5, 0, 0.05]
      hidden: true
      info: {on_enter: room_enter, on_exit: room_exit}
  lights:
    - {name: key, type: directional, position: [3, -3, 5], look_at: [0, 0, 1], intensity: 3.0}
    - {name: lamp, type: point, position: [0, 1.5, 2.8], intensity: 6.0}

cameras:
  - {name: cam_room, position: [-5.5, -3.5, 1.6], look_at: [-7.5, 0, 1.2], fov: 50}
  - {name: cam_two, position: [0, -4, 1.6], look_at: [0, 0, 1.3], fov: 45}
  - {name: cam_a, position: [-2, -1, 1.6], look_at: [0, 0, 1.5], fov: 40}
  - {name: cam_b, position: [2, -1, 1.6], look_at: [0, 0, 1.5], fov: 40}
  - {name: cam_drama, position: [-1.6, -2.2, 1.6], look_at: [-0.8, 0, 1.6], fov: 35}

actors:
  - {name: jean, position: [-7.5, -0.3], heading: 0, params: {speed: 0.8}}
  - {name: sara, position: [0.8, 0], heading: 180}

behaviours:
  - name: director
    file: "@behaviours/director.hpts"
    machine: FilmDirector
    args: {cam_room: cam_room, cam_a: cam_a, cam_b: cam_b, cam_two: cam_two,
           actor1: jean, actor2: sara, cam_drama: cam_drama, drama: 3.0}
  - name: jean_arrives
    file: behaviours/arrival.hpts
    machine: Arrive
    agent: jean
    args: {other: sara, place: [-0.8, 0]}
  - name: sara_watches
    file: behaviours/arrival.hpts
    machine: Watch
    agent: sara
    args: {other: jean}

resources:
  - {name: viewpoint, initial: cam_room}
  - {name: vision, per: actor}

timeline:
  - {at: 14.0, event: dialogue_start}
  - {at: 14.5, event: speaker_a, args: {line: 9.0}}
  - {at: 23.5, event: dramatic.crash}
  - {at: 28.5, event: speaker_b, args: {line: 3.5}}
  - {at: 32.0, event: dialogue_end}
