# 30 obstacle cells, drawn by neuromod.maps.random_map(30, map_seed=2, placement='connected').
name: room30_b
wrap: false
cell_size: 0.4
grid:
  - ".##..#...."
  - "..#..##..."
  - "#.#....#.#"
  - "#..#.....#"
  - "#......#.."
  - "...#.#..#."
  - "....##.#.."
  - ".#.....#.#"
  - "##.#......"
  - "##...#...."
