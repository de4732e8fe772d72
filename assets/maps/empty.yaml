# The paper's empty world: 10x10 free cells on a torus.
name: empty
wrap: true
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
