# Two conversations side by side (Eyes Alive, Lee, Badler & Badler 2002): in
# each pair one talks and one listens, their gaze alternating between the
# partner's eyes and elsewhere (ConversationGaze).  Mutual gaze lasts about
# 3.1 s while talking and 7.9 s while listening for an average person, less the
# shyer: Ana and Ben are at ease (shyness 0.2), Cleo and Dan shy (0.8).  Everyone
# blinks at the conversation rate (26/min).
version: 1
title: Two conversations
description: mutual gaze talking and listening, at ease and shy
duration: 60.0
dt: 0.04
seed: 13
render: {width: 480, height: 270, fps: 25}

scene:
  background: [0.6, 0.66, 0.72]
  ambient: [0.45, 0.45, 0.45]
  objects:
    - {name: floor, type: plane, size: [14, 10], color: [0.5, 0.48, 0.45]}
  lights:
    - {name: sun, type: directional, position: [0, -4, 6], look_at: [0, 0, 1], intensity: 3.0}

cameras:
  - {name: cam_chat, position: [0.0, -5.0, 1.8], look_at: [0.0, 0.0, 1.4], fov: 60}

actors:
  - {name: ana, position: [-3.6, 0.0], heading: 0, blink_rate: 26, params: {shyness: 0.2}}
  - {name: ben, position: [-2.4, 0.0], heading: 180, blink_rate: 26, params: {shyness: 0.2}}
  - {name: cleo, position: [2.4, 0.0], heading: 0, blink_rate: 26, params: {shyness: 0.8}}
  - {name: dan, position: [3.6, 0.0], heading: 180, blink_rate: 26, params: {shyness: 0.8}}

behaviours:
  - {name: ana_talks, file: "@behaviours/perception.hpts", machine: ConversationGaze, agent: ana, args: {partner: ben, talking: true}}
  - {name: ben_listens, file: "@behaviours/perception.hpts", machine: ConversationGaze, agent: ben, args: {partner: ana, talking: false}}
  - {name: cleo_talks, file: "@behaviours/perception.hpts", machine: ConversationGaze, agent: cleo, args: {partner: dan, talking: true}}
  - {name: dan_listens, file: "@behaviours/perception.hpts", machine: ConversationGaze, agent: dan, args: {partner: cleo, talking: false}}

resources:
  - {name: viewpoint, initial: cam_chat}
  - {name: vision, per: actor}
