# A slice of life at the night grocery (thesis ch 7, Fig 7.4, 7.7, 7.8).
#
# Jean picks a packet of cookies off a shelf of a night grocery and walks to the
# till, where Sara works the night shift; they talk (three cameras).  An ellipsis
# panel, then Jean and Sara chat over a drink at home.  The phone may ring at any
# moment (`--event phone_ring@T`, or type `phone_ring` in `--live`): Jean goes to
# answer, and who calls -- and what Sara makes of it -- depends on the story's
# parameters (below) and on when it rang.  The scenario is the hpts machine
# `Scenario` of behaviours/scenario.hpts; the lines are Ink (dialogue/night_grocery.ink,
# compiled to dialogue/night_grocery.json).
#
# Layout (metres, z up): the grocery is x in [-12, -4], y in [-3, 3]; the house's
# living room x in [2, 8] and its kitchen x in [8, 12], y in [-3, 3], a doorway
# between them at y in [-0.6, 0.6]; the title panels stand far west (x = -30).
version: 1
title: A slice of life at the night grocery
description: Jean, Sara, a packet of cookies, a drink at home and a phone that may ring.
duration: 135.0
dt: 0.04
seed: 2003
render: {width: 640, height: 360, fps: 25}
# the phone interrupts whatever is on screen: its shot cuts in on the very tick it rings;
# the film ends 5 s into the thanks panel (the scenario emits the_end), whatever the path
film: {interrupt_cuts: true, end_on: the_end, end_hold: 5.0}

parameters:
  sara_pregnant: {type: bool, default: true, doc: Sara is expecting a child (she tells Jean over the drink; she drinks juice)}
  mistress: {type: bool, default: false, doc: Jean has a spurned mistress -- if the phone rings it is her}
  jean_shy: {type: number, default: 0.1, min: 0, max: 1, doc: "Jean's shyness: the more, the more he glances at the floor while talking"}
  sara_shy: {type: number, default: 0.8, min: 0, max: 1, doc: "Sara's shyness: she alternates the counter and Jean"}

