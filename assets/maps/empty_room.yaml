# An empty walled room (the physical robot's empty room).
name: empty_room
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
