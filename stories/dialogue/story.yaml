# A dialogue (thesis §5.2.2.2, Fig 5.9a): Jean and Sara talk; the speaker
# events come from the timeline, with their lines' lengths; three cameras -- a
# two-shot and the two external reverse angles, the reaction shots and the
# internal reverse angles between -- are cut by the library's DialogueScene
# behaviour.
# Its film report (`director report runs/dialogue`) shows no line-of-action
# violation, no jump cut, no short shot and no dead air (tests/test_film_dialogue.py).
version: 1
title: The dialogue
description: two actors talking, shot / reverse shot between two two-shots
duration: 43.0
dt: 0.04
seed: 9
render: {width: 640, height: 360, fps: 25}

scene:
  background: [0.1, 0.1, 0.12]
  ambient: [0.38, 0.36, 0.34]
  objects:
    - {name: floor, type: plane, size: [14, 14], color: [0.4, 0.33, 0.27]}
    - {name: back_wall, type: box, size: [0.2, 14, 3.2], position: [-5, 0, 1.6], color: [0.7, 0.68, 0.62]}
    - {name: table, type: cylinder, radius: 0.3, height: 0.75, position: [0, 0, 0.375], color: [0.35, 0.22, 0.12]}
  lights:
    - {name: key, type: directional, position: [3, -3, 5], look_at: [0, 0, 1], intensity: 3.0}
    - {name: lamp, type: point, position: [0, 1.5, 2.8], intensity: 6.0}

cameras:
  - {name: cam_two, position: [0, -4, 1.6], look_at: [0, 0, 1.3], fov: 45}
  - {name: cam_a, position: [-2, -1, 1.6], look_at: [0, 0, 1.5], fov: 40}
  - {name: cam_b, position: [2, -1, 1.6], look_at: [0, 0, 1.5], fov: 40}

actors:
  - {name: jean, position: [-0.8, 0], heading: 0}
  - {name: sara, position: [0.8, 0], heading: 180}

behaviours:
  - name: scene
    file: "@behaviours/dialogue.hpts"
    machine: DialogueScene
    args: {cam_a: cam_a, cam_b: cam_b, cam_two: cam_two, actor_a: jean, actor_b: sara}
  - name: jean_looks
    file: behaviours/talk.hpts
    machine: LookAt
    agent: jean
    args: {other: sara}
  - name: sara_looks
    file: behaviours/talk.hpts
    machine: LookAt
    agent: sara
    args: {other: jean}

resources:
  - {name: viewpoint, initial: cam_two}
  - {name: vision, per: actor}

# each speaker event carries its line's length (s): DialogueScene cuts a line into
# beats of >= 4.5 s -- the external reverse, then the listener's reaction, then the
# internal reverse -- so the film cuts no more often than the turn needs
timeline:
  - {at: 3.0, event: speaker_b, args: {line: 9.0}}
  - {at: 12.0, event: speaker_a, args: {line: 13.5}}
  - {at: 25.5, event: speaker_b, args: {line: 13.5}}
  - {at: 39.0, event: dialogue_end}