scene:
  background: [0.02, 0.02, 0.04]
  ambient: [0.4, 0.4, 0.4]
  objects:
    # ------------------------------------------------------------------ the grocery
    - {name: shop_floor, type: plane, size: [8, 6], position: [-8, 0, 0], color: [0.62, 0.64, 0.6]}
    - {name: shop_ceiling, type: box, size: [8, 6, 0.1], position: [-8, 0, 3.05], color: [0.92, 0.92, 0.9]}
    - {name: shop_wall_n, type: box, size: [8, 0.2, 3], position: [-8, 3.1, 1.5], color: [0.78, 0.82, 0.74]}
    - {name: shop_wall_s, type: box, size: [8, 0.2, 3], position: [-8, -3.1, 1.5], color: [0.78, 0.82, 0.74]}
    - {name: shop_wall_w, type: box, size: [0.2, 6, 3], position: [-12.1, 0, 1.5], color: [0.74, 0.78, 0.7]}
    - {name: shop_wall_e, type: box, size: [0.2, 4.4, 3], position: [-3.9, 0.8, 1.5], color: [0.74, 0.78, 0.7]}
    - {name: shop_wall_e2, type: box, size: [0.2, 0.4, 3], position: [-3.9, -2.8, 1.5], color: [0.74, 0.78, 0.7]}
    - {name: shop_lintel, type: box, size: [0.2, 1.2, 0.8], position: [-3.9, -2.0, 2.6], color: [0.74, 0.78, 0.7]}
    - {name: shop_door, type: box, size: [0.06, 1.2, 2.2], position: [-3.9, -2.0, 1.1], color: [0.25, 0.35, 0.45],
       info: {what: the shop's glass door}}
    - {name: shop_sign, type: text, text: "OPEN 24/7", width: 1.4, height: 0.35, font_size: 48,
       text_color: [1.0, 0.3, 0.2], color: [0.05, 0.05, 0.05], position: [-4.02, 0.2, 2.3], facing: [-1, 0, 0]}
    # shelf units: a back panel and three boards each; the goods are one mesh per unit
    - {name: shelf_wall, type: box, size: [3.8, 0.08, 1.9], position: [-9.7, 2.9, 0.95], color: [0.5, 0.5, 0.55]}
    - {name: shelf_wall_b0, type: box, size: [3.8, 0.45, 0.04], position: [-9.7, 2.66, 0.32], color: [0.6, 0.6, 0.65]}
    - {name: shelf_wall_b1, type: box, size: [3.8, 0.45, 0.04], position: [-9.7, 2.66, 0.82], color: [0.6, 0.6, 0.65]}
    - {name: shelf_wall_b2, type: box, size: [3.8, 0.45, 0.04], position: [-9.7, 2.66, 1.32], color: [0.6, 0.6, 0.65]}
    - {name: goods_wall, type: mesh, file: meshes/products_wall.glb, position: [0, 0, 0], color: [1, 1, 1],
       info: {what: goods}}
    - {name: shelf_isle, type: box, size: [3.8, 0.08, 1.9], position: [-9.7, 0.72, 0.95], color: [0.5, 0.5, 0.55]}
    - {name: shelf_isle_b0, type: box, size: [3.8, 0.45, 0.04], position: [-9.7, 0.52, 0.32], color: [0.6, 0.6, 0.65]}
    - {name: shelf_isle_b1, type: box, size: [3.8, 0.45, 0.04], position: [-9.7, 0.52, 0.82], color: [0.6, 0.6, 0.65]}
    - {name: shelf_isle_b2, type: box, size: [3.8, 0.45, 0.04], position: [-9.7, 0.52, 1.32], color: [0.6, 0.6, 0.65]}
    - {name: goods_isle, type: mesh, file: meshes/products_isle.glb, position: [0, 0, 0], color: [1, 1, 1],
       info: {what: goods}}
    - {name: cookies, type: box, size: [0.2, 0.07, 0.27], position: [-10.27, 0.4, 1.475], color: [0.85, 0.55, 0.2],
       info: {what: a packet of cookies, graspable: true}}
    # the counter and its till, Sara's side to the south
    - {name: counter, type: box, size: [2.4, 0.7, 1.0], position: [-6.6, -1.8, 0.5], color: [0.45, 0.3, 0.2]}
    - {name: counter_top, type: box, size: [2.5, 0.8, 0.05], position: [-6.6, -1.8, 1.025], color: [0.2, 0.2, 0.22]}
    - {name: till, type: box, size: [0.45, 0.35, 0.25], position: [-7.4, -1.9, 1.175], color: [0.12, 0.12, 0.14],
       info: {what: the till}}
    - {name: shop_phone, type: box, size: [0.2, 0.16, 0.08], position: [-5.75, -2.0, 1.09], color: [0.1, 0.1, 0.1],
       info: {what: the shop's telephone}}
    - {name: till_screen, type: box, size: [0.3, 0.04, 0.18], position: [-7.4, -1.78, 1.4], color: [0.2, 0.7, 0.4]}
    - {name: fridge_shop, type: box, size: [0.7, 2.2, 2.0], position: [-11.6, -1.6, 1.0], color: [0.85, 0.9, 0.95],
       info: {what: the drinks fridge}}
    # ------------------------------------------------------------------ the house
    - {name: living_floor, type: plane, size: [6, 6], position: [5, 0, 0], color: [0.55, 0.38, 0.22]}
    - {name: kitchen_floor, type: plane, size: [4, 6], position: [10, 0, 0], color: [0.8, 0.78, 0.72]}
    - {name: house_ceiling, type: box, size: [10, 6, 0.1], position: [7, 0, 2.85], color: [0.95, 0.93, 0.88]}
    - {name: house_wall_n, type: box, size: [10.4, 0.2, 2.8], position: [7, 3.1, 1.4], color: [0.86, 0.8, 0.66]}
    - {name: house_wall_s, type: box, size: [10.4, 0.2, 2.8], position: [7, -3.1, 1.4], color: [0.86, 0.8, 0.66]}
    - {name: house_wall_w, type: box, size: [0.2, 6, 2.8], position: [1.9, 0, 1.4], color: [0.8, 0.72, 0.6]}
    - {name: house_wall_e, type: box, size: [0.2, 6, 2.8], position: [12.1, 0, 1.4], color: [0.8, 0.72, 0.6]}
    - {name: partition_n, type: box, size: [0.2, 2.4, 2.8], position: [8, 1.8, 1.4], color: [0.82, 0.76, 0.64]}
    - {name: partition_s, type: box, size: [0.2, 2.4, 2.8], position: [8, -1.8, 1.4], color: [0.82, 0.76, 0.64]}
    - {name: partition_lintel, type: box, size: [0.2, 1.2, 0.6], position: [8, 0, 2.5], color: [0.82, 0.76, 0.64]}
    - {name: picture, type: text, text: "~ Brittany ~", width: 1.0, height: 0.6, font_size: 40,
       text_color: [0.9, 0.95, 1.0], color: [0.15, 0.35, 0.55], position: [4.5, 2.99, 1.7], facing: [0, -1, 0]}
    - {name: sofa, type: mesh, file: meshes/sofa.glb, position: [4.5, 2.45, 0.35], color: [1, 1, 1],
       info: {what: the sofa, seat_height: 0.47}}
    - {name: armchair, type: box, size: [0.8, 0.8, 0.45], position: [6.6, 0.9, 0.225], color: [0.3, 0.35, 0.5],
       info: {what: the armchair, seat_height: 0.45}}
    - {name: armchair_back, type: box, size: [0.2, 0.8, 0.5], position: [7.0, 0.9, 0.7], color: [0.25, 0.3, 0.45]}
    - {name: table, type: box, size: [1.0, 0.6, 0.72], position: [4.9, 0.9, 0.36], color: [0.35, 0.22, 0.12]}
    # Jean's drink poured on a tall sideboard (a bar cabinet, 1.2 m): a standing man's
    # hand reaches it without bending (a 0.72 m table is below his hanging hand), 0.34 m
    # ahead of his right shoulder and 0.28 m below it (75 % of his arm), and he looks at
    # it with his eyes more than his neck (head pitch 43 deg for 0.24 s at most: the
    # posture test's bound).  Before (a 1.0 m top, the glass at its front edge, 0.58 m
    # from the shoulder: the stretched arm's end) the reach stalled 8 cm short once the
    # trunk stayed upright, and "To us." was said empty-handed
    - {name: sideboard, type: box, size: [1.0, 0.45, 1.2], position: [6.6, 2.77, 0.6], color: [0.4, 0.26, 0.15]}
    - {name: glass_jean, type: cylinder, radius: 0.035, height: 0.12, position: [6.85, 2.70, 1.26], color: [0.75, 0.55, 0.2],
       info: {what: Jean's glass, graspable: true}}
    - {name: glass_sara, type: cylinder, radius: 0.035, height: 0.12, position: [5.3, 0.95, 0.78], color: [0.9, 0.6, 0.15],
       info: {what: Sara's glass, graspable: true}}
    - {name: bottle, type: cylinder, radius: 0.04, height: 0.3, position: [4.95, 0.75, 0.87], color: [0.15, 0.3, 0.12]}
    - {name: phone_table, type: box, size: [0.5, 0.4, 1.05], position: [2.4, -2.5, 0.525], color: [0.3, 0.2, 0.12]}
    - {name: phone, type: box, size: [0.24, 0.18, 0.07], position: [2.4, -2.39, 1.085], color: [0.7, 0.08, 0.08],
       info: {what: the telephone}}
    - {name: handset, type: box, size: [0.22, 0.06, 0.05], position: [2.4, -2.34, 1.145], color: [0.75, 0.1, 0.1],
       info: {what: the handset, graspable: true}}
    - {name: cupboard, type: box, size: [1.6, 0.5, 2.0], position: [10, 2.75, 1.0], color: [0.7, 0.6, 0.45],
       info: {what: the kitchen cupboard}}
    - {name: kitchen_counter, type: box, size: [2.6, 0.6, 0.9], position: [10.6, -2.7, 0.45], color: [0.9, 0.9, 0.88]}
    - {name: fridge, type: box, size: [0.7, 0.7, 1.8], position: [11.6, 0.0, 0.9], color: [0.92, 0.94, 0.96]}
    # ------------------------------------------------------------------ places (hidden markers; info.heading: the facing on arrival)
    - {name: at_cookies, type: box, size: [0.2, 0.2, 0.02], position: [-10.49, 0.04, 0.01], hidden: true, info: {heading: 90}}
    - {name: at_till, type: box, size: [0.2, 0.2, 0.02], position: [-6.45, -1.1, 0.01], hidden: true, info: {heading: -90}}
    - {name: at_door, type: box, size: [0.2, 0.2, 0.02], position: [8.6, 0.2, 0.01], hidden: true, info: {heading: 180}}
    - {name: at_table, type: box, size: [0.2, 0.2, 0.02], position: [6.62, 2.3, 0.01], hidden: true, info: {heading: 90}}
    - {name: at_sofa, type: box, size: [0.2, 0.2, 0.02], position: [4.2, 1.65, 0.01], hidden: true, info: {heading: -90}}
    - {name: at_armchair, type: box, size: [0.2, 0.2, 0.02], position: [6.0, 0.9, 0.01], hidden: true, info: {heading: 180}}
    # (at_phone 5 cm nearer the phone table than 2.0: from there, his right hand holding
    # his glass, Jean's left shoulder was 0.6 m off the handset, past his arm's reach)
    - {name: at_phone, type: box, size: [0.2, 0.2, 0.02], position: [2.25, -2.05, 0.01], hidden: true, info: {heading: -90}}
    - {name: at_after, type: box, size: [0.2, 0.2, 0.02], position: [4.6, -0.2, 0.01], hidden: true}
    - {name: at_cupboard, type: box, size: [0.2, 0.2, 0.02], position: [10.0, 2.1, 0.01], hidden: true, info: {heading: 90}}
    # zones: the cameras switch on them
    - {name: isle_zone, type: box, size: [4.2, 1.2, 0.1], position: [-9.9, -0.2, 0.05], hidden: true,
       info: {on_enter: isle_in, on_exit: isle_out}}
    - {name: hall_zone, type: box, size: [1.6, 1.8, 0.1], position: [2.8, -2.1, 0.05], hidden: true,
       info: {on_enter: hall_in, on_exit: hall_out}}
    - {name: kitchen_zone, type: box, size: [4.0, 6.0, 0.1], position: [10.1, 0, 0.05], hidden: true,
       info: {on_enter: kitchen_in, on_exit: kitchen_out}}
    # ------------------------------------------------------------------ title panels
    - {name: credits, type: text, text: "A slice of life\nat the night grocery\n\nwith Jean and Sara", width: 3.2, height: 1.8,
       font_size: 56, text_color: [0.95, 0.9, 0.7], color: [0.02, 0.02, 0.05], position: [-30, 0, 1.6], facing: [1, 0, 0]}
    - {name: ellipsis, type: text, text: "\n\n\nLater that night,\nat home...\n\n\n", width: 2.4, height: 3.6,
       font_size: 56, text_color: [0.95, 0.95, 0.95], color: [0.02, 0.02, 0.05], position: [-30, 8, 2.0], facing: [1, 0, 0]}
    - {name: thanks, type: text, text: "Thank you for watching\n\nafter the thesis\nVision-referenced animation (2003)", width: 3.2, height: 1.8,
       font_size: 48, text_color: [0.9, 0.9, 0.9], color: [0.02, 0.02, 0.05], position: [-30, -8, 1.6], facing: [1, 0, 0]}
  # at most 4 of each type in view: the renderer's fast path (pyrender's shader limit).
  # `room`: the box a light lights (walls stop light): the shop's tubes light the shop
  # only, the house's lamps their own room (the boxes meet in the partition's middle),
  # the panel light the title panels; a room out of the camera's view costs nothing
  lights:
    - {name: shop_tube_1, type: point, position: [-10, 0.5, 2.85], color: [0.92, 1.0, 0.95], intensity: 7,
       room: [[-12.2, -3.2, -0.1], [-3.8, 3.2, 3.1]]}
    - {name: shop_tube_2, type: point, position: [-6.5, -0.8, 2.85], color: [0.92, 1.0, 0.95], intensity: 7,
       room: [[-12.2, -3.2, -0.1], [-3.8, 3.2, 3.1]]}
    - {name: living_lamp, type: point, position: [4.5, -0.5, 2.6], color: [1.0, 0.85, 0.65], intensity: 7,
       room: [[1.8, -3.2, -0.1], [8.0, 3.2, 2.9]]}
    - {name: kitchen_lamp, type: point, position: [10, 0, 2.6], color: [1.0, 0.95, 0.9], intensity: 5,
       room: [[8.0, -3.2, -0.1], [12.2, 3.2, 2.9]]}
    - {name: panel_light, type: directional, position: [-25, 0, 2], look_at: [-30, 0, 1.6], intensity: 2,
       room: [[-31, -10, -0.1], [-25, 10, 4]]}

cameras:
  # title camera (credits, ellipsis, thanks)
  - {name: cam_titles, position: [-26.8, 0, 1.6], look_at: [-30, 0, 1.6], fov: 40}
  # the grocery
  - {name: cam_shop_wide, position: [-4.4, 2.6, 2.6], look_at: [-9, 0, 0.8], fov: 62}
  - {name: cam_shop_isle, position: [-8.3, -2.2, 1.75], look_at: [-10.4, 0.6, 1.1], fov: 55}
  - {name: cam_dlg_jean, position: [-5.3, -2.85, 1.6], look_at: [-6.4, -0.9, 1.6], fov: 40}
  - {name: cam_dlg_sara, position: [-4.6, 2.4, 1.6], look_at: [-6.4, -2.5, 1.6], fov: 40}
  - {name: cam_dlg_side, position: [-4.5, -1.7, 1.5], look_at: [-6.4, -1.7, 1.3], fov: 50}
  # the house
  - {name: cam_living_wide, position: [7.6, -2.7, 2.4], look_at: [4.6, 1.0, 0.8], fov: 62}
  - {name: cam_living_a, position: [6.2, -0.6, 1.3], look_at: [4.6, 1.9, 1.0], fov: 42}
  - {name: cam_living_b, position: [3.6, -0.4, 1.3], look_at: [6.4, 1.0, 1.0], fov: 42}
  - {name: cam_phone, position: [4.4, -1.2, 1.9], look_at: [2.5, -2.4, 1.2], fov: 45}
  - {name: cam_kitchen, position: [11.7, -2.6, 2.3], look_at: [9.5, 1.5, 1.0], fov: 60}

actors:
  - name: jean
    position: [-5.3, 0.6]
    heading: 180
    height: 1.86  # a head taller than Sara: told apart at a glance
    eyelids: open
    blink_rate: 15
    look: {shirt: [0.16, 0.3, 0.62], trousers: [0.55, 0.5, 0.4], hair: [0.1, 0.07, 0.05], hair_style: short}
    params: {speed: 0.9}
  - name: sara
    position: [-6.4, -2.55]
    heading: 90
    height: 1.62
    eyelids: relaxed
    blink_rate: 20
    look: {shirt: [0.8, 0.16, 0.3], trousers: [0.12, 0.12, 0.16], hair: [0.55, 0.22, 0.08], hair_style: long}
    params: {speed: 0.8}

behaviours:
  - name: scenario
    file: behaviours/scenario.hpts
    machine: Scenario
  - name: jean_gaze
    file: behaviours/scenario.hpts
    machine: Attention
    agent: jean
    args: {other: sara, shy: 0.1}
  - name: sara_gaze
    file: behaviours/scenario.hpts
    machine: Attention
    agent: sara
    args: {other: jean, shy: 0.8}

resources:
  - {name: viewpoint, initial: cam_titles}
  - {name: vision, per: actor}

interactive:
  - {event: phone_ring, help: the telephone of the house rings}
