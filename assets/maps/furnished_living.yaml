# The furnished living room (furnished.yaml) lived in: a person walks through, a pet wanders among the
# table and chairs, and the two chairs stand somewhere else each episode (docs/MAPS.md, living rooms).
# The robot's map is furnished.yaml's: movers and displacement are unknown to its localiser.
# Physics-only shapes in metres (room frame: x east, y north, origin south-west);
# the grid is all free so the grid model sees an empty room.
name: furnished_living
description: furnished.yaml with a person, a cat and two displaced chairs; sofa with chaise, table on four legs, two chairs, armchair, plant, shelves, and a 0.45 m passage
wrap: false
cell_size: 0.4
grid:
  - ".........."
  - ".........."
  - ".........."
  - ".........."
  - ".........."
  - ".........."
  - ".........."
  - ".........."
  - ".........."
  - ".........."
obstacles:
  # L-shaped sofa (concave polygon): long seat running north-south, chaise to the east.
  - {type: polygon, points: [[0.90, 1.30], [2.50, 1.30], [2.50, 2.00], [1.75, 2.00], [1.75, 3.10], [0.90, 3.10]]}
  # Sideboard on the west wall; with the sofa's back it leaves a 0.45 m passage.
  - {type: rect, x: 0.225, y: 2.30, w: 0.45, h: 1.80, angle: 0}
  # Dining table: only its legs reach the floor (the robot drives under the top).
  - {type: circle, x: 2.50, y: 2.55, r: 0.025}
  - {type: circle, x: 3.40, y: 2.55, r: 0.025}
  - {type: circle, x: 2.50, y: 3.15, r: 0.025}
  - {type: circle, x: 3.40, y: 3.15, r: 0.025}
  # Two chairs, four legs each, turned a little; 0.32 m between legs, too narrow for the robot.
  - {type: circle, x: 2.904, y: 1.911, r: 0.02, name: chair_south}
  - {type: circle, x: 3.259, y: 1.974, r: 0.02, name: chair_south}
  - {type: circle, x: 3.196, y: 2.329, r: 0.02, name: chair_south}
  - {type: circle, x: 2.841, y: 2.266, r: 0.02, name: chair_south}
  - {type: circle, x: 2.630, y: 3.453, r: 0.02, name: chair_north}
  - {type: circle, x: 2.977, y: 3.360, r: 0.02, name: chair_north}
  - {type: circle, x: 3.070, y: 3.707, r: 0.02, name: chair_north}
  - {type: circle, x: 2.723, y: 3.800, r: 0.02, name: chair_north}
  # Armchair, turned 20 degrees.
  - {type: rect, x: 3.30, y: 0.80, w: 0.75, h: 0.75, angle: 20}
  # Plant pot in the south-west corner.
  - {type: circle, x: 0.30, y: 0.30, r: 0.18}
  # Bookshelf on the north wall.
  - {type: rect, x: 1.20, y: 3.84, w: 1.40, h: 0.32, angle: 0}
  # Triangular corner cabinet, north-east.
  - {type: polygon, points: [[3.45, 4.0], [4.0, 3.45], [4.0, 4.0]]}
start: {x: 2.0, y: 0.6, theta: 90}
# Each episode both chairs (four named legs each) move by up to 15 cm and turn by up to 30 degrees.
displaced:
  - {name: chair_south, max_shift: 0.15, max_rotate_deg: 30}
  - {name: chair_north, max_shift: 0.15, max_rotate_deg: 30}
movers:
  # A person: from the sofa's notch, along the bookshelf, down the passage, across the south of the room and back.
  - name: person
    shape: disc
    r: 0.15
    path: {waypoints: [[2.1, 2.4], [2.1, 3.39], [0.675, 3.39], [0.675, 1.0], [2.55, 1.0]], speed: 0.5,
           mode: back_and_forth}
  # A cat wandering among the table and the chairs (seeded per episode).
  - name: cat
    shape: disc
    r: 0.12
    wander: {region: [2.6, 1.45, 3.8, 3.35], speed: 0.3}
