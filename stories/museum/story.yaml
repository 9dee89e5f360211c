# The museum: two cameras film every painting of a room in turn, cutting to
# each painting once its shot has settled (FilmPaintings, after thesis Fig 4.4);
# a visitor walks through and looks at the paintings; when the visitor enters
# the east half of the room a third camera, which had been framing the visitor
# (a full shot) all along, takes the viewpoint for 8 s; then the painting
# cameras resume where they had left; each painting is pushed in on slowly, and
# the film ends on the visitor.
#
# The four paintings are small images generated with numpy + Pillow (seeded):
# lilies (blue-green with pink flowers), sunflowers (yellow discs on ochre),
# dancers (red diagonal stripes on green) and pearl (a portrait: dark, blue, yellow).
version: 1
title: The museum
description: Fig 4.4 in a room, a visitor, and a camera that follows the visitor
duration: 40.0
dt: 0.04
seed: 11
render: {width: 640, height: 360, fps: 25}

scene:
  background: [0.08, 0.08, 0.1]
  ambient: [0.35, 0.34, 0.32]
  objects:
    - {name: floor, type: plane, size: [12, 8], color: [0.45, 0.36, 0.28]}
    - {name: north_wall, type: box, size: [12, 0.2, 3.2], position: [0, 4.1, 1.6], color: [0.85, 0.83, 0.78]}
    - {name: south_wall, type: box, size: [12, 0.2, 3.2], position: [0, -4.1, 1.6], color: [0.85, 0.83, 0.78]}
    - {name: east_wall, type: box, size: [0.2, 8, 3.2], position: [6.1, 0, 1.6], color: [0.8, 0.78, 0.74]}
    - {name: west_wall, type: box, size: [0.2, 8, 3.2], position: [-6.1, 0, 1.6], color: [0.8, 0.78, 0.74]}
    - {name: room_ceiling, type: box, size: [12.4, 8.4, 0.1], position: [0, 0, 3.25], color: [0.93, 0.92, 0.9]}
    - name: lilies
      type: painting
      image: assets/lilies.png
      width: 1.6
      position: [-3, 3.99, 1.6]
      facing: [0, -1, 0]
      info: {title: Water lilies}
    - name: sunflowers
      type: painting
      image: assets/sunflowers.png
      width: 1.4
      position: [2.5, 3.99, 1.6]
      facing: [0, -1, 0]
      info: {title: Sunflowers}
    - name: dancers
      type: painting
      image: assets/dancers.png
      width: 1.6
      position: [5.99, -0.5, 1.6]
      facing: [-1, 0, 0]
      info: {title: Dancers}
    - name: pearl
      type: painting
      image: assets/pearl.png
      width: 0.9
      position: [1.5, -3.99, 1.6]
      facing: [0, 1, 0]
      info: {title: Girl with a pearl}
    - {name: bench, type: box, size: [1.6, 0.5, 0.45], position: [-0.5, 0.3, 0.225], color: [0.35, 0.22, 0.12]}
    # the zone: an invisible box; entering it posts the event visitor_in_zone
    - name: east_zone
      type: box
      size: [4.0, 8.0, 0.1]
      position: [3.5, 0, 0.05]
      hidden: true
      info: {on_enter: visitor_in_zone, on_exit: visitor_left_zone}
  lights:
    - {name: ceiling, type: directional, position: [0, -1, 5], look_at: [0.5, 0.5, 0], intensity: 3.0}
    - {name: lamp_north, type: point, position: [0, 1.5, 2.9], intensity: 6.0}
    - {name: lamp_south, type: point, position: [2.5, -2, 2.9], intensity: 5.0}

cameras:
  # the painting cameras stand where their first shots are (placed before the
  # first frame)
  - {name: cam_room, position: [-3, 1.4, 1.6], look_at: [-3, 4, 1.6], fov: 50}
  - {name: cam_room2, position: [2.5, 1.4, 1.6], look_at: [2.5, 4, 1.6], fov: 50}
  - {name: cam_follow, position: [5.2, -3.4, 2.3], look_at: [0, 0, 1.0], fov: 55}

actors:
  - name: visitor
    position: [-5, -2.5]
    heading: 60
    blink_rate: 17
    params: {speed: 0.8}

behaviours:
  - name: observe
    file: behaviours/museum.hpts
    machine: FilmPaintings
    agent: cam_room
    # each painting's push-in: from its shot's place (2.6 m in front of its centre)
    # 0.7 m toward it (0.5 m for the small pearl)
    args:
      cam_b: cam_room2
      paintings: [lilies, sunflowers, dancers, pearl]
      distance: 2.6
      pushes:
        - [[-3.0, 1.39, 1.6], [-3.0, 2.09, 1.6]]
        - [[2.5, 1.39, 1.6], [2.5, 2.09, 1.6]]
        - [[3.39, -0.5, 1.6], [4.09, -0.5, 1.6]]
        - [[1.5, -1.39, 1.6], [1.5, -1.89, 1.6]]
      visitor: visitor
  - name: visit
    file: behaviours/museum.hpts
    machine: Visit
    agent: visitor
    args: {stops: [[-1.9, 3.0], [1.5, 3.0], [4.6, 0.5]], paintings: [lilies, sunflowers, dancers]}
  - name: follow
    file: behaviours/museum.hpts
    machine: FollowVisitor
    agent: cam_follow
    args: {visitor: visitor, distance: 3.5, hold: 8.0}

resources:
  - {name: viewpoint, initial: cam_room}
  - {name: vision, per: actor}

interactive:
  - {event: visitor_in_zone, help: call the follow camera now}
